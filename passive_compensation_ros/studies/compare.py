"""
compare: one scenario under each controller (same plant, start and rates); a table and a figure.

Runs the scenario through the ROS loop (run_scenario, lockstep) under the paper's law with plain
hold, the paper's law with the energy mode, Li-Horowitz PVFC (pvfc_controller, the YAML's
pvfc_controller section) and, where the field is a task-space one, Kronander-Billard passive DS
(passive_ds_controller, its section), at each rate. It is a study
(config/studies/compare_fig6.yaml is Fig. 6's): the runs go to Dask's workers in parallel, each
is recorded (<out>/runs/<run_key>/run.mcap) and measured from its recording by ``measure``. Writes
<out>/compare.md (the table), compare.json, compare.png, and the study's results.parquet and
study.md; run again, it runs only what <out> lacks.

  compare config/fig6_lines.yaml [--rates 100 1000] [--duration 20] [--out runs/compare/fig6_lines]
                                 [--workers N] [--scheduler ADDRESS]

Columns: the robot's kinetic-energy drift (max - min) / initial, before any push; the drift of the
energy the controller keeps (U_k, or U_k + U for a potential; K_bar = robot + flywheel for PVFC,
with the true arm's kinetic energy; W = U_k + lambda_1 V_c + tank for passive DS, its own); the
worst angle between qdot and the line of w over the last 2 s; the tip's direction spread over
the last 2 s (straight lines through the origin, constant fields); the peak |tau|; and, where
the scenario pushes, where the push's energy went (the robot's kinetic energy after minus before;
PVFC's flywheel).
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from .batch import study_batch
from ..analysis import metrics
from ..fields.constant import ConstantField
from ..recording import runs

#: (label, controller node, overrides of its parameters)
CONTROLLERS = (
    ('ours, plain hold', 'passive_controller', {'energy_correction.enabled': False}),
    ('ours, energy mode', 'passive_controller', {'energy_correction.enabled': True}),
    ('PVFC (Li-Horowitz)', 'pvfc_controller', {}),
    ('passive DS (Kronander-Billard)', 'passive_ds_controller', {}),
)


def controllers(config: str) -> tuple:
    """Return CONTROLLERS for the scenario: passive DS only where its field is a task-space one."""
    from ..params import scenario

    p = scenario.load(config).get('passive_controller', {})
    kind = p.get('field.type', 'constant')
    task = kind == 'task_curve' or (kind == 'potential' and p.get('potential.space', 'task')
                                    == 'task')
    return tuple(c for c in CONTROLLERS if task or c[1] != 'passive_ds_controller')


def measure(path: str) -> dict:
    """Return the comparison's numbers of one recorded run."""
    r = runs.load(path)
    s = metrics.series(r)
    m = metrics.metrics(r, s)
    t, et = s['t'], s['energy_topic']
    pulses = [p for p in r.pulses() if p[0] + p[1] < t[-1]]
    before = t < min(p[0] for p in pulses) if pulses else np.ones(t.shape, bool)
    k = s['kinetic'][before]
    last = t >= t[-1] - 2.0
    angle = np.degrees(s['angle'][last])
    out = {
        'kinetic_drift': float(np.ptp(k) / k[0]),
        'kept_drift': (
            _augmented(t, s['kinetic'], et, before) if 'flywheel' in et
            else _storage(et, t, before) if 'storage' in et else _kept(m)
        ),
        # to the line of w: the paper's law tracks along +w or -w (Objective 1), PVFC along +V
        'angle_deg': float(np.nanmax(np.minimum(angle, 180.0 - angle))),
        'peak_torque': m['max_abs_torque'],
    }
    field = s['field']
    if isinstance(field, ConstantField):  # straight tip lines through the origin (Fig. 6, 8)
        d = metrics.tip_direction_deg(s['tip'][last])
        out['tip_spread_deg'] = float(np.ptp(d))
    if 'curve_distance_max_after_settle_m' in m:  # a curve: how close the tip stays to it
        out['curve_distance_m'] = m['curve_distance_max_after_settle_m']
    if field.has_potential and getattr(field.potential, 'target', None) is not None:
        out['target_distance_m'] = float(np.linalg.norm(
            s['tip3'][-1][: len(field.potential.target)] - field.potential.target))
    if pulses:
        out['push_kinetic_change'] = m['kinetic_change_by_push']
        if 'flywheel' in et:
            t1 = max(p[0] + p[1] for p in pulses)
            fly = et['flywheel']
            out['push_flywheel_change'] = float(
                fly[et['t'] > t1 + 1e-9][0] - fly[et['t'] < pulses[0][0]][-1]
            )
    return out


def _augmented(t, kinetic, et, before) -> float:
    """
    Return PVFC's K_bar drift with the true arm's kinetic energy (before any push).

    The energy topic's K_bar uses the controller's own model: under a wrong model (Fig. 8) it is
    not the arm's. The flywheel's energy is the controller's own, whatever the model.
    """
    i = np.searchsorted(et['t'], t)
    ok = (i < len(et['t'])) & before
    K = kinetic[ok] + et['flywheel'][i[ok]]
    return float(np.ptp(K) / K[0])


def _storage(et, t, before) -> float:
    """Return passive DS's W = U_k + lambda_1 V_c + s drift (its own model) before a push."""
    W = et['storage'][np.isin(et['t'], t[before])]
    return float(np.ptp(W) / W[0])


def _kept(m: dict) -> float:
    """Return the drift of the energy the paper's law keeps (U_k, or U_k + U) before a push."""
    for key in ('kinetic_drift_before_push', 'total_energy_drift', 'kinetic_drift'):
        if key in m:
            return m[key]
    return float('nan')


def spec(config: str, rates=(100.0, 1000.0), duration=None) -> dict:
    """Return the comparison as a study spec: a case per controller, crossed with the rates."""
    body = {
        'scenario': config,
        'loop': 'ros',
        'sweep': {'robot_sim.rate_hz': [float(r) for r in rates]},
        'cases': [
            {'label': label, **({'controller': node} if node != 'passive_controller' else {}),
             **{f'{node}.{k}': v for k, v in over.items()}}
            for label, node, over in controllers(config)
        ],
        'recordings': True,
        'measure': f'{__name__}:measure',
    }
    if duration is not None:
        body['duration'] = float(duration)
    return {'study': body}


def rows_of(rows) -> list:
    """Return the table's rows from the study's: [{label, rate_hz, path, **measure}]."""
    keys = [k for k, _ in COLUMNS]
    return [dict(label=r['case'], rate_hz=r['robot_sim.rate_hz'], path=r['recording'],
                 **{k: r[k] for k in keys if r.get(k) is not None}) for r in rows]


COLUMNS = (
    ('kinetic_drift', 'robot U_k drift'),
    ('kept_drift', 'kept-energy drift'),
    ('angle_deg', 'worst angle to the line of w, last 2 s [deg]'),
    ('tip_spread_deg', 'tip spread, last 2 s [deg]'),
    ('curve_distance_m', 'tip to the curve, max after settle [m]'),
    ('target_distance_m', 'tip to the target at the end [m]'),
    ('peak_torque', 'peak abs tau [N m]'),
    ('push_kinetic_change', 'push: robot U_k change [J]'),
    ('push_flywheel_change', 'push: flywheel change [J]'),
)


def table(rows, name: str) -> str:
    """Return the Markdown table of the rows."""
    cols = [(k, h) for k, h in COLUMNS if any(k in r for r in rows)]
    lines = [
        f'{name}: each controller through the ROS loop (lockstep), same plant and start',
        '',
        '| controller | rate | ' + ' | '.join(h for _, h in cols) + ' |',
        '| --- | --- |' + ' --- |' * len(cols),
    ]
    for r in rows:
        cells = [_fmt(r.get(k)) for k, _ in cols]
        lines.append(f'| {r["label"]} | {r["rate_hz"]:g} Hz | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def _fmt(v) -> str:
    if v is None:
        return '—'
    return f'{v:.2e}' if v != 0 and (abs(v) < 1e-2 or abs(v) >= 1e4) else f'{v:.3f}'


def figure(rows, path: str, name: str) -> str:
    """Write the robot's kinetic energy (and PVFC's flywheel and K_bar) over time, per rate."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    rates = sorted({r['rate_hz'] for r in rows})
    fig, axes = plt.subplots(1, len(rates), figsize=(6.0 * len(rates), 3.8), squeeze=False)
    for ax, rate in zip(axes[0], rates):
        for r in (r for r in rows if r['rate_hz'] == rate):
            run_ = runs.load(r['path'])
            t, q, qdot, _, _ = run_.joint_states()
            plant = run_.plant_model()
            k = [plant.kinetic_energy(a, b) for a, b in zip(q, qdot)]
            ax.plot(t, k, lw=1.0, label=f'{r["label"]}: robot $U_k$')
            et = run_.energy()
            if 'flywheel' in et:
                ax.plot(et['t'], et['flywheel'], lw=0.8, ls=':', label='PVFC flywheel')
                ax.plot(et['t'], et['augmented'], lw=0.8, ls='--', label=r'PVFC $\bar K$')
        ax.set_title(f'{name} at {rate:g} Hz')
        ax.set_xlabel('t [s]')
        ax.set_ylabel('energy [J]')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc='best')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='compare', description=__doc__, allow_abbrev=False,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument('config', help='scenario YAML, e.g. config/fig6_lines.yaml')
    ap.add_argument('--rates', type=float, nargs='+', default=[100.0, 1000.0], metavar='HZ')
    ap.add_argument('--duration', type=float, help='override robot_sim.duration [s]')
    ap.add_argument('--out', help='output folder (default runs/compare/<scenario>; what it '
                    'holds of the same runs is kept)')
    ap.add_argument('--workers', type=int, help='Dask worker processes (default one per core; '
                    '0: one run after the other, in this process)')
    ap.add_argument('--scheduler', help='a running Dask scheduler (default: a local cluster)')
    a = ap.parse_args(argv)
    if any(not (r > 0 and np.isfinite(r)) for r in a.rates):
        ap.error(f'--rates must be finite numbers > 0, got {a.rates}')
    if a.duration is not None and not (a.duration > 0 and np.isfinite(a.duration)):
        ap.error(f'--duration must be a finite number > 0, got {a.duration}')
    name = os.path.splitext(os.path.basename(a.config))[0]
    out = a.out or os.path.join('runs', 'compare', name)
    return study_batch(
        spec(os.path.abspath(a.config), a.rates, a.duration), out, 'compare', rows_of,
        lambda rows: table(rows, name), lambda rows, path: figure(rows, path, name),
        workers=a.workers, scheduler=a.scheduler,
    )


if __name__ == '__main__':
    raise SystemExit(main())
