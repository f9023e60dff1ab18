"""
plot_run: MCAP -> PNG figures like the paper's (tip path with arm snapshots; energies).

With --html, also (or with --no-figures, only) a self-contained 3-D replay of the run: one HTML
file (MeshCat; play, pause and a time slider) that opens offline in a browser.
"""

from __future__ import annotations

import argparse
import os
import sys

from . import figures
from ..recording import runs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='plot_run', description=__doc__)
    ap.add_argument('mcap', help='a recording written by mcap_recorder / run_scenario')
    ap.add_argument('--out', help='output folder (default: next to the recording)')
    ap.add_argument('--title', default='')
    ap.add_argument('--html', nargs='?', const='', metavar='FILE',
                    help='also write the 3-D replay (default: replay.html in the output folder)')
    ap.add_argument('--meshes', choices=['auto', 'visual', 'collision'], default='auto',
                    help="the replay's meshes: auto takes the visual ones unless their files "
                         'hold more than 8 MB, then the collision ones (a file small enough to '
                         'mail)')
    ap.add_argument('--no-figures', action='store_true', help='write the replay only')
    a = ap.parse_args(argv if argv is not None else [x for x in sys.argv[1:] if x != '--ros-args'])
    try:
        run = runs.load(a.mcap)
    except FileNotFoundError as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    for topic, why in run.mismatched.items():
        print(f'[ERROR] {a.mcap}: {topic}: {why}', file=sys.stderr)
        return 2
    if not run.messages.get('/joint_states'):
        print(f'[ERROR] {a.mcap} has no joint_states to plot', file=sys.stderr)
        return 2
    out = a.out or os.path.dirname(os.path.abspath(a.mcap))
    if not a.no_figures:
        paths, _ = figures.plot(run, out, a.title)
        for p in paths:
            print(p)
    if a.html is not None:
        return _replay(run, a.html or os.path.join(out, 'replay.html'), a.meshes)
    return 0


def _replay(run, path: str, meshes: str) -> int:
    try:
        from . import view
    except ImportError as exc:  # a ROS install without the browser view's Python packages
        print(f'[ERROR] the HTML replay needs MeshCat ({exc}): pip install meshcat',
              file=sys.stderr)
        return 2
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    try:
        info = view.replay_html(run, path, meshes=meshes, caption=run.configuration())
    except ValueError as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    print(f"{info['path']}  ({info['frames']} frames over {info['duration']:.2f} s, "
          f"{info['meshes']} meshes, {info['bytes'] / 1e6:.1f} MB)")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
