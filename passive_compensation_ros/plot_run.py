"""plot_run: MCAP -> PNG figures like the paper's (tip path with arm snapshots; energies)."""

from __future__ import annotations

import argparse
import os
import sys

from . import analysis, runs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='plot_run', description=__doc__)
    ap.add_argument('mcap', help='a recording written by mcap_recorder / run_scenario')
    ap.add_argument('--out', help='output folder (default: next to the recording)')
    ap.add_argument('--title', default='')
    a = ap.parse_args(argv if argv is not None else [x for x in sys.argv[1:] if x != '--ros-args'])
    try:
        run = runs.load(a.mcap)
    except FileNotFoundError as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    if not run.messages.get('/joint_states'):
        print(f'[ERROR] {a.mcap} has no joint_states to plot', file=sys.stderr)
        return 2
    paths, _ = analysis.plot(run, a.out or os.path.dirname(os.path.abspath(a.mcap)), a.title)
    for p in paths:
        print(p)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
