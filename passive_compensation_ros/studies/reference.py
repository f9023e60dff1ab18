"""
Continuous-time reference: the controller evaluated inside an adaptive high-accuracy integrator.

This is what the paper's continuous-time theory predicts (no sampling, no zero-order hold). The
plant and the controller may use different models (Remark 2 / Fig. 8). Disturbance pulses are
integrated segment by segment, so the integrator never steps across a discontinuity.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from scipy.integrate import solve_ivp

from ..fields.geometry import DesiredDistance
from ..fields.task_curve import TaskCurveField
from ..model.robot import RobotModel

#: The tip has reached the curve once it stays within this distance [m] (curve_reach_s).
REACHED = 1e-3


@dataclass
class Pulse:
    """External torque tau_e on the joints for t in [start, start + duration)."""

    start: float
    duration: float
    torque: np.ndarray

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


@dataclass
class Trajectory:
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    segments: list = field(default_factory=list)  # (t0, t1) of each smooth segment
    switches: list = field(default_factory=list)  # times where |w| crossed w_min (footnote 1)


def simulate_continuous(
    plant: RobotModel,
    controller,
    q0,
    qdot0,
    duration: float,
    *,
    pulses=(),
    samples_per_second: float = 1000.0,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = 'DOP853',
) -> Trajectory:
    """
    Integrate the continuous-time loop with DOP853.

    Integrate M qddot + C qdot = tau(q, qdot) + tau_e(t) with DOP853, stopping at the push edges
    and at the |w| = w_min switch events; sampled at ``samples_per_second`` (plus every segment
    edge).
    """
    n = plant.n
    edges = {0.0, float(duration)}
    for p in pulses:
        for e in (p.start, p.start + p.duration):
            if 0.0 < e < duration:
                edges.add(float(e))
    edges = sorted(edges)
    state = np.concatenate([np.asarray(q0, float), np.asarray(qdot0, float)])
    out = {'t': [], 'x': [], 'segments': [], 'switches': []}
    opts = {'method': method, 'rtol': rtol, 'atol': atol}
    for t0, t1 in zip(edges[:-1], edges[1:]):
        mid = 0.5 * (t0 + t1)
        tau_e = sum((p.torque for p in pulses if p.active(mid)), np.zeros(n))

        def rhs(t, x, tau_e=tau_e):
            q, v = x[:n], x[n:]
            tau = controller.torque(q, v) if controller is not None else np.zeros(n)
            return np.concatenate([v, plant.forward_dynamics(q, v, tau + tau_e)])

        k0 = int(np.ceil(t0 * samples_per_second - 1e-9))
        k1 = int(np.floor(t1 * samples_per_second + 1e-9))
        t_eval = np.unique(
            np.concatenate([[t0], np.arange(k0, k1 + 1) / samples_per_second, [t1]])
        )
        t_eval = t_eval[(t_eval >= t0) & (t_eval <= t1)]
        events = _switch_event(controller, n) if getattr(controller, 'w_min', 0.0) > 0 else None
        state = _integrate_segment(rhs, (t0, t1), state, t_eval, events, out, opts)
    t = np.concatenate(out['t'])
    x = np.concatenate(out['x'])
    t, keep = np.unique(t, return_index=True)  # segment edges appear twice
    x = x[keep]
    return Trajectory(t, x[:, :n], x[:, n:], out['segments'], out['switches'])


def _integrate_segment(rhs, span, state, t_eval, events, out: dict, opts: dict):
    """
    Integrate ``span`` = [t0, t1] from ``state``, restarting at every crossing of |w| = w_min.

    Footnote 1 switches tau_a on or off there, so no step may straddle the discontinuity of the
    law (``events``: None for a law without the switch). Samples go to out['t'] and out['x'], the
    span to out['segments'], the switch times to out['switches']; returns the end state.
    """
    t0, t1 = span
    ta, nudge = t0, 0.0
    while True:
        if nudge > 0.0:
            # Just past a switch the event function is ~0: step over it without events, else
            # the same root is found again at once.
            tb = min(t1, ta + nudge)
            sol = solve_ivp(rhs, (ta, tb), state, **opts)
            state, ta, nudge = sol.y[:, -1], tb, 0.0
            if t1 - ta <= 0.0:
                out['segments'].append(span)
                return state
        te = t_eval[(t_eval >= ta) & (t_eval <= t1)]
        sol = solve_ivp(rhs, (ta, t1), state, t_eval=te, events=events, **opts)
        if not sol.success and sol.status != 1:
            raise RuntimeError(f'reference integration failed on [{ta}, {t1}]: {sol.message}')
        if len(sol.t):
            out['t'].append(sol.t)
            out['x'].append(np.asarray(sol.y).reshape(state.size, -1).T)
        if sol.status == 1 and sol.t_events[0].size:  # a switch: restart just past it
            t_sw = float(sol.t_events[0][-1])
            state = sol.y_events[0][-1]
            out['switches'].append(t_sw)
            ta, nudge = t_sw, 1e-9
            continue
        out['segments'].append(span)
        return sol.y[:, -1]


def _switch_event(controller, n):
    model, field = controller.model, controller.field

    def w_minus_threshold(t, x):
        q = x[:n]
        w = field.w(model, q)
        return float(np.sqrt(max(w @ model.mass_matrix(q) @ w, 0.0))) - controller.w_min

    w_minus_threshold.terminal = True
    return [w_minus_threshold]


def _load_scenario(config: str, duration: float | None):
    """
    Load what both runs of a scenario YAML need.

    (robot_sim and passive_controller parameters, plant, controller, q0, qdot0, duration,
    pulses).
    """
    from ..params import build, scenario

    params = config if isinstance(config, dict) else scenario.load(config)  # parameters by node
    sim = params.get('robot_sim', {})
    ctl_p = params.get('passive_controller', {})
    plant = build.model(sim)
    n = plant.n
    q0 = np.array(sim.get('initial.q') or np.zeros(n), dtype=float)
    qdot0 = np.array(sim.get('initial.qdot') or np.zeros(n), dtype=float)
    T = float(duration if duration is not None else sim.get('duration', 20.0))
    pulses = [Pulse(s, d, tau) for s, d, tau in build.pulses_from_params(sim, n)]
    return sim, ctl_p, plant, build.controller(ctl_p), q0, qdot0, T, pulses


def scenario_reference(
    config: str,
    duration: float | None = None,
    samples_per_second: float = 1000.0,
    rtol: float = 1e-10,
):
    """Run the continuous-time reference of a scenario YAML: (trajectory, plant, controller)."""
    _, _, plant, ctrl, q0, qdot0, T, pulses = _load_scenario(config, duration)
    return (
        simulate_continuous(
            plant,
            ctrl,
            q0,
            qdot0,
            T,
            pulses=pulses,
            samples_per_second=samples_per_second,
            rtol=rtol,
        ),
        plant,
        ctrl,
    )


def scenario_sampled(
    config: str,
    rate_hz: float | None = None,
    *,
    correction: bool = True,
    duration: float | None = None,
    channel: dict | None = None,
    push_at: float | None = None,
    plant: dict | None = None,
    deadline: float | None = None,
):
    """
    Run the sampled (zero-order-hold) loop of a scenario YAML offline.

    As the lockstep ROS loop runs it (the same RK4 and law, equal to rounding): returns (metrics,
    (t, q, qdot, tau), plant, controller). ``correction``: the discrete-time power-continuous mode
    (control.energy_mode) or plain hold. ``channel``: robot_sim's lockstep timing
    parameters ({'command_delay': 1, 'late_probability': 0.2, 'late_burst': 5, 'late_seed': 0});
    ``push_at``: move the scenario's pushes to start there. ``plant``: robot_sim ``plant.*``
    parameters over the scenario's ({'plant.type': 'mujoco'}). ``deadline``: simulate's. Energies
    are the true arm's, as in the recordings' metrics.
    """
    from ..params import build, scenario
    from ..sim.robot import simulate

    sim, ctl_p, arm, ctrl, q0, qdot0, T, pulses = _load_scenario(config, duration)
    sim = dict(sim, **(plant or {}))
    if push_at is not None and pulses:
        shift = push_at - min(p.start for p in pulses)
        pulses = [Pulse(p.start + shift, p.duration, p.torque) for p in pulses]
    n = arm.n
    rate = float(rate_hz or sim.get('rate_hz', 1000.0))
    integrator = build.plant(dict(sim, rate_hz=rate), arm)
    # robot_sim's one rule for which steps a pulse acts on
    steps = build.pulse_steps([(p.start, p.duration, p.torque) for p in pulses], rate)
    speed = build.speed(ctl_p)  # the regulator as the node builds it (speed.target 0: off)
    damped = build.damping(ctl_p).on
    wrapped = correction or speed.on or damped or build.beta_auto(ctl_p).enabled
    law = (build.sampled(ctl_p, ctrl, speed_regulator=speed, period=1.0 / rate, correct=correction)
           if wrapped else ctrl)
    ch = _channel(n, channel) if channel else None  # robot_sim's lockstep timing
    t, Q, V, tau = simulate(arm, law, q0, qdot0, T, rate, pulses=steps, channel=ch,
                            integrator=integrator, deadline=deadline)
    analysis = (config if isinstance(config, dict) else scenario.load(config)).get('analysis', {})
    m = _sampled_metrics(build.controller(ctl_p, metric=arm), ctrl, arm, pulses,
                         steps, (t, Q, V, tau), analysis, law.damped if damped else None)
    if ch is not None:
        m.update(held=ch.stats['held'], overwritten=ch.stats['overwritten'])
    m['max_energy_error'] = law.max_energy_error if correction else 0.0
    if speed.on:
        m.update(speed_tank=speed.level, speed_injected=speed.injected,
                 speed_removed=speed.removed)
    return m, (t, Q, V, tau), arm, law


def scenario_passive_ds(config, rate_hz: float | None = None, *, duration: float | None = None,
                        plant: dict | None = None):
    """
    Run a scenario under passive DS offline, as run_scenario --controller passive_ds_controller.

    Model and field from the passive_controller section, the rest from passive_ds_controller;
    returns ((t, q, qdot, tau), the SampledPassiveDS, the tank before each command).
    """
    from ..control.passive_ds import SampledPassiveDS
    from ..params import build, scenario, schema as parameter_schema
    from ..sim.robot import simulate

    params = config if isinstance(config, dict) else scenario.load(config)
    sim, _, arm, _, q0, qdot0, T, pulses = _load_scenario(params, duration)
    sim = dict(sim, **(plant or {}))
    shared = parameter_schema.node_schema('passive_ds_controller')
    p = {k: v for k, v in params.get('passive_controller', {}).items() if k in shared}
    p.update(params.get('passive_ds_controller', {}))
    law, settings = build.passive_ds(p)
    rate = float(rate_hz or sim.get('rate_hz', 1000.0))
    ds = SampledPassiveDS(law, period=1.0 / rate, **settings)
    tanks = []

    class _Tank:  # the tank as the node publishes it: after the interval that ended there

        def command(self, t, q, qdot, applied=None):
            out = ds.command(t, q, qdot, applied)
            tanks.append(ds.tank)
            return out

    steps = build.pulse_steps([(p.start, p.duration, p.torque) for p in pulses], rate)
    run = simulate(arm, _Tank(), q0, qdot0, T, rate, pulses=steps,
                   integrator=build.plant(dict(sim, rate_hz=rate), arm))
    return run, ds, np.array(tanks)


def _sampled_metrics(true, ctrl, plant, pulses, steps, run, analysis=None, damped=None) -> dict:
    """
    Return a sampled run's metrics: energies of the true arm, tracking, the push's work.

    ``damped``: the energy the damping took out (the mode's account), where it was on.
    """
    from ..analysis import metrics

    t, Q, V, tau = run
    n = plant.n
    e = [true.energies(a, b) for a, b in zip(Q, V)]
    kinetic = np.array([x.kinetic for x in e])
    total = np.array([x.total for x in e])
    kept_total = ctrl.field.has_potential or ctrl.barrier is not None  # U_k + U, U_b in U
    m = metrics.energy_drift(
        t,
        kinetic,
        total,
        kept_total,
        [(p.start, p.duration) for p in pulses if p.start + p.duration < t[-1]],
    )
    a = ctrl.angle(Q[-1], V[-1])
    m['final_misalignment_deg'] = math.degrees(min(a, math.pi - a))
    if not ctrl.field.has_potential:
        m.update(
            metrics.tip_direction_spreads(t, np.array([plant.tip_position(x)[:2] for x in Q]))
        )
    m['max_abs_torque'] = float(np.abs(tau).max())
    m.update(metrics.limit_clearance(plant, Q))
    m.update(_beta0_metrics(ctrl, Q))
    if damped is not None:  # the damping's: when the arm came to rest, and that it never gained
        distance = DesiredDistance(ctrl.field, plant)
        m.update(metrics.settling(t, [distance(x) for x in Q], kinetic, total, analysis or {}))
        m['damped_j'] = damped
    if isinstance(ctrl.field, TaskCurveField):  # how the tip tracks the curve (the run's own)
        d = metrics.curve_distances(ctrl.field, [plant.tip_position(x) for x in Q])
        m.update(metrics.curve_tracking(t, d, analysis or {}))
        far = np.flatnonzero(d > REACHED)  # reached: within REACHED from then to the end
        m['curve_reach_s'] = (0.0 if not far.size else
                              float(t[far[-1] + 1]) if far[-1] + 1 < t.size else math.inf)
    # The energy the paper keeps constant, as the largest deviation from its value at the start (or
    # just after the push), relative: kinetic_deviation_before/after_push, or energy_deviation.
    E = total if kept_total else kinetic
    # The push's work, exact under zero-order hold like the actuator's: tau_e . (q_k+1 - q_k).
    tau_e = np.zeros((len(t) - 1, n))
    for k0, k1, torque in steps:
        tau_e[k0:k1] += torque
    w_ext = np.concatenate([[0.0], np.cumsum(np.einsum('ij,ij->i', tau_e, np.diff(Q, axis=0)))])
    m.update(
        metrics.energy_deviation(
            t, E, w_ext, [(p.start, p.duration) for p in pulses if p.start + p.duration < t[-1]]
        )
    )
    return m


def _beta0_metrics(ctrl, Q) -> dict:
    """
    Return beta_0 (eq. 13) over the run, as the recordings' metrics have it.

    On at most ~1 000 of the states (every k-th): beta_0 costs a generalized eigenvalue per state,
    and a study wants many runs. beta_0 is inf where |w| < w_min (the law is off there).
    """
    b0 = np.array([ctrl.beta0(q) for q in Q[::max(1, len(Q) // 1000)]])
    finite = b0[np.isfinite(b0)]
    return {
        'beta0_min': float(finite.min()) if finite.size else math.nan,
        'beta0_max': float(finite.max()) if finite.size else math.nan,
        'fraction_beta_above_beta0': float(np.mean(ctrl.beta > b0)),
    }


def _channel(n: int, params: dict):
    """Return robot_sim's CommandChannel from its lockstep timing parameters (build.channel)."""
    from ..params import build

    names = ('command_delay', 'late_probability', 'late_burst', 'late_seed')
    unknown = sorted(set(params) - set(names))
    if unknown:
        raise ValueError(f'unknown channel parameter(s) {unknown}')
    return build.channel(params, n)
