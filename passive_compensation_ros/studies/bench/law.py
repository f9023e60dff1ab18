"""Sections 1 and 7: the control law per call against an impedance law, and PVFC's beside ours."""

from __future__ import annotations

import numpy as np

from .common import config as common_config, robots, time_pair


def _bench_curve(name: str, model):
    """Return the task-curve field of a benchmark robot: a circle (planar or in space)."""
    from ...fields.task_curve import TaskCurveField

    if model.n == 2:
        return TaskCurveField.circle(model, [0.0, 1.2], 0.4, gain=3.0)
    if name.startswith('planar'):
        return TaskCurveField.circle(model, [0.0, 1.0], 0.3, gain=3.0, posture_gain=1.0)
    return TaskCurveField.circle(model, [0.45, 0.0, 0.45], 0.1, gain=5.0, posture_gain=1.0)


def _bench_path(name: str, model):
    """Return the path field of a benchmark robot: a closed peanut through 12 waypoints."""
    import math

    from ...fields.task_curve import TaskCurveField

    th = np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)
    if model.n == 2:
        centre, r, dim, extra = (0.0, 1.2), 0.4, 2, {'gain': 3.0}
    elif name.startswith('planar'):
        centre, r, dim, extra = (0.0, 1.0), 0.3, 2, {'gain': 3.0, 'posture_gain': 1.0}
    else:
        centre, r, dim, extra = (0.45, 0.0), 0.1, 3, {'gain': 5.0, 'posture_gain': 1.0}
    rho = r * (1.0 + 0.2 * np.cos(2.0 * th))
    cols = [centre[0] + rho * np.cos(th), centre[1] + rho * np.sin(th)]
    if dim == 3:
        cols.append(0.45 + 0.01 * np.sin(3.0 * th))
    pts = np.column_stack(cols).ravel().tolist()
    return TaskCurveField(model, 'path', list(centre), points=pts, closed=True, dimension=dim,
                          **extra)


def bench_control_law(repeat: int = 20):
    """
    Return the law's cost per call on 200 random states, beside the impedance law on the same.

    Fields: constant, potential, task_curve, path, and 'barrier' (the potential with the
    joint-limit barrier, margin 0.3 rad: on these states a limited arm has at least one joint
    inside a margin about half the time) on arms with position limits.
    """
    from ...control.barrier import JointBarrier
    from ...control.passive import PassiveController
    from ...fields.constant import ConstantField
    from ...fields.potential import PotentialField

    rng = np.random.default_rng(7)
    rows = []
    for name, model in robots():
        n = model.n
        if n == 2:
            pot = PotentialField.task_space_quadratic(model, [0.0, 1.0], 1.0)
        else:
            pot = PotentialField.joint_space_quadratic(model, np.full(n, 0.3), 1.0)
        D = 2.0 * np.eye(n)

        def impedance(q, v, pot=pot, model=model, D=D):
            return -pot.dU(model, q) - D @ v

        lo = np.where(np.isfinite(model.lower_limits), model.lower_limits, -2.0)
        hi = np.where(np.isfinite(model.upper_limits), model.upper_limits, 2.0)
        states = [(rng.uniform(lo, hi), rng.uniform(-1, 1, n)) for _ in range(200)]
        w = np.ones(n)
        w[1::2] = -2.0
        barrier = JointBarrier(model, 0.3, 100.0) if model.has_position_limits else None
        for field_name, field in (('constant', ConstantField(w)), ('potential', pot),
                                  ('task_curve', _bench_curve(name, model)),
                                  ('path', _bench_path(name, model)),
                                  ('barrier', pot if barrier is not None else None)):
            if field is None:
                continue
            ctrl = PassiveController(model, field, 1.5,
                                     barrier=barrier if field_name == 'barrier' else None)
            for q, v in states[:5]:
                ctrl.torque(q, v), impedance(q, v)
            tc, ti = time_pair(ctrl.torque, impedance, states, repeat)
            rows.append(
                {
                    'robot': name,
                    'dof': n,
                    'field': field_name,
                    'median_us': float(np.median(tc)),
                    'p99_us': float(np.percentile(tc, 99)),
                    'impedance_median_us': float(np.median(ti)),
                    'ratio': float(np.median(tc) / np.median(ti)),
                }
            )
    return rows


def bench_pvfc(repeat: int = 20):
    """Return PVFC's law beside ours per call on the same states (two-link arm and Panda)."""
    from ...control.passive import PassiveController
    from ...control.pvfc import PVFController
    from ...fields.constant import ConstantField
    from ...fields.potential import PotentialField

    rng = np.random.default_rng(7)
    rows = []
    for name, model in robots():
        if model.n not in (2, 7):  # the benchmark arm and the largest one
            continue
        n = model.n
        w = np.ones(n)
        w[1::2] = -2.0
        pot = (
            PotentialField.task_space_quadratic(model, [0.0, 1.0], 1.0)
            if n == 2
            else PotentialField.joint_space_quadratic(model, np.full(n, 0.3), 1.0)
        )
        lo = np.where(np.isfinite(model.lower_limits), model.lower_limits, -2.0)
        hi = np.where(np.isfinite(model.upper_limits), model.upper_limits, 2.0)
        states = [(rng.uniform(lo, hi), rng.uniform(-1, 1, n)) for _ in range(200)]
        for field_name, field in (('constant', ConstantField(w)), ('potential', pot)):
            ours = PassiveController(model, field, 1.5)
            pvfc = PVFController(model, field, 1e6, check_E_bar=False)  # E_bar: any V fits

            def law(q, v, pvfc=pvfc):
                return pvfc.evaluate(q, v, 0.3).tau

            tp, to = time_pair(law, ours.torque, states, repeat)
            rows.append({'robot': name, 'dof': n, 'field': field_name,
                         'pvfc_median_us': float(np.median(tp)),
                         'ours_median_us': float(np.median(to)),
                         'ratio': float(np.median(tp) / np.median(to))})
    return rows


def section_1(a) -> None:
    """Run and print section 1: the control law."""
    print(
        '\n1. control law, us per PassiveController.torque(q, qdot) vs impedance -dU - D qdot '
        '(same run)'
    )
    print(
        f'   {"robot":33s} {"DOF":>3s} {"field":9s} {"median":>7s} {"p99":>7s} '
        f'{"impedance":>9s} {"ratio":>6s}'
    )
    for r in bench_control_law():
        print(
            f'   {r["robot"]:33s} {r["dof"]:3d} {r["field"]:9s} {r["median_us"]:7.1f} '
            f'{r["p99_us"]:7.1f} '
            f'{r["impedance_median_us"]:9.1f} {r["ratio"]:6.2f}',
            flush=True,
        )


def section_7(a) -> None:
    """Run and print section 7: the PVFC baseline's law per call beside ours."""
    print('\n7. PVFC (Li-Horowitz) per call vs ours, us, same states (same run)')
    print(f'   {"robot":33s} {"DOF":>3s} {"field":9s} {"PVFC":>7s} {"ours":>7s} {"ratio":>6s}')
    for r in bench_pvfc():
        print(
            f'   {r["robot"]:33s} {r["dof"]:3d} {r["field"]:9s} {r["pvfc_median_us"]:7.1f} '
            f'{r["ours_median_us"]:7.1f} {r["ratio"]:6.2f}',
            flush=True,
        )


def _sampled_run(config: str, seconds: float):
    """
    Return the scenario's own sampled run (offline, the energy mode) and a maker of new modes.

    (t, Q, V, the law, new_mode(correct)): new_mode makes a SampledPassiveController on the law
    as the scenario configures it, at the run's period (correct=False: plain hold).
    """
    from .. import reference
    from ...params import build

    path = config if config.endswith('.yaml') else common_config(config)
    _, (t, Q, V, _), _, _ = reference.scenario_sampled(path, duration=seconds)
    _, ctl_p, _, ctrl, _, _, _, _ = reference._load_scenario(path, seconds)

    def new_mode(correct: bool):
        return build.sampled(ctl_p, ctrl, speed_regulator=build.speed(ctl_p),
                             period=float(t[1] - t[0]), correct=correct)

    return t, Q, V, ctrl, new_mode


def bench_energy_mode(config: str, seconds: float = 1.0, repeat: int = 3):
    """
    Return the energy mode's command per sample beside the bare law at the same states.

    The states are the scenario's own sampled run (offline, 1 kHz, the energy mode). Each round
    replays them through a new SampledPassiveController (energy mode, then plain hold) and the
    law, call by call; the figure per state is its fastest round (the machine's noise is upward).
    """
    import time

    t, Q, V, ctrl, new_mode = _sampled_run(config, seconds)
    clock = time.perf_counter_ns
    rows = {}
    for name, correct in (('energy mode', True), ('plain hold', False)):
        tm, tl = np.full(len(t), np.inf), np.full(len(t), np.inf)
        for _ in range(repeat):
            mode = new_mode(correct)
            for k in range(len(t)):
                t0 = clock()
                mode.command(t[k], Q[k], V[k])
                t1 = clock()
                ctrl.torque(Q[k], V[k])
                t2 = clock()
                tm[k], tl[k] = min(tm[k], t1 - t0), min(tl[k], t2 - t1)
        rows[name] = (float(np.median(tm)) / 1e3, float(np.median(tl)) / 1e3)
    return rows


def section_12(a) -> None:
    """Run and print section 12: the energy mode's command per sample against the law."""
    print('\n12. the energy mode per sample: SampledPassiveController.command vs the law '
          '(PassiveController.torque) at the same states, us (offline, 1 s at 1 kHz, same run)')
    print(f'   {"scenario":16s} {"configuration":12s} {"command":>8s} {"law":>7s} {"ratio":>6s}')
    for config in ('fig6_lines', 'two_link_circle', 'panda_circle'):
        for name, (cmd, law) in bench_energy_mode(config).items():
            print(f'   {config:16s} {name:12s} {cmd:8.1f} {law:7.1f} {cmd / law:6.2f}', flush=True)


#: The energy message's parts section 13 times; 'message' is all of it after the command.
MESSAGE_PARTS = ('command', 'energies', 'beta0', 'distance', 'record', 'message')


def bench_energy_message(config: str, seconds: float = 0.5):
    """
    Return the energy message's parts per message [us, p50] beside the command they follow.

    passive_controller's record after a command, on the scenario's own sampled run (offline, the
    energy mode): the sample's state (out.state, made on first use when the law ran at the
    midpoint) with the energies, beta_0 (eq. 13), the distance to the curve, and the record's
    values (energy_record.PASSIVE), as the node builds them; without the publish.
    """
    import time

    from ...control import energy_record
    from ...fields.geometry import DesiredDistance

    t, Q, V, ctrl, new_mode = _sampled_run(config, seconds)
    mode = new_mode(True)
    distance, values = DesiredDistance(ctrl.field, ctrl.model), energy_record.values_function(
        energy_record.PASSIVE)
    clock = time.perf_counter_ns
    rows = {k: [] for k in MESSAGE_PARTS}
    for k in range(len(t)):
        t0 = clock()
        out = mode.command(t[k], Q[k], V[k])
        t1 = clock()
        at = out.state
        e = ctrl.energies(Q[k], V[k], at)
        t2 = clock()
        b0 = ctrl.beta0(Q[k], at)
        t3 = clock()
        d = distance(Q[k])
        t4 = clock()
        values(int(t[k] * 1e9), e, b0, ctrl, out, mode, Q[k], V[k], d, 0)
        t5 = clock()
        for name, a, b in zip(MESSAGE_PARTS, (t0, t1, t2, t3, t4, t1), (t1, t2, t3, t4, t5, t5)):
            rows[name].append(b - a)
    return {name: float(np.median(v)) / 1e3 for name, v in rows.items()}


def section_13(a) -> None:
    """Run and print section 13: the energy message's parts against the command."""
    print('\n13. the energy message per message: its parts beside the command it follows, us p50 '
          '(offline, 0.5 s at 1 kHz, the energy mode; without the publish)')
    print(f'   {"scenario":16s}' + ''.join(f'{n:>9s}' for n in MESSAGE_PARTS))
    for config in ('fig6_lines', 'two_link_circle', 'panda_circle'):
        r = bench_energy_message(config)
        print(f'   {config:16s}' + ''.join(f'{r[n]:9.1f}' for n in MESSAGE_PARTS), flush=True)
