"""
study: a parameter sweep of any scenario on Dask, resumable, with its table and figures.

  study SPEC.yaml [--out DIR] [--workers N] [--scheduler ADDRESS]
  study DIR --report

SPEC.yaml holds one key, ``study:`` (see spec.py, docs/studies.md). DIR (default
runs/study/<spec name>) gets rows/ (one file per finished run), results.parquet, study.md and
the figures. Running the same spec again runs only what DIR lacks. ``--workers 0`` runs the points
one after the other in this process, without Dask.
"""

from __future__ import annotations

import argparse
import os
import sys

from . import engine, report, spec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='study', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('spec', help='a study spec (YAML), or with --report a study folder')
    ap.add_argument('--out', help='output folder (default runs/study/<spec name>)')
    ap.add_argument('--workers', type=int, help='worker processes of the local cluster '
                    '(default: one per core; 0: no Dask, in this process)')
    ap.add_argument('--scheduler', help='the address of a running Dask scheduler '
                    '(default: DASK_SCHEDULER_ADDRESS, else a local cluster)')
    ap.add_argument('--report', action='store_true',
                    help='redraw study.md and the figures of a study folder; run nothing')
    ap.add_argument('--no-progress', action='store_true', help='no progress bar')
    a = ap.parse_args(argv)
    try:
        if a.report:
            return _report(a.spec)
        study = spec.load(a.spec)
    except spec.SpecError as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    if a.workers is not None and a.workers < 0:
        ap.error('--workers must be >= 0')
    out = a.out or os.path.join('runs', 'study', os.path.splitext(os.path.basename(a.spec))[0])
    _keep_spec(a.spec, out)
    try:
        rows = engine.execute(study, out, workers=a.workers, scheduler=a.scheduler,
                              progress=not a.no_progress)
    except KeyboardInterrupt:
        print(f'stopped: {out}/{engine.RESULTS} holds the runs that finished; run the same '
              'command again to go on', file=sys.stderr)
        return 130
    for p in report.write(study, rows, out):
        print(p)
    failed = sum(r.get('status') != 'ok' for r in rows)
    print(f'{len(rows)} runs, {failed} failed: {os.path.join(out, engine.RESULTS)}')
    return 1 if failed else 0


def _keep_spec(path: str, out: str) -> None:
    """Keep the spec beside its results (``--report`` reads it from there)."""
    import shutil

    os.makedirs(out, exist_ok=True)
    dst = os.path.join(out, 'spec.yaml')
    if os.path.abspath(path) != os.path.abspath(dst):
        shutil.copyfile(path, dst)


def _report(out: str) -> int:
    path = os.path.join(out, 'spec.yaml')
    if not os.path.isfile(os.path.join(out, engine.RESULTS)) or not os.path.isfile(path):
        print(f'[ERROR] {out} is no study folder (no {engine.RESULTS} and spec.yaml)',
              file=sys.stderr)
        return 2
    study = spec.load(path)
    for p in report.write(study, engine.read_results(out), out):
        print(p)
    return 0
