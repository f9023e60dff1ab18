"""
The same wall under six controllers: ours (two), two a user would pick, PVFC and passive DS.

    python -m passive_compensation_ros.studies.wall config/two_link_wall.yaml --out DIR

Every run is the scenario's closed loop offline (integration.simulate), on its MuJoCo plant with
its boxes, at 100 Hz and 1 kHz, the command held over each sample (zero-order hold):

- ours: the paper's law with the scenario's speed regulator and tank, plain hold or energy mode;
- impedance: tau = J' (K (x_d - x) + D (xdot_d - xdot)) (- d qdot on a redundant arm) + G, a
  task-space spring-damper on a point x_d(t) that laps the same circle at the tip speed of ours at
  the start (what a user would write first; passive with respect to the reference's motion, blind
  to energy);
- velocity tracking: computed torque on the field's velocity, tau = M (K_v (qdot_d - qdot)) +
  C qdot + G with qdot_d = w sqrt(2 U* / <w, w>): it asks for the target speed along w, and when
  the wall stops the tip it pushes to get it back;
- PVFC (Li-Horowitz, control.pvfc): V = w with its flywheel (the scenario's pvfc_controller
  section, E_bar not checked against the configuration grid), the 'exchange' update;
- passive DS (Kronander-Billard, control.passive_ds): F = -D (xdot - f(x)) with f = ds.speed v(x)
  and its tank (the scenario's passive_ds_controller section).

Measured per run: the tip's mean distance to the curve over the second half of the run, the
peak |tau|, the peak contact force, the energy the controller put in while touching (the
positive part of its work tau . dq over the contact samples), the controller's net work beyond
what its tank paid (ours, passive DS; PVFC: its flywheel) or overall (the two baselines, which
have no tank), both less the work of
the gravity compensation that lifts the arm (storage: V(q) - V(q_0)), the largest kinetic
energy, and whether the run stayed bounded. Writes interaction.md, interaction.json and
interaction.png.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from ..params import build, scenario
from ..sim.robot import simulate

RATES = (100.0, 1000.0)
#: The plant integrates contact at this rate whatever the loop's (substeps = PLANT_HZ / rate).
PLANT_HZ = 10_000.0
#: A run whose kinetic energy exceeds this many times its start has gone unstable.
UNSTABLE_FACTOR = 20.0


class _Out:
    __slots__ = ('tau',)

    def __init__(self, tau):
        self.tau = tau


class ImpedanceTracker:
    """
    tau = J' (K (x_d - x) + D (xdot_d - xdot)) - d qdot + G: a spring on a point on the circle.

    The joint damping d (0 on an arm with no null space) keeps a redundant arm's self-motion, which
    the task-space spring does not see, from drifting.
    """

    def __init__(self, model, field, tip_speed: float, K: float = 200.0, D: float = 20.0,
                 x0=None, joint_damping: float | None = None):
        self.model, self.K, self.D = model, K, D
        self.d = (0.5 if model.n > field.m else 0.0) if joint_damping is None else joint_damping
        self.c, self.r, self.sense = field.center, field.radius, field.sense
        self.a = np.cross(field.normal, [1.0, 0.0, 0.0])
        if np.linalg.norm(self.a) < 1e-9:
            self.a = np.cross(field.normal, [0.0, 1.0, 0.0])
        self.a = self.a / np.linalg.norm(self.a)
        self.b = np.cross(field.normal, self.a)
        self.omega = self.sense * tip_speed / self.r  # [rad/s] along the circle
        d = (np.asarray(x0, dtype=float) - self.c) if x0 is not None else self.a
        self.phase0 = math.atan2(float(d @ self.b), float(d @ self.a))

    def reference(self, t: float):
        th = self.phase0 + self.omega * t
        x = self.c + self.r * (math.cos(th) * self.a + math.sin(th) * self.b)
        v = self.r * self.omega * (-math.sin(th) * self.a + math.cos(th) * self.b)
        return x, v

    def command(self, t, q, qdot, applied=None):
        x, J = self.model.tip_kinematics(q)
        xd, vd = self.reference(t)
        f = self.K * (xd - x) + self.D * (vd - J @ qdot)
        return _Out(J.T @ f - self.d * qdot + self.model.gravity_torque(q))


class VelocityTracker:
    """Computed torque on w: tau = M K_v (qdot_d - qdot) + C qdot + G, qdot_d ~ w at U_k = U*."""

    def __init__(self, model, field, kinetic: float, Kv: float = 20.0):
        self.model, self.field, self.kinetic, self.Kv = model, field, kinetic, Kv

    def command(self, t, q, qdot, applied=None):
        m = self.model
        w = self.field.w(m, q)
        M = m.mass_matrix(q)
        ww = float(w @ M @ w)
        qd = w * math.sqrt(2.0 * self.kinetic / ww) if ww > 1e-12 else np.zeros_like(w)
        return _Out(M @ (self.Kv * (qd - qdot)) + m.coriolis(q, qdot) + m.gravity_torque(q))


class _Tank:
    """A controller's energy store as _row reads it: ``initial`` and ``level`` [J]."""

    def __init__(self, owner, attribute: str):
        self.owner, self.attribute = owner, attribute
        self.initial = self.level

    @property
    def level(self) -> float:
        return float(getattr(self.owner, self.attribute))


class _Recorder:
    """Runs a law and keeps, per sample, the plant's contact state and the regulator's tank."""

    def __init__(self, law, plant, speed=None):
        self.law, self.plant, self.speed, self.rows = law, plant, speed, []

    def command(self, t, q, qdot, applied=None):
        out = self.law.command(t, q, qdot, applied)
        self.rows.append((self.plant.contacts, float(np.linalg.norm(self.plant.contact_force)),
                          self.speed.level if self.speed is not None else 0.0))
        return out


def _laws(params: dict, arm, rate: float):
    """Yield (name, law, speed regulator or None) for each controller of the comparison."""
    ctl = params.get('passive_controller', {})
    sim = params['robot_sim']
    for corr, name in ((False, 'ours, plain hold'), (True, 'ours, energy mode')):
        speed = build.speed(ctl)
        law = build.sampled(ctl, speed_regulator=speed, period=1.0 / rate, correct=corr)
        yield name, law, speed
    field = build.controller(ctl).field
    q0 = np.array(sim['initial.q'], dtype=float)
    v0 = np.array(sim['initial.qdot'], dtype=float)
    x0, J0 = arm.tip_kinematics(q0)
    target = float(ctl.get('speed.target') or arm.kinetic_energy(q0, v0))
    tip_speed = float(np.linalg.norm(J0 @ v0))
    yield 'impedance (task space)', ImpedanceTracker(arm, field, tip_speed, x0=x0), None
    yield 'velocity tracking (computed torque)', VelocityTracker(arm, field, target), None
    yield from _passive_baselines(params, arm, rate)


def _passive_baselines(params: dict, arm, rate: float):
    """Yield PVFC and passive DS on the scenario's field, each with its energy store."""
    from ..control.passive_ds import SampledPassiveDS
    from ..control.pvfc import SampledPVFC
    from ..params import schema as parameter_schema

    ctl = params.get('passive_controller', {})
    for node in ('pvfc_controller', 'passive_ds_controller'):
        shared = parameter_schema.node_schema(node)
        p = dict({k: v for k, v in ctl.items() if k in shared}, **params.get(node, {}))
        if node == 'pvfc_controller':
            law, settings = build.pvfc(dict(p, period=1.0 / rate), arm, check_E_bar=False)
            pvfc = SampledPVFC(law, **settings)
            yield 'PVFC (Li-Horowitz)', pvfc, _Tank(pvfc, 'ledger')
        else:
            law, settings = build.passive_ds(p, arm)
            ds = SampledPassiveDS(law, period=1.0 / rate, **settings)
            yield 'passive DS (Kronander-Billard)', ds, _Tank(ds, 'tank')


def run(config: str, duration: float | None = None, rates=RATES) -> list:
    """Run every controller at every rate on the scenario's plant; return one row each."""
    params = scenario.load(config)
    sim = params['robot_sim']
    arm = build.model(sim)
    T = float(duration if duration is not None else sim.get('duration', 20.0))
    q0 = np.array(sim['initial.q'], dtype=float)
    v0 = np.array(sim['initial.qdot'], dtype=float)
    rows = []
    curve = build.controller(params.get('passive_controller', {})).field
    for rate in rates:
        for name, law, speed in _laws(params, arm, rate):
            plant = build.plant(dict(sim, rate_hz=rate, substeps=int(round(PLANT_HZ / rate))),
                                arm)
            rec = _Recorder(law, plant, speed)
            try:
                t, Q, V, tau = simulate(arm, rec, q0, v0, T, rate, integrator=plant)
                failed = None
            except FloatingPointError as exc:  # the plant's state went non-finite
                failed, t = str(exc), None
            row = _row(name, rate, arm, rec, speed, (t, Q, V, tau) if t is not None else None,
                       failed)
            if t is not None:
                half = t >= 0.5 * t[-1]
                row['curve_distance_mean_m'] = float(np.mean(
                    [curve.distance(arm.tip_position(x)) for x in Q[half]]))
                row['torque_max_nm'] = float(np.abs(tau).max())
            rows.append(row)
    return rows


def _row(name, rate, arm, rec, speed, run, failed) -> dict:
    row = {'controller': name, 'rate_hz': rate}
    if run is None:
        return dict(row, stable=False, failed=failed)
    t, Q, V, tau = run
    contacts, force, level = (np.array(x) for x in zip(*rec.rows))
    # tau_k . (q_k+1 - q_k), less the lift V(q_k+1) - V(q_k): every controller here compensates
    # gravity with the plant's model, and the work that lifts the arm is storage, not injection
    lift = np.diff([arm.gravity_potential(x) for x in Q])
    work = np.einsum('ij,ij->i', tau[:-1], np.diff(Q, axis=0)) - lift
    touching = contacts[: len(work)] > 0
    K = np.array([arm.kinetic_energy(a, b) for a, b in zip(Q, V)])
    # level[k]: the tank after the intervals before sample k; what it paid through interval k
    # is known at k + 1, so the last interval is left out of the comparison
    paid = (speed.initial - level) if speed is not None else np.zeros_like(level)
    beyond = np.cumsum(work)[:-1] - paid[1:]
    stable = bool(np.all(np.isfinite(K)) and K.max() < UNSTABLE_FACTOR * max(K[0], 1e-9))
    return dict(
        row,
        contact_force_max_n=float(force.max()),
        contact_samples=int(touching.sum()),
        injected_in_contact_j=float(np.clip(work[touching], 0.0, None).sum()),
        work_beyond_tank_max_j=float(beyond.max()),
        kinetic_max_j=float(K.max()),
        stable=stable,
    )


COLUMNS = (
    ('controller', 'controller'),
    ('rate_hz', 'loop [Hz]'),
    ('curve_distance_mean_m', 'to the curve, mean of the 2nd half [m]'),
    ('torque_max_nm', 'peak abs tau [N m]'),
    ('contact_force_max_n', 'peak contact force [N]'),
    ('injected_in_contact_j', 'energy put in while touching [J]'),
    ('work_beyond_tank_max_j', 'most net work beyond its tank [J]'),
    ('kinetic_max_j', 'largest U_k [J]'),
    ('stable', 'bounded'),
)


def table(rows) -> str:
    out = ['| ' + ' | '.join(h for _, h in COLUMNS) + ' |',
           '| ' + ' | '.join('---' for _ in COLUMNS) + ' |']
    for r in rows:
        cells = []
        for key, _ in COLUMNS:
            v = r.get(key, '—')
            cells.append(f'{v:.3g}' if isinstance(v, float) and key != 'rate_hz'
                         else f'{v:g}' if isinstance(v, float) else str(v))
        out.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(out) + '\n'


SHORT = {'ours, plain hold': 'ours\nplain hold', 'ours, energy mode': 'ours\nenergy mode',
         'impedance (task space)': 'impedance', 'velocity tracking (computed torque)':
         'velocity\ntracking', 'PVFC (Li-Horowitz)': 'PVFC',
         'passive DS (Kronander-Billard)': 'passive DS'}


def figure(rows, path: str) -> str:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r['controller'] for r in rows))
    fig, axes = plt.subplots(1, 3, figsize=(13.0, 3.6))
    for ax, key, label, log in ((axes[0], 'contact_force_max_n', 'peak contact force [N]', False),
                                (axes[1], 'injected_in_contact_j', 'put in while touching [J]',
                                 True),
                                (axes[2], 'work_beyond_tank_max_j', 'net work beyond its tank [J]',
                                 True)):
        for k, rate in enumerate(sorted({r['rate_hz'] for r in rows})):
            vals = [next((r.get(key, np.nan) for r in rows if r['controller'] == n
                          and r['rate_hz'] == rate), np.nan) for n in names]
            if log:
                vals = [max(v, 1e-12) for v in vals]
            ax.bar(np.arange(len(names)) + 0.4 * k - 0.2, vals, width=0.4,
                   label=f'{rate:g} Hz')
        if log:
            ax.set_yscale('log')
        ax.set_xticks(range(len(names)), [SHORT.get(n, n) for n in names], fontsize=7)
        ax.set_title(label, fontsize=9)
        ax.grid(True, axis='y', alpha=0.3)
    axes[0].legend(fontsize=8, frameon=False)
    fig.savefig(path, dpi=110, bbox_inches='tight', pad_inches=0.05)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='passive_compensation_ros.studies.wall', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('config', help='a scenario with environment.* boxes (plant.type: mujoco)')
    ap.add_argument('--out', default='runs/interaction')
    ap.add_argument('--duration', type=float, help='override robot_sim.duration [s]')
    a = ap.parse_args(argv)
    try:
        rows = run(a.config, a.duration)
    except (ValueError, scenario.ScenarioError) as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, 'interaction.json'), 'w') as f:
        json.dump(rows, f, indent=1)
    with open(os.path.join(a.out, 'interaction.md'), 'w') as f:
        f.write(table(rows))
    print(table(rows), end='')
    print(figure(rows, os.path.join(a.out, 'interaction.png')))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
