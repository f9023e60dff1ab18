"""What the batch commands (run_scenario, compare, sensor_study) share: folders, exit codes."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from ..nodes.parameters import ConfigError
from ..params import scenario


class RunFailed(RuntimeError):
    """The run could not go on (the sim's state went bad, the loop did not close): exit 1."""


def positive_number(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'must be a number, got {text!r}') from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text}')
    return v


def free_folder(path: str) -> str:
    """Return ``path`` if it holds no run yet, else the first free one of path-2, path-3, ..."""
    if not os.path.exists(os.path.join(path, 'run.mcap')):
        return path
    i = 2
    while os.path.exists(f'{path}-{i}'):
        i += 1
    return f'{path}-{i}'


def exit_code(job) -> int:
    """Run ``job()``; return 0, or 2 for a bad file or parameter, 1 for a run that failed."""
    try:
        job()
    except (ConfigError, scenario.ScenarioError, OSError) as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    except RunFailed as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 1
    return 0


def study_batch(doc: dict, out: str, stem: str, rows_of, text_of, figure_of, *,
                workers=None, scheduler=None, progress=True) -> int:
    """
    Run the study ``doc`` into <out> on Dask; write study.md and <out>/<stem>.md, .json and .png.

    For the commands that are studies (compare, sensor_study): ``rows_of`` turns the study's rows
    into the command's. The spec is kept as <out>/spec.yaml: ``study <out> --report`` redraws,
    and the same command again runs only what <out> lacks. Ctrl-C: the runs that finished are
    kept (exit 130); a run that failed: its error, exit 1.
    """
    import yaml

    from .study import engine, report, spec

    try:
        study = spec.parse(doc, os.getcwd())
    except spec.SpecError as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, 'spec.yaml'), 'w', encoding='utf-8') as f:
        yaml.safe_dump(doc, f, sort_keys=False)
    try:
        rows = engine.execute(study, out, workers=workers, scheduler=scheduler,
                              progress=progress)
    except KeyboardInterrupt:
        print(f'stopped: the runs that finished are in {out}; the same command goes on',
              file=sys.stderr)
        return 130
    report.write(study, rows, out)
    failed = [r for r in rows if r.get('status') != 'ok']
    for r in failed:
        print(f'[ERROR] {r.get("case", "")} {r["run_key"]}: {r["error"]}', file=sys.stderr)
    if failed:
        return 1
    mine = rows_of(rows)
    text = text_of(mine)
    with open(os.path.join(out, f'{stem}.md'), 'w') as f:
        f.write(text)
    with open(os.path.join(out, f'{stem}.json'), 'w') as f:
        json.dump(mine, f, indent=2)
    print(text)
    print(f'figure {figure_of(mine, os.path.join(out, stem + ".png"))}')
    return 0
