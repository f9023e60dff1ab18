"""
Running a study on Dask: one task per run, resumable, interruptible, every row exactly once.

Each finished run is a file ``OUT/rows/<run_key>.json`` (written whole, then renamed), the run key
being the hash of its full parameter set. Starting again skips every key that finished ``ok``, so
a study that was stopped, or whose spec grew, runs only what is missing. ``results.parquet`` is
made from the rows of the spec's points at the end, and also when the study is interrupted.
With ``recordings: true`` each ros run's folder is kept as ``OUT/runs/<run_key>/``; on a cluster,
OUT must then be a folder every worker can write (a shared file system).

The engine is Dask distributed: a ``LocalCluster`` of one single-threaded worker process per core
by default, or an existing cluster (``--scheduler tcp://host:8786``). A worker that dies mid-run
is Dask's to handle: the scheduler gives its runs to another worker. ``workers=0`` runs the points
one after the other in this process, without Dask (the reference the cluster's rows equal).
"""

from __future__ import annotations

import json
import os
import sys

from . import run

ROWS = 'rows'
RUNS = 'runs'  # the recordings, with spec recordings: true (a folder every worker can reach)
RESULTS = 'results.parquet'


def rows_done(out: str) -> dict:
    """Return {run_key: row} of the rows a study's folder holds."""
    folder = os.path.join(out, ROWS)
    done = {}
    for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else ():
        if name.endswith('.json'):
            try:
                with open(os.path.join(folder, name), encoding='utf-8') as f:
                    r = json.load(f)
            except (OSError, ValueError):  # a row cut short: run it again
                continue
            done[r['run_key']] = r
    return done


def save_row(out: str, r: dict) -> None:
    """Write one row, whole or not at all."""
    folder = os.path.join(out, ROWS)
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f'{r["run_key"]}.json')
    with open(path + '.tmp', 'w', encoding='utf-8') as f:
        json.dump(r, f, default=float)
    os.replace(path + '.tmp', path)


def write_results(out: str, rows: list) -> str:
    """Write results.parquet (one row per run, a column per swept parameter and metric)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    keys = list(dict.fromkeys(k for r in rows for k in r))
    table = pa.Table.from_pylist([{k: r.get(k) for k in keys} for r in rows])
    path = os.path.join(out, RESULTS)
    pq.write_table(table, path + '.tmp')
    os.replace(path + '.tmp', path)
    return path


def read_results(out: str) -> list:
    """Return the rows of a study's results.parquet."""
    import pyarrow.parquet as pq

    return pq.read_table(os.path.join(out, RESULTS)).to_pylist()


def execute(study, out: str, *, workers: int | None = None, scheduler: str | None = None,
            progress: bool = True, grace: float = 30.0, say=print) -> list:
    """
    Run every point of ``study`` that ``out`` lacks; return all its rows, in the spec's order.

    Ctrl-C stops dispatching: the runs in flight finish (cancelled after ``grace`` s), the
    results are written with what is done, and KeyboardInterrupt goes on up.
    """
    os.makedirs(out, exist_ok=True)
    points = study.points()
    keys = [study.run_key(p) for p in points]
    done = {k: r for k, r in rows_done(out).items() if r.get('status') == 'ok'}
    todo = [(k, p) for k, p in zip(keys, points) if k not in done]
    todo = list({k: (k, p) for k, p in todo}.values())  # a point given twice runs once
    say(f'{len(points)} runs: {len(points) - len(todo)} already in {out}, {len(todo)} to run')
    bar = _Bar(len(points), len(points) - len(todo), progress)
    try:
        if todo and workers == 0 and not scheduler:
            _serial(study, todo, out, done, bar)
        elif todo:
            _on_dask(study, todo, out, done, bar, workers, scheduler, grace, say)
    finally:
        bar.close()
        rows = [done[k] for k in dict.fromkeys(keys) if k in done]
        if rows:
            write_results(out, rows)
    return rows


def keep(study, out: str, key: str):
    """Return the folder a run's recording is kept in (OUT/runs/<run_key>), or None."""
    return os.path.join(os.path.abspath(out), RUNS, key) if study.recordings else None


def _serial(study, todo, out, done, bar) -> None:
    for key, point in todo:
        r = run.row(study, point, keep(study, out, key))
        save_row(out, r)
        done[key] = r
        bar.update(r)


def _on_dask(study, todo, out, done, bar, workers, scheduler, grace, say) -> None:
    import logging

    from distributed import as_completed, Client, LocalCluster, wait

    scheduler = scheduler or os.environ.get('DASK_SCHEDULER_ADDRESS')
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=':0' if _has_dashboard() else None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        link = getattr(client, 'dashboard_link', None) if _has_dashboard() or scheduler else None
        say(f'dask: {len(client.scheduler_info()["workers"])} workers at '
            f'{client.scheduler.address}' + (f'; dashboard {link}' if link else ''))
        futures = {client.submit(run.row, study, p, keep(study, out, k), key=f'run-{k}',
                                 pure=False): k for k, p in todo}
        try:
            for fut in as_completed(futures):
                _take(fut, futures, out, done, bar)
        except KeyboardInterrupt:
            _interrupted(client, futures, out, done, bar, grace, say, wait)
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _take(fut, futures, out, done, bar) -> None:
    r = fut.result()
    save_row(out, r)
    done[futures[fut]] = r
    bar.update(r)


def _interrupted(client, futures, out, done, bar, grace, say, wait) -> None:
    """Cancel what has not started, let what runs finish (``grace`` s at most), keep it."""
    pending = [f for f in futures if not f.done()]
    running = {k for keys in client.processing().values() for k in keys}
    flying = [f for f in pending if f.key in running]
    client.cancel([f for f in pending if f.key not in running])
    say(f'\ninterrupted: {len(flying)} run(s) in flight, finishing them (at most {grace:g} s)')
    finished, rest = ((), ())
    if flying:
        finished, rest = wait(flying, timeout=grace, return_when='ALL_COMPLETED')
    for f in finished:
        if f.status == 'finished':
            _take(f, futures, out, done, bar)
    client.cancel(list(rest))


def _has_dashboard() -> bool:
    try:
        import bokeh  # noqa: F401 - Dask's dashboard needs it
    except ImportError:
        return False
    return True


class _Bar:
    """done/total, failures and the ETA (tqdm), or nothing."""

    def __init__(self, total, initial, on):
        self.failed = 0
        self.tqdm = None
        if on:
            from tqdm import tqdm

            self.tqdm = tqdm(total=total, initial=initial, unit='run', file=sys.stderr,
                             dynamic_ncols=True)

    def update(self, r) -> None:
        if r.get('status') != 'ok':
            self.failed += 1
        if self.tqdm is not None:
            self.tqdm.set_postfix(failed=self.failed, refresh=False)
            self.tqdm.update(1)

    def close(self) -> None:
        if self.tqdm is not None:
            self.tqdm.close()
