"""Section 11: studies at scale: one offline run against the plant step, 1 and 2 Dask workers."""

from __future__ import annotations

import tempfile
import time

import numpy as np

from .common import config


def bench_offline_run(duration: float = 2.0) -> dict:
    """Time one offline Fig. 6 run (energy mode, 1 kHz) against the bare plant step in it."""
    from ...model.robot import RobotModel
    from ...sim.robot import RK4Integrator
    from ..study import run, spec

    s = spec.parse({'study': {'scenario': config('fig6_lines'), 'duration': duration}})
    point = s.points()[0]
    run.row(s, point)  # imports, the URDF, the first scenario read: once per worker, not per run
    t0 = time.perf_counter()
    row = run.row(s, point)
    wall = time.perf_counter() - t0
    arm = RobotModel.two_link()
    rk = RK4Integrator(arm, 1e-3)
    q, v, tau = np.array([0.3, 2.0]), np.array([0.2, -0.5]), np.zeros(2)
    times = []
    for _ in range(2000):
        a = time.perf_counter()
        rk.step(q, v, tau)
        times.append(time.perf_counter() - a)
    steps = round(duration * 1000)
    return {'status': row['status'], 'wall_s': wall, 'us_per_step': 1e6 * wall / steps,
            'plant_us_per_step': 1e6 * float(np.median(times)), 'runs_per_s': 1.0 / wall}


def bench_scaling(runs: int = 200, duration: float = 2.0, workers=(1, 2)) -> list:
    """Run one study of ``runs`` runs on each worker count: wall time, speed-up, overhead/task."""
    from ..study import engine, spec

    s = spec.parse({'study': {'scenario': config('fig6_lines'), 'duration': duration,
                              'sweep': {'passive_controller.beta': {'lin': [1.0, 2.0],
                                                                    'n': runs}}}})
    out = []
    for n in workers:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            rows = engine.execute(s, tmp, workers=n, progress=False, say=lambda m: None)
            wall = time.perf_counter() - t0
        busy = sum(r['wall_s'] for r in rows)  # the runs' own time, summed over the workers
        out.append({'workers': n, 'runs': len(rows), 'wall_s': wall,
                    'failed': sum(r['status'] != 'ok' for r in rows),
                    'overhead_per_task': (wall * n - busy) / busy})
    return out


def section_11(a) -> None:
    """Run and print section 11: studies at scale."""
    r = bench_offline_run()
    print('\n11. studies: one offline Fig. 6 run (2 s at 1 kHz, energy mode) and a 200-run study')
    print(f'   one run: {r["wall_s"]:.2f} s, {r["us_per_step"]:.0f} us per step (the bare RK4 '
          f'plant step: {r["plant_us_per_step"]:.0f} us), {r["runs_per_s"]:.1f} runs/s')
    rows = bench_scaling()
    base = rows[0]['wall_s']
    print(f'   {"workers":>7s} {"runs":>5s} {"wall s":>7s} {"speed-up":>8s} '
          f'{"overhead/task":>13s}')
    for x in rows:
        print(f'   {x["workers"]:7d} {x["runs"]:5d} {x["wall_s"]:7.1f} {base / x["wall_s"]:8.2f} '
              f'{100 * x["overhead_per_task"]:12.1f}%', flush=True)
