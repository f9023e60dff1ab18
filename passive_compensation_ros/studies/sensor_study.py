"""
sensor_study: what passivity survives measured, not given, states (one table, one figure).

Runs Fig. 6 through the ROS loop (run_scenario, lockstep, the energy mode on) before its push, for
each sensor (robot_sim sensor.*) x velocity source (passive_controller velocity.*) x rate, and
measures every run from its recording, against the plant's true state (robot_sim/true_state):

  true U_k drift   (max - min) / initial of the true kinetic energy
  injected [J]     the most energy the commands put into the true robot beyond its start,
                   max_k sum_j tau_j . (q_j+1 - q_j) over the true positions
  angle [deg]      the worst true angle between qdot and the line of w over the last 2 s
  dtau rms [N m]   the RMS change of the command between samples (what the estimate costs the
                   motors)

  python -m passive_compensation_ros.studies.sensor_study [config/fig6_lines.yaml] [--duration 10]
                                 [--rates 100 1000] [--out DIR] [--workers N] [--scheduler ADDRESS]

It is a study (config/studies/sensors_fig6.yaml is Fig. 6's): a case per sensor and velocity
source, crossed with the rates, on Dask's workers in parallel; each run is recorded in
<out>/runs/<run_key>/ and measured by ``measure``. Run again, it runs only what <out> lacks.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from .batch import study_batch
from ..analysis import metrics
from ..recording import runs

#: (label, robot_sim sensor.* settings)
SENSORS = (
    ('exact', {}),
    ('2^20 counts, position only', {'sensor.encoder_counts': 2**20, 'sensor.velocity': 'none'}),
    ('2^16 counts, position only', {'sensor.encoder_counts': 2**16, 'sensor.velocity': 'none'}),
    ('2^12 counts, position only', {'sensor.encoder_counts': 2**12, 'sensor.velocity': 'none'}),
    ('2^16 counts, differenced velocity',
     {'sensor.encoder_counts': 2**16, 'sensor.velocity': 'differenced'}),
    ('exact q, velocity noise 1e-3 rad/s', {'sensor.velocity_noise': 1e-3}),
    ('position noise 1e-5 rad, position only',
     {'sensor.position_noise': 1e-5, 'sensor.velocity': 'none'}),
)
#: (label, passive_controller velocity.* settings)
SOURCES = (
    ('measured', {'velocity.source': 'measured'}),
    ('difference', {'velocity.source': 'difference'}),
    ('filter 50 Hz', {'velocity.source': 'filter', 'velocity.cutoff_hz': 50.0}),
    ('observer 200 rad/s', {'velocity.source': 'observer', 'velocity.bandwidth': 200.0}),
    ('observer 50 rad/s', {'velocity.source': 'observer', 'velocity.bandwidth': 50.0}),
)


def _tolerance(sensor: dict) -> dict:
    """Return the account's plausibility tolerance at two counts of a coarse encoder."""
    counts = sensor.get('sensor.encoder_counts', 0)
    if counts and 2 * (2 * np.pi / counts) > 1e-4:
        return {'energy_correction.position_tolerance': float(2 * (2 * np.pi / counts))}
    return {}


def cases():
    """Yield (sensor label, source label, robot_sim and passive_controller overrides)."""
    for label, sensor in SENSORS:
        reports = sensor.get('sensor.velocity', 'exact') != 'none'
        for source, settings in SOURCES:
            if source == 'measured' and not reports:
                continue
            yield label, source, dict(sensor), dict(settings, **_tolerance(sensor))


def measure(path: str) -> dict:
    """Return the study's numbers of one run, from the plant's true states."""
    r = runs.load(path)
    t, q, qdot, effort, _ = r.true_states()
    plant = r.plant_model()
    K = np.array([plant.kinetic_energy(a, b) for a, b in zip(q, qdot)])
    # effort[k] is the torque applied over the step that ends at t_k
    step_work = np.einsum('ij,ij->i', effort[1:], np.diff(q, axis=0))
    work = np.concatenate([[0.0], np.cumsum(step_work)])
    s = metrics.series(r)
    last = t >= t[-1] - 2.0
    angle = np.degrees(s['angle'][last])
    cmds = r.commands()
    return {
        'true_kinetic_drift': float(np.ptp(K) / K[0]),
        'injected_J': float(work.max()),
        'angle_deg': float(np.nanmax(np.minimum(angle, 180.0 - angle))),
        'dtau_rms': float(np.sqrt(np.mean(np.diff(cmds, axis=0) ** 2))) if len(cmds) > 1 else 0,
    }


def label(sensor: str, source: str) -> str:
    """Return the name of a case (the study's ``case`` column)."""
    return f'{sensor}; velocity.source {source}'


def spec(config: str, rates=(100.0, 1000.0), duration=10.0) -> dict:
    """Return the sensor study as a study spec: a case per sensor and source, x the rates."""
    items = [
        {'label': label(sensor, source), **{f'robot_sim.{k}': v for k, v in sim.items()},
         **{f'passive_controller.{k}': v for k, v in ctl.items()}}
        for sensor, source, sim, ctl in cases()
    ]
    return {'study': {
        'scenario': config, 'loop': 'ros', 'duration': float(duration),
        'sweep': {'robot_sim.rate_hz': [float(r) for r in rates]},
        'cases': items, 'recordings': True, 'measure': f'{__name__}:measure',
    }}


def rows_of(rows) -> list:
    """Return the table's rows from the study's: [{sensor, source, rate_hz, path, **measure}]."""
    names = {label(a, b): (a, b) for a, b, _, _ in cases()}
    keys = ('true_kinetic_drift', 'injected_J', 'angle_deg', 'dtau_rms')
    return [dict(sensor=names[r['case']][0], source=names[r['case']][1],
                 rate_hz=r['robot_sim.rate_hz'], path=r['recording'], **{k: r[k] for k in keys})
            for r in rows]


def table(rows) -> str:
    lines = [
        '| sensor | velocity.source | rate | true U_k drift | injected [J] '
        '| angle, last 2 s [deg] | dtau rms [N m] |',
        '| --- | --- | --- | --- | --- | --- | --- |',
    ]
    for r in rows:
        lines.append(
            f'| {r["sensor"]} | {r["source"]} | {r["rate_hz"]:g} Hz | '
            f'{r["true_kinetic_drift"]:.2e} | {r["injected_J"]:.2e} | {r["angle_deg"]:.3g} | '
            f'{r["dtau_rms"]:.2e} |'
        )
    return '\n'.join(lines) + '\n'


def figure(rows, path: str) -> str:
    """Write true U_k drift per sensor and source (one panel per rate, log scale)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    rates = sorted({r['rate_hz'] for r in rows})
    labels = [s for s, _ in SENSORS]
    fig, axes = plt.subplots(1, len(rates), figsize=(7.0 * len(rates), 4.6), squeeze=False)
    for ax, rate in zip(axes[0], rates):
        for j, (source, _) in enumerate(SOURCES):
            xs, ys = [], []
            for i, label in enumerate(labels):
                for r in rows:
                    if (r['rate_hz'], r['sensor'], r['source']) == (rate, label, source):
                        xs.append(i + 0.16 * (j - 2))
                        ys.append(max(r['true_kinetic_drift'], 1e-16))
            ax.bar(xs, ys, width=0.15, label=source, log=True)
        ax.axhline(1e-6, color='k', lw=0.8, ls='--', label='1e-6')
        ax.set_xticks(range(len(labels)), labels, rotation=30, ha='right', fontsize=7)
        ax.set_ylabel('true kinetic-energy drift (max - min) / initial')
        ax.set_title(f'Fig. 6 before the push, energy mode, {rate:g} Hz')
        ax.legend(fontsize=7, title='velocity.source', title_fontsize=7)
        ax.grid(True, axis='y', alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='sensor_study', description=__doc__, allow_abbrev=False,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('config', nargs='?', default=os.path.join('config', 'fig6_lines.yaml'))
    ap.add_argument('--rates', type=float, nargs='+', default=[100.0, 1000.0], metavar='HZ')
    ap.add_argument('--duration', type=float, default=10.0, help='[s] (Fig. 6 pushes at 10 s)')
    ap.add_argument('--out', default=os.path.join('runs', 'sensor_study'))
    ap.add_argument('--workers', type=int, help='Dask worker processes (default one per core; '
                    '0: one run after the other, in this process)')
    ap.add_argument('--scheduler', help='a running Dask scheduler (default: a local cluster)')
    a = ap.parse_args(argv)
    if any(not (r > 0 and np.isfinite(r)) for r in a.rates) or not (
        0 < a.duration <= 10.0
    ):
        ap.error('--rates must be > 0 and --duration in (0, 10] s (before the push)')
    return study_batch(
        spec(os.path.abspath(a.config), a.rates, a.duration), a.out, 'sensor_study', rows_of,
        table, figure, workers=a.workers, scheduler=a.scheduler,
    )


if __name__ == '__main__':
    raise SystemExit(main())
