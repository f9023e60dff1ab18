"""The plant integrator: accuracy that the energy figures can rely on."""

from conftest import FIG6_Q0, FIG6_QDOT0
import numpy as np
from passive_compensation_ros import (
    ConstantField,
    PassiveController,
    RK4Integrator,
    RobotModel,
    simulate,
)
import pytest


def test_free_motion_conserves_energy(arm):
    """Tau = 0 for 20 s at 1 kHz: RK4's global error ~ (h)^4 * 20 s -> drift far below 1e-9."""
    t, Q, V, _ = simulate(arm, None, FIG6_Q0, FIG6_QDOT0, 20.0, 1000.0)
    ek = np.array([arm.kinetic_energy(q, v) for q, v in zip(Q, V)])
    assert np.ptp(ek) / ek[0] < 1e-9


def test_rk4_is_fourth_order(arm):
    """Halving h divides the error of a 1 s run by ~2^4 = 16 (reference: h/64)."""
    tau = np.array([0.3, -0.2])

    def run(h):
        integ = RK4Integrator(arm, h)
        q, v = FIG6_Q0.copy(), FIG6_QDOT0.copy()
        for _ in range(int(round(1.0 / h))):
            q, v = integ.step(q, v, tau)
        return np.concatenate([q, v])

    ref = run(1e-3 / 64)
    e1 = np.abs(run(1e-2) - ref).max()
    e2 = np.abs(run(5e-3) - ref).max()
    assert 12 < e1 / e2 < 20


def test_zero_order_hold_work_is_tau_dot_dq(arm):
    """Under a held torque the energy exchanged over a step is exactly tau . (q1 - q0)."""
    integ = RK4Integrator(arm, 1e-3)
    tau = np.array([0.7, -1.1])
    q0, v0 = FIG6_Q0, FIG6_QDOT0
    q1, v1 = integ.step(q0, v0, tau)
    dE = arm.kinetic_energy(q1, v1) - arm.kinetic_energy(q0, v0)
    assert dE == pytest.approx(tau @ (q1 - q0), abs=1e-13)  # RK4 local error ~h^5 = 1e-15


def test_sampled_closed_loop_drift_is_first_order_in_the_period(arm):
    """Zero-order hold breaks power continuity at O(h): 10x the rate, ~10x less drift."""
    ctrl = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    drift = {}
    for rate in (100.0, 1000.0):
        _, Q, V, _ = simulate(arm, ctrl, FIG6_Q0, FIG6_QDOT0, 5.0, rate)
        ek = np.array([arm.kinetic_energy(q, v) for q, v in zip(Q, V)])
        drift[rate] = np.abs(ek - ek[0]).max() / ek[0]
    assert 5 < drift[100.0] / drift[1000.0] < 20


def test_bad_step():
    with pytest.raises(ValueError, match='integration step'):
        RK4Integrator(RobotModel.two_link(), 0.0)


def test_rk4_step_is_the_textbook_scheme(rng):
    """
    The RK4 step is the textbook scheme.

    RK4Integrator combines the stages in Python floats (faster for small n); the same scheme
    written with numpy vectors, as in a textbook, gives the same step to rounding (also for 7
    joints).
    """
    for model in (RobotModel.two_link(), RobotModel.planar([0.4] * 7, [1.0] * 7)):
        fd, n, h = model.forward_dynamics, model.n, 1e-2
        for _ in range(10):
            q, v, tau = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-1, 1, n)
            k1q, k1v = v, fd(q, v, tau)
            k2q, k2v = v + h / 2 * k1v, fd(q + h / 2 * k1q, v + h / 2 * k1v, tau)
            k3q, k3v = v + h / 2 * k2v, fd(q + h / 2 * k2q, v + h / 2 * k2v, tau)
            k4q, k4v = v + h * k3v, fd(q + h * k3q, v + h * k3v, tau)
            q1 = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            v1 = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            q2, v2 = RK4Integrator(model, h).step(q, v, tau)
            np.testing.assert_allclose(q2, q1, rtol=0, atol=1e-13)
            np.testing.assert_allclose(v2, v1, rtol=0, atol=1e-12)


def test_the_simulated_robot_refuses_what_a_drive_would_and_keeps_its_state():
    """SimulatedRobot: the one plant of robot_sim and simulate()."""
    from passive_compensation_ros.params.build import pulse_steps
    from passive_compensation_ros.sim.robot import SimulatedRobot

    arm = RobotModel.two_link()
    pulses = pulse_steps([(0.002, 0.002, np.array([0.0, 2.0]))], 1000.0)  # steps 2 and 3
    robot = SimulatedRobot(arm, 1000.0, [0.1, 0.2], [0.0, 0.0], max_command=10.0, pulses=pulses)
    assert robot.check_command([1.0])[1] == 'command has 1 entries, expected 2 (joint1, joint2)'
    assert 'not finite' in robot.check_command([float('nan'), 0.0])[1]
    assert 'exceeds max_command = 10' in robot.check_command([11.0, 0.0])[1]
    assert 'exceeds max_disturbance = 10' in robot.push([0.0, 20.0], 5)  # defaults to max_command
    ok, why = robot.check_command([0.5, -0.5])
    assert why is None
    # Each step is the RK4 step with tau + tau_e held over it, tau_e on steps 2 and 3 only.
    integ = RK4Integrator(arm, 1e-3)
    q, v = np.array([0.1, 0.2]), np.zeros(2)
    for k in range(5):
        tau_e = np.array([0.0, 2.0]) if k in (2, 3) else np.zeros(2)
        q, v = integ.step(q, v, ok + tau_e)
        assert robot.step(ok) is None
        np.testing.assert_array_equal(robot.q, q)
        np.testing.assert_array_equal(robot.qdot, v)
    assert robot.k == 5 and robot.t == 0.005 and robot.applied.tolist() == [0.5, -0.5]
    # A state that would go non-finite is not taken: the robot stays where it was and says why.
    robot.max_disturbance = float('inf')
    assert robot.push([0.0, 1e300], 1) is None
    why = robot.step(ok)
    assert 'went non-finite over the step from t = 0.005000 s' in why
    assert robot.k == 5 and np.all(np.isfinite(robot.q))
