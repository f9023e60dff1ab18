"""Metrics of a recorded run (ROS-free, no matplotlib): drift, tracking, contact, speed."""

from __future__ import annotations

import math

import numpy as np

from ..fields.constant import ConstantField
from ..fields.geometry import DesiredDistance
from ..fields.task_curve import TaskCurveField
from ..recording.runs import Run


def push_mask(t, pulses):
    m = np.zeros(t.shape, bool)
    for start, dur in pulses:
        m |= (t >= start - 1e-9) & (t <= start + dur + 1e-9)
    return m


def _rel_ptp(x):
    x = x[np.isfinite(x)]
    return float(np.ptp(x) / abs(x[0])) if x.size and x[0] != 0 else float('nan')


def tip_direction_deg(tip):
    """
    Return the direction of the tip, atan2(y, x) modulo 180 deg.

    atan2(y, x) modulo 180 deg: a line through the origin has one direction whichever side the tip
    is.
    """
    d = np.degrees(np.mod(np.arctan2(tip[:, 1], tip[:, 0]), math.pi))
    # Unwrap across 0/180 so that a line near the x axis does not look like a 180 deg spread.
    if d.size and np.ptp(d) > 90:
        d = np.where(d > 90, d - 180, d)
    return d


def tip_direction_spreads(t, tip, windows=((5, 10), (18, 20))) -> dict:
    """
    Spread [deg] of the tip's direction from the origin in each time window [a, b] [s].

    ~0 on a straight line through the origin (Fig. 6).
    """
    d = tip_direction_deg(tip)
    out = {}
    for a, b in windows:
        m = (t >= a) & (t <= b)
        if m.any():
            out[f'tip_direction_spread_deg_{a:g}_{b:g}'] = float(np.ptp(d[m]))
    return out


def curve_distances(field, tip3) -> np.ndarray:
    """Return the tip's distance to a TaskCurveField's curve at each sample [m]."""
    return np.array([field.distance(x) for x in tip3])


def curve_tracking(t, distance, analysis: dict) -> dict:
    """
    Return how close the tip stays to the curve once settled.

    ``analysis['settle']`` [s] (the scenario's analysis section; default half the run).
    """
    settle = float(analysis.get('settle', 0.5 * (t[-1] + t[0]) if t.size else 0.0))
    after = t >= settle
    return {
        'curve_settle_s': settle,
        'curve_distance_start_m': float(distance[0]),
        'curve_distance_max_after_settle_m': float(distance[after].max()) if after.any() else
        float('nan'),
        'curve_distance_final_m': float(distance[-1]),
    }


def energy_drift(t, kinetic, total, potential: bool, pulses) -> dict:
    """
    Return the energy the paper promises constant, as relative peak-to-peak drift.

    U_k + U for a potential field, else U_k; with pushes, U_k before the first and after the
    last, and the change they made.
    """
    if pulses:
        t0 = min(p[0] for p in pulses)
        t1 = max(p[0] + p[1] for p in pulses)
        before, after = kinetic[t < t0], kinetic[t > t1 + 1e-9]
        return {
            'kinetic_drift_before_push': _rel_ptp(before),
            'kinetic_drift_after_push': _rel_ptp(after),
            'kinetic_change_by_push': float(after[0] - before[-1]),
        }
    if potential:
        return {'total_energy_drift': _rel_ptp(total)}
    return {'kinetic_drift': _rel_ptp(kinetic)}


def settling(t, distance, kinetic, total, analysis: dict, push=None) -> dict:
    """
    Return how the arm comes to rest (damping.*): when it settles and whether it ever gained.

    settled_s: the time from which the tip stays within ``analysis['settle_distance']`` (1 mm) of
    its target or curve and U_k below ``settle_kinetic`` (1e-6 J) to the end (inf: never);
    max_total_rise_j: the largest rise of U_k + U from one sample to the next outside pushes
    (damping never adds energy: rounding only).
    """
    near = (np.asarray(distance) <= float(analysis.get('settle_distance', 1e-3))) & (
        np.asarray(kinetic) <= float(analysis.get('settle_kinetic', 1e-6)))
    away = np.flatnonzero(~near)
    rise = np.diff(total)
    if push is not None:
        rise = rise[~push[1:]]
    return {
        'settled_s': (float(t[0]) if not away.size else
                      float(t[away[-1] + 1]) if away[-1] + 1 < len(t) else math.inf),
        'target_distance_final_m': float(distance[-1]),
        'max_total_rise_j': float(rise.max()) if rise.size else 0.0,
    }


def energy_deviation(t, energy, external_work, pulses) -> dict:
    """
    Measure how far the energy the controller keeps strays from what it should be.

    How far the energy the controller keeps (U_k, or U_k + U) strays from what it should be: its
    start value plus the work the environment did on the robot (``external_work``, cumulative, one
    per sample: a push changes the energy, the controller must not). max |E - E_0 - W_ext| / E_0:
    {'deviation'} without pushes, else {'deviation_before_push', 'deviation_after_push'}.
    """
    stray = np.abs(energy - energy[0] - external_work) / abs(energy[0])
    if pulses:
        t0 = min(p[0] for p in pulses)
        t1 = max(p[0] + p[1] for p in pulses)
        return {
            'deviation_before_push': float(stray[t < t0].max()),
            'deviation_after_push': float(stray[t > t1 + 1e-9].max()),
        }
    return {'deviation': float(stray.max())}


def series(run: Run) -> dict:
    """
    Time series of the recording: the true arm's energies (plant model) from its true states.

    True states: robot_sim/true_state where the sim's sensing was on, else joint_states.
    """
    t, q, qdot, effort, names = run.true_states()
    plant = run.plant_model()
    true_ctrl = run.controller(model=plant)  # the field, evaluated in the true metric
    e = [true_ctrl.energies(a, b) for a, b in zip(q, qdot)]
    tip3 = np.array([plant.tip_position(a) for a in q])
    tip = tip3[:, :2] if tip3.size else tip3
    own = run.controller()  # the controller's own view (its model) for the angle
    angle = np.array([own.angle(a, b) for a, b in zip(q, qdot)])
    return {
        't': t,
        'q': q,
        'qdot': qdot,
        'effort': effort,
        'names': names,
        'tip': tip,
        'tip3': tip3,
        'kinetic': np.array([x.kinetic for x in e]),
        'kinetic_w': np.array([x.kinetic_w for x in e]),
        'kinetic_p': np.array([x.kinetic_p for x in e]),
        'potential': np.array([x.potential for x in e]),
        'total': np.array([x.total for x in e]),
        'angle': angle,
        'field': own.field,  # the controller's field, as it ran
        # the tip's distance to the curve of a TaskCurveField (else None), once per series
        'curve_distance': (curve_distances(own.field, tip3)
                           if isinstance(own.field, TaskCurveField) else None),
        'energy_topic': run.energy(),
    }


def metrics(run: Run, s: dict | None = None) -> dict:
    s = s or series(run)
    t = s['t']
    pulses = [
        p for p in run.pulses() if t.size and p[0] + p[1] < t[-1]
    ]  # pulses that ended in the run
    push = push_mask(t, pulses)
    out = {
        'samples': int(t.size),
        'duration_s': float(t[-1] - t[0]) if t.size else 0.0,
        'recording_complete': run.complete,
    }
    potential = bool(np.any(s['potential'] != 0))
    out.update(energy_drift(t, s['kinetic'], s['total'], potential, pulses))
    kp = s['kinetic_p']
    dk = np.diff(kp)
    ok = np.isfinite(dk) & ~push[1:]
    out['max_increase_p_energy'] = float(dk[ok].max()) if ok.any() else float('nan')
    out['final_angle_deg'] = float(np.degrees(s['angle'][-1]))
    out['final_angle_towards'] = '0' if s['angle'][-1] < math.pi / 2 else 'pi'
    field = s['field']
    if isinstance(field, ConstantField):  # straight tip lines through the origin (Fig. 6)
        flat = run.analysis.get('spread_windows', [5.0, 10.0, 18.0, 20.0])  # [a1, b1, a2, b2, ...]
        out.update(tip_direction_spreads(t, s['tip'], list(zip(flat[::2], flat[1::2]))))
    if isinstance(field, TaskCurveField):
        out.update(curve_tracking(t, s['curve_distance'], run.analysis))
    out['max_abs_torque'] = float(np.abs(s['effort']).max()) if s['effort'].size else 0.0
    et = s['energy_topic']
    if et and 'augmented' in et:  # pvfc_controller
        out.update(_pvfc_metrics(t, et, pulses))
    elif et and 'storage' in et:  # passive_ds_controller
        out.update(_ds_metrics(et, pulses))
    elif et:
        b0 = et['beta0'][np.isfinite(et['beta0'])]
        out['beta0_min'] = float(b0.min()) if b0.size else float('nan')
        out['beta0_max'] = float(b0.max()) if b0.size else float('nan')
        out['fraction_beta_above_beta0'] = float(np.mean(et['beta'] > et['beta0']))
        out['switch_off_samples'] = int(np.sum(et['switched_off'] > 0))
        out['max_abs_power_a'] = float(np.abs(et['power_a']).max())
        out.update(_live_distance(et, run.analysis))
        out.update(_speed_metrics(run, s, et))
        if 'damping_power' in et and np.any(et['damping_power'] != 0):
            distance = DesiredDistance(field, run.plant_model())
            out.update(settling(t, [distance(q) for q in s['q']], s['kinetic'], s['total'],
                                run.analysis, push))
            out['damped_j'] = float(et['damped'][-1])
    out.update(contact_metrics(run, s))
    out.update(limit_clearance(run.plant_model(), s['q'], et))
    return out


def limit_clearance(plant, q: np.ndarray, et: dict | None = None) -> dict:
    """
    Return how close the arm came to its joint limits: the least clearance [rad], and where.

    Clearance = the distance from q_i to its nearer limit, < 0 past it (in a stop); {} for an arm
    without position limits. With the barrier on, the most it held (U_b, from the energy topic).
    """
    if not plant.has_position_limits or not len(q):
        return {}
    clear = np.minimum(q - plant.lower_limits, plant.upper_limits - q)  # inf: no limit
    k, i = np.unravel_index(np.argmin(clear), clear.shape)
    out = {'limit_clearance_min': float(clear[k, i]),
           'limit_clearance_joint': plant.joint_names[i]}
    if et and 'barrier' in et and np.any(et['barrier'] != 0):
        out['barrier_max_j'] = float(np.max(et['barrier']))
    return out


def contact_metrics(run: Run, s: dict) -> dict:
    """
    Return what the environment did, and the energy bound that must hold (robot_sim/contact).

    The closed loop's energy E = U_k + V + Phi (the arm's in the plant's model, and the
    controller's storage Phi = U - V_ctrl: its potential, less the gravity it compensates) may
    exceed its start only by the work done on it by the contacts, the disturbances and the speed
    regulator's tank:

        margin = E_0 + W_contact + W_disturbance + (tank_0 - T) - E  >= 0,

    W_contact measured by robot_sim (contact forces times the velocity of the contact point, over
    MuJoCo's substeps). Exact from applied torques and positions alone: the controller's own work
    W_actuator never exceeds what the tank paid plus what its storage released:

        passivity margin = (tank_0 - T) + (Phi_0 - Phi) - W_actuator  >= 0.
    """
    c = run.contact()
    if not c:
        return {}
    paid, stored = _tank_and_storage(run, s, c['t'])
    release = np.interp(c['t'], s['t'], stored[0] - stored)
    # the closed loop's energy: the arm's (U_k + V) and the controller's storage
    E = c['energy'] - release + stored[0]
    bound = E[0] + c['contact_work'] + c['disturbance_work'] + paid - E
    passivity = paid - c['actuator_work'] + release
    force = np.linalg.norm(np.stack([c['fx'], c['fy'], c['fz']], axis=1), axis=1)
    arm = c['energy']  # U_k + V of the plant: what the works done on the arm change
    balance = arm - arm[0] - c['actuator_work'] - c['disturbance_work'] - c['contact_work']
    return {
        'contact_fraction': float(np.mean(c['contacts'] > 0)),
        'contact_force_max_n': float(force.max()),
        'contact_work_j': float(c['contact_work'][-1]),
        'energy_bound_margin_min_j': float(bound.min()),
        'passivity_margin_min_j': float(passivity.min()),
        'contact_work_residual_max_j': float(np.abs(balance).max()),
    }


def _tank_and_storage(run: Run, s: dict, tc) -> tuple:
    """
    Return what the controller's tank paid by each contact sample, and its storage Phi(q).

    Ours: the speed regulator's tank, Phi = U - V_ctrl (as the energy mode's). Passive DS: its
    tank, Phi = lambda_1 V_c - V_ctrl (the tank accounts the gravity compensation exactly).
    """
    et = s['energy_topic']
    node = run.controller_node
    p = run.parameters.get(node, {})
    if node == 'passive_ds_controller':
        from ..params import build

        law, settings = build.passive_ds(run.controller_parameters())
        paid = settings['tank_initial'] - np.interp(tc, et['t'], et['tank'])
        m = law.model

        def phi(q):
            V = m.gravity_potential(q) if m.gravity_enabled else 0.0
            return law.lambda1 * law.field.V_c(m.tip_position(q)[: law.m]) - V

        return paid, np.array([phi(q) for q in s['q']])
    tank0 = float(p.get('speed.tank', 0.0) or 0.0) if p.get('speed.target') else 0.0
    paid = np.zeros_like(tc)
    if et and 'speed_tank' in et and tank0:
        paid = tank0 - np.interp(tc, et['t'], et['speed_tank'])
    own = run.controller()  # its own model: the gravity it compensates is its model's
    return paid, np.array([own.storage(q) for q in s['q']])


def _speed_metrics(run: Run, s: dict, et: dict) -> dict:
    """Return the speed regulator's tank (lowest, last) and U_k against a kinetic target."""
    p = run.parameters.get(run.controller_node, {})
    if not p.get('speed.target') or 'speed_tank' not in et:
        return {}
    out = {'speed_tank_min': float(np.min(et['speed_tank'])),
           'speed_tank_final': float(et['speed_tank'][-1])}
    if p.get('speed.quantity', 'kinetic') == 'kinetic':
        out['speed_kinetic_deviation'] = float(np.max(np.abs(s['kinetic'] / p['speed.target']
                                                             - 1.0)))
    return out


def _live_distance(et: dict, analysis: dict) -> dict:
    """
    Return the tip's distance to the controller's own curve or target, as it published it.

    The field the controller followed at each sample (a path taken live from ~/path too), unlike
    curve_distance_*, which is to the field the run started with.
    """
    d = et.get('distance')
    if d is None or not np.any(np.isfinite(d)):
        return {}
    t = et['t']
    after = (t >= float(analysis.get('settle', 0.5 * (t[0] + t[-1])))) & np.isfinite(d)
    return {'live_distance_final_m': float(d[-1]),
            'live_distance_max_after_settle_m': float(d[after].max()) if after.any() else math.nan}


def _ds_metrics(et, pulses) -> dict:
    """
    Return passive DS's: its tank (lowest, last, let go, owed) and its storage's largest rise.

    W = U_k + lambda_1 V_c + s rises only by external work (pushes, contact):
    ``storage_rise_max_j``
    is its largest rise from one sample to the next outside the pushes.
    """
    t, W = et['t'], et['storage']
    quiet = ~push_mask(t, pulses)[1:]
    dW = np.diff(W)[quiet]
    return {'ds_tank_min_j': float(np.min(et['tank'])), 'ds_tank_final_j': float(et['tank'][-1]),
            'ds_discarded_j': float(et['discarded'][-1]),
            'ds_deficit_max_j': float(np.max(et['deficit'])),
            'ds_beta_min': float(np.min(et['beta'])),
            'storage_rise_max_j': float(dW.max()) if dW.size else math.nan,
            'ds_distance_final_m': float(et['distance'][-1])}


def _pvfc_metrics(t, et, pulses) -> dict:
    """Return the augmented energy's drift (K_bar = robot + flywheel) and the flywheel's share."""
    tt, K = et['t'], et['augmented']
    if pulses:  # before the first push: K_bar changes by the push's work
        K = K[tt < min(p[0] for p in pulses)]
    return {
        'augmented_drift': _rel_ptp(K),
        'flywheel_max': float(np.max(et['flywheel'])),
        'max_abs_power_augmented': float(np.abs(et['power_augmented']).max()),
        'deficit_max': float(np.max(et['deficit'])),
    }


def format_metrics(m: dict) -> str:
    lines = []
    for k, v in m.items():
        if isinstance(v, float):
            lines.append(
                f'  {k:34s} {v:.3e}'
                if (abs(v) < 1e-2 or abs(v) >= 1e4) and v != 0
                else f'  {k:34s} {v:.4f}'
            )
        else:
            lines.append(f'  {k:34s} {v}')
    return '\n'.join(lines)
