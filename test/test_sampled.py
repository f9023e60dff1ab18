"""
The discrete-time power-continuous mode (passive_compensation_ros.control.energy_mode).

The targets run the sampled loop offline (reference.scenario_sampled): the same RK4, law and
zero-order hold as the lockstep ROS loop, which equals it to 1e-12 (test_robot_sim,
test_lockstep_is_the_offline_sampled_loop, with and without the correction). The ROS loop itself is
checked on shorter runs below.
"""

import functools

from conftest import FIG6_Q0, FIG6_QDOT0, FIG7_Q0, FIG7_QDOT0, ROOT
import numpy as np
from passive_compensation_ros import (
    ConstantField,
    PassiveController,
    PotentialField,
    RK4Integrator,
    RobotModel,
    SampledPassiveController,
)
from passive_compensation_ros.studies import run_scenario
from passive_compensation_ros.studies.reference import scenario_sampled
import pytest


def cfg(name):
    return str(ROOT / 'config' / f'{name}.yaml')


@functools.lru_cache(maxsize=None)
def sampled(name, rate, correction):
    return scenario_sampled(cfg(name), rate, correction=correction)[0]


# ---------------------------------------------------------------------- the energy account
def test_interval_energy_is_exact_under_zero_order_hold(arm, rng):
    """
    The interval energy is exact under zero-order hold.

    E_k = tau . (q_k+1 - q_k) is the energy a held torque puts in, whatever the dynamics did: the
    plant's kinetic energy changes by exactly that (RK4 with 50 substeps: ~1e-13).
    """
    integ = RK4Integrator(arm, 1e-2, substeps=50)
    for _ in range(20):
        q, v, tau = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2)
        q1, v1 = integ.step(q, v, tau)
        dk = arm.kinetic_energy(q1, v1) - arm.kinetic_energy(q, v)
        assert dk == pytest.approx(float(tau @ (q1 - q)), abs=1e-10)


def test_energy_error_accounts_what_the_plant_received(arm):
    """
    The energy error accounts what the plant received.

    e is the plant's energy change beyond the continuous law's, measured: for a constant field (and
    the plant = the model) U_k(t_k) - U_k(0) = e_k at every sample, with or without correction.
    """
    for correct in (False, True):
        s = SampledPassiveController(
            PassiveController(arm, ConstantField([1.0, -2.0]), 1.5), correct=correct, period=1e-3
        )
        integ = RK4Integrator(arm, 1e-3)
        q, v = FIG6_Q0.copy(), FIG6_QDOT0.copy()
        k0 = arm.kinetic_energy(q, v)
        applied = None
        for k in range(500):
            out = s.command(k * 1e-3, q, v, applied)
            # RK4 at 1 kHz adds ~1e-13 J per step on top of the exact exchange.
            assert arm.kinetic_energy(q, v) - k0 == pytest.approx(out.energy_error, abs=1e-10)
            q, v = integ.step(q, v, out.tau)
            applied = out.tau
        assert (abs(out.energy_error) > 1e-5) == (
            not correct
        )  # plain hold drifts, the mode does not


def test_the_correction_is_along_qdot_bounded_and_defers_at_rest(arm):
    ctrl = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    # fallback_error large: the supervisor would (rightly) fall back on an error this size out of
    # nowhere.
    s = SampledPassiveController(ctrl, period=1e-3, max_speed_change=0.05, fallback_error=1e3)
    s.energy_error = -0.3  # a lot to give back
    out = s.command(0.0, FIG6_Q0, FIG6_QDOT0)
    extra = out.tau - out.law.tau  # the law (at the midpoint) + the correction
    g_qdot = arm.mass_matrix(FIG6_Q0) @ FIG6_QDOT0
    np.testing.assert_allclose(extra, out.correction * g_qdot, rtol=1e-12)  # along g qdot only
    assert out.clipped and out.correction * 1e-3 == pytest.approx(0.05)  # |lambda| h bounded
    assert out.tank == pytest.approx(0.3)
    # At rest there is no direction to correct along: nothing, no NaN, the error waits.
    s.energy_error = 0.3
    out = s.command(1e-3, FIG6_Q0, np.zeros(2))
    assert out.correction == 0.0 and np.all(np.isfinite(out.tau))


def test_the_plan_never_gives_back_more_than_was_lost(arm):
    """
    The plan never gives back more than was lost.

    With e < 0 (the loop lost energy), the interval is planned to end at e <= 0, never above: the
    measured e after it is at most the one-step prediction error (~1e-9 J here).
    """
    ctrl = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    integ = RK4Integrator(arm, 1e-3)
    for lost in (1e-6, 1e-3, 0.1):
        s = SampledPassiveController(ctrl, period=1e-3)
        q, v = FIG6_Q0.copy(), FIG6_QDOT0.copy()
        s.command(0.0, q, v)
        s.energy_error = -lost
        out = s.command(
            1e-3, q, v, applied=s._prev.tau
        )  # same state: the interval exchanged nothing
        q1, v1 = integ.step(q, v, out.tau)
        after = s.command(2e-3, q1, v1, applied=out.tau)
        assert after.energy_error <= 1e-9, lost
        assert after.energy_error >= -lost - 1e-9


def test_torque_limit_bounds_the_corrected_command(arm):
    ctrl = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5, torque_limit=0.5)
    s = SampledPassiveController(ctrl, period=1e-3, max_speed_change=1.0, fallback_error=1e3)
    s.energy_error = -10.0
    out = s.command(0.0, FIG6_Q0, 3 * FIG6_QDOT0)
    assert np.abs(out.tau).max() <= 0.5 + 1e-12 and out.correction > 0


def test_bad_applied_torque_is_refused(arm):
    s = SampledPassiveController(PassiveController(arm, ConstantField([1.0, -2.0]), 1.5))
    s.command(0.0, FIG6_Q0, FIG6_QDOT0)
    for bad in ([1.0], [np.nan, 0.0]):
        with pytest.raises(ValueError, match='applied torque'):
            s.command(1e-3, FIG6_Q0, FIG6_QDOT0, applied=bad)


def test_lost_commands_are_accounted_with_the_torque_applied(arm):
    """
    Lost commands are accounted with the torque applied.

    A robot that held something else (a lost command: zero torque on every 5th step) still ends
    with the continuous law's energy when the accounting uses the applied torque (effort); with the
    controller's own commands instead it cannot see the error.
    """
    ctrl = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    drift = {}
    for use_effort in (True, False):
        s = SampledPassiveController(ctrl, period=1e-3)
        integ = RK4Integrator(arm, 1e-3)
        q, v = FIG6_Q0.copy(), FIG6_QDOT0.copy()
        k0 = arm.kinetic_energy(q, v)
        applied = None
        ks = []
        for k in range(3000):
            tau = s.command(k * 1e-3, q, v, applied if use_effort else None).tau
            applied = np.zeros(2) if k % 5 == 4 else tau
            q, v = integ.step(q, v, applied)
            ks.append(arm.kinetic_energy(q, v))
        drift[use_effort] = np.ptp(ks) / k0
    # Effort-based: a lost step's error is seen and corrected at the next sample (measured 3.3e-9);
    # with its own commands the controller mistakes the lost steps' work (measured 2.5e-4).
    assert drift[True] < 1e-7 and drift[False] > 1e-5


@pytest.mark.parametrize('field_name', ['constant', 'potential'])
def test_the_held_torque_is_the_interval_average_of_the_law(arm, field_name):
    """
    The held torque is the interval average of the law.

    Zero-order hold applies one torque over [t, t + h]; the continuous law would have applied
    tau(t') along the way. The law at the sample is off its interval average by O(h); at the
    predicted midpoint (the mode's default) by O(h^2): halving h divides the error by ~2 and ~4
    (measured 2.0 and 4.0).
    """
    if field_name == 'constant':
        field, beta, q0, v0 = ConstantField([1.0, -2.0]), 1.5, FIG6_Q0, FIG6_QDOT0
    else:
        field, beta, q0, v0 = (
            PotentialField.task_space_quadratic(arm, [0.0, 1.0], 1.0),
            2.0,
            FIG7_Q0,
            FIG7_QDOT0,
        )
    law = PassiveController(arm, field, beta)
    errors = {False: [], True: []}
    for h in (1e-2, 5e-3, 2.5e-3):
        # The continuous closed loop over [0, h] (RK4 at h/500, the law at every substep) and the
        # trapezoidal average of its torque: O((h/500)^2), far below the errors compared here.
        n = 500
        integ = RK4Integrator(arm, h / n)
        q, v = q0.copy(), v0.copy()
        total, tau = np.zeros(2), law.torque(q0, v0)
        for _ in range(n):
            q, v = integ.step(q, v, tau)
            tau_next = law.torque(q, v)
            total += 0.5 * (tau + tau_next)
            tau = tau_next
        average = total / n
        for midpoint in (False, True):
            out = SampledPassiveController(law, period=h, midpoint=midpoint).command(0.0, q0, v0)
            errors[midpoint].append(np.linalg.norm(out.law.tau - average))
    at_sample, at_midpoint = np.array(errors[False]), np.array(errors[True])
    assert np.all(
        (at_sample[:-1] / at_sample[1:] > 1.8) & (at_sample[:-1] / at_sample[1:] < 2.2)
    )  # O(h)
    assert np.all(at_midpoint[:-1] / at_midpoint[1:] > 3.5)  # O(h^2)
    assert np.all(at_midpoint < 0.01 * at_sample)


# ---------------------------------------------------------------------- Section VI targets
def test_fig6_at_1khz():
    plain, mode = sampled('fig6_lines', 1000.0, False), sampled('fig6_lines', 1000.0, True)
    assert plain['kinetic_drift_before_push'] > 5e-4  # plain hold: 1.1e-3
    assert mode['kinetic_drift_before_push'] <= 1e-7  # measured 2.9e-9
    assert mode['kinetic_drift_after_push'] <= 1e-7  # measured 8.7e-10
    # The push's work stays in the robot: the controller does not cancel the environment's energy
    # (plain hold and the continuous reference: -0.212 J).
    assert mode['kinetic_change_by_push'] == pytest.approx(
        plain['kinetic_change_by_push'], rel=0.01
    )
    assert mode['final_misalignment_deg'] <= 2 * plain['final_misalignment_deg']
    assert mode['tip_direction_spread_deg_18_20'] <= 2 * plain['tip_direction_spread_deg_18_20']
    assert mode['max_energy_error'] < 1e-7  # passive: never above ~0


def test_fig8_at_1khz_wrong_model():
    plain, mode = sampled('fig8_mismatch', 1000.0, False), sampled('fig8_mismatch', 1000.0, True)
    assert mode['kinetic_drift'] <= 1e-6  # measured 7.0e-7 (plain 8.4e-4)
    assert mode['tip_direction_spread_deg_18_20'] <= 2 * plain['tip_direction_spread_deg_18_20']
    assert mode['final_misalignment_deg'] <= 2 * plain['final_misalignment_deg']


def test_fig7_at_1khz():
    plain, mode = sampled('fig7_potential', 1000.0, False), sampled('fig7_potential', 1000.0, True)
    assert mode['total_energy_drift'] <= 1e-4  # measured 1.6e-7 (plain 5.5e-2)
    assert mode['final_misalignment_deg'] <= 2 * plain['final_misalignment_deg']
    assert mode['max_abs_torque'] <= plain['max_abs_torque'] * 1.05


@pytest.mark.parametrize('name', ['fig6_lines', 'fig7_potential', 'fig8_mismatch'])
def test_at_100hz_never_worse_than_plain_hold(name):
    plain, mode = sampled(name, 100.0, False), sampled(name, 100.0, True)
    for key, v in plain.items():
        if key.endswith('drift') or 'drift_' in key:
            assert mode[key] <= v, key
    assert (
        np.isfinite(mode['max_abs_torque'])
        and mode['max_abs_torque'] <= 1.05 * plain['max_abs_torque']
    )
    assert mode['final_misalignment_deg'] <= 2 * plain['final_misalignment_deg']
    for key in ('tip_direction_spread_deg_5_10', 'tip_direction_spread_deg_18_20'):
        if key in plain:
            assert mode[key] <= 2 * plain[key], key
    if name == 'fig7_potential':
        assert mode['total_energy_drift'] <= 1e-2  # measured 1.6e-4 (plain 0.91)


def test_potential_field_energy_is_kept_from_the_first_sample():
    """
    Keep U_k + U put over the first 0.5 s of Fig. 7.

    Fig. 7 start through the mode: U_k + U stays put over the first 0.5 s (the transient with the
    largest torques).
    """
    arm = RobotModel.two_link()
    field = PotentialField.task_space_quadratic(arm, [0.0, 1.0], 1.0)
    s = SampledPassiveController(PassiveController(arm, field, 2.0), period=1e-3)
    integ = RK4Integrator(arm, 1e-3)
    q, v = FIG7_Q0.copy(), FIG7_QDOT0.copy()

    def E(q, v):
        return arm.kinetic_energy(q, v) + field.U(arm, q)

    e0, applied, worst = E(q, v), None, 0.0
    for k in range(500):
        out = s.command(k * 1e-3, q, v, applied)
        q, v = integ.step(q, v, out.tau)
        applied = out.tau
        worst = max(worst, abs(E(q, v) - e0))
    assert worst / e0 < 1e-6


# ---------------------------------------------------------------------- through the ROS loop
@pytest.mark.ros
def test_ros_loop_keeps_the_energy_and_reports_the_account(tmp_path):
    """
    run_scenario (lockstep, the mode on by default).

    Fig. 6 for 2 s at 1 kHz; the energy topic carries e, the tank and lambda.
    """
    from passive_compensation_ros.recording import runs

    m = run_scenario.run(cfg('fig6_lines'), str(tmp_path), duration=2.0, figures=False, quiet=True)
    assert m['kinetic_drift'] <= 1e-7
    e = runs.load(str(tmp_path / 'run.mcap')).energy()
    assert np.all(e['correcting'] == 1.0)
    assert np.abs(e['energy_error']).max() < 1e-7 and np.all(e['tank'] >= 0)
    assert np.all(np.isfinite(e['correction'])) and np.any(e['correction'] != 0)
    np.testing.assert_allclose(e['tank'], np.maximum(0, -e['energy_error']))


@pytest.mark.parametrize('declared', [None, 1e-3], ids=['learned', 'declared'])
def test_a_burst_of_late_states_cannot_move_the_period(declared):
    """
    The period a starved loop learns is its real one, and its on-time steps stay in the account.

    A 1 kHz loop whose states come every 3 ms for 0.5 s (a starved controller sees every third
    state), then on time again: the period stays 1 ms (the median of all recent steps would
    learn 3 ms and then leave the real 1 ms steps out as "shorter than half the period"), no
    interval is left out, and D (the longest age) is the 2 extra intervals a command was held.
    One rogue state 0.1 ms after a real one is left out and does not move the period.
    """
    from passive_compensation_ros.sim.robot import SimulatedRobot

    arm = RobotModel.two_link()
    law = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    s = SampledPassiveController(law, period=declared)
    robot = SimulatedRobot(arm, 1000.0, FIG6_Q0, FIG6_QDOT0)
    applied = None
    periods = []
    for i in range(1200):
        every = 3 if 200 <= i < 367 else 1  # 167 states 3 ms apart: 0.5 s starved
        out = s.command(robot.k * 1e-3, robot.q, robot.qdot, applied)
        for _ in range(every):
            robot.step(out.tau)
        applied = robot.applied
        periods.append(s.h)
    assert s.stats['skipped'] == 0, s.stats
    assert periods[-1] == pytest.approx(1e-3, rel=1e-9)
    assert all(h == pytest.approx(1e-3, rel=1e-9) for h in periods[5:]), set(periods)
    assert s.hold(robot.k * 1e-3)[0] <= 2  # a held state is one answer late, at most
    # A rogue state 0.1 ms after the last real one: left out, the period stays.
    t = robot.k * 1e-3
    out = s.command(t, robot.q, robot.qdot, applied)  # the real state, then the rogue
    bad = s.command(t + 1e-4, robot.q + 1e-4 * robot.qdot, robot.qdot, out.tau)
    assert bad.skipped is not None and 'shorter than half the period' in bad.skipped
    assert s.h == pytest.approx(1e-3, rel=1e-9)


_PLAIN_MODE = """
from passive_compensation_ros.studies.reference import scenario_sampled
import test_sampled as t
out = {}
for name in ('fig6_lines', 'fig7_potential'):
    _, (_, q, qdot, tau), _, _ = scenario_sampled(
        t.cfg(name), correction=True, duration=0.5,
        channel={'command_delay': 1, 'late_probability': 0.2, 'late_burst': 3, 'late_seed': 0})
    out[name] = np.column_stack([q, qdot, tau]).tolist()
"""


def test_the_compiled_mode_is_its_plain_python_source():
    """
    energy_mode/kernels.py, ledger.py and the RK4 plant run by Python (NUMBA_DISABLE_JIT).

    0.5 s of Fig. 6 and Fig. 7 with delayed and late commands: every kernel of the account and
    the plan, the correction with the torque limits and the storage (Fig. 7's potential).
    """
    from uncompiled import run_uncompiled

    plain = run_uncompiled(_PLAIN_MODE)
    for name in ('fig6_lines', 'fig7_potential'):
        _, (_, q, qdot, tau), _, _ = scenario_sampled(
            cfg(name), correction=True, duration=0.5,
            channel={'command_delay': 1, 'late_probability': 0.2, 'late_burst': 3,
                     'late_seed': 0})
        got = np.column_stack([q, qdot, tau])
        # the same operations in the same order, compiled or not: the same run to rounding
        assert np.abs(got - plain[name]).max() <= 1e-12 * max(1.0, np.abs(got).max()), name
