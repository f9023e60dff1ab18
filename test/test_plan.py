"""
The energy mode's plan (control/energy_mode/plan.py, kernels.steer): the steering bound.

The mode's behaviour is test_sampled's; here the compiled step is checked against its definition
with the model's own dynamics: the held work from g^-1 tau_a (ABA), the command's acceleration
from an ABA at the command (kernels.steer has g's Cholesky factor and the acceleration under
another torque instead).
"""

import math

import numpy as np
from passive_compensation_ros import RobotModel
from passive_compensation_ros.control.energy_mode import kernels
import pytest


def _by_definition(model, q, qdot, tau, tau_a, G, limits, h, D, kinetic, msc, tol):
    """Plan._steer_and_correct's steering bound as its docstring says it, from Pinocchio."""
    work = 0.5 * h * h * float(tau_a @ model.inverse_mass_times(q, tau_a))
    s = 1.0
    if work > msc * kinetic:
        s = math.sqrt(msc * kinetic / work)
    if D > 0 and (D + 1) * work > tol * kinetic:
        s = min(s, math.sqrt(tol * kinetic / ((D + 1) * work)))
    if s == 1.0:  # the law's own torque (within its limits already)
        return s, tau, h * qdot + 0.5 * h * h * model.forward_dynamics(q, qdot, tau)
    out = tau - (1.0 - s) * tau_a
    if limits.size and (r := np.max(np.abs(out - G) / limits)) > 1.0:
        out = G + (out - G) / r
    dq0 = h * qdot + 0.5 * h * h * model.forward_dynamics(q, qdot, out)
    return s, out, dq0


def _panda():
    from passive_compensation_ros.model.resources import resolve_urdf

    uri = 'package://example-robot-data/robots/panda_description/urdf/panda.urdf'
    try:
        path = resolve_urdf(uri)
    except FileNotFoundError:
        pytest.skip('example-robot-data is not installed (requirements.txt pins it)')
    arm = RobotModel.from_urdf(path, locked_joints=['panda_finger_joint1', 'panda_finger_joint2'],
                               locked_positions=[0.02, 0.02])
    arm.set_gravity(True)
    return arm


@pytest.mark.parametrize('robot', ['two_link', 'panda'])
def test_steer_is_the_held_work_bound_and_the_motion_under_the_command(robot, rng):
    """
    kernels.steer = the steering bound and dq0 = h qdot + 1/2 h^2 qddot(command), by definition.

    Random states and torques; the steering strong enough that s < 1 in most cases, limits tight
    enough that tau - G is rescaled in some, gravity on for the Panda (G in tau). The kernel is
    given qddot under another torque (the held one, as the plan gives it): qddot(command) =
    qddot(held) + g^-1 (command - held) is exact in exact arithmetic (eq. 8 is affine in the
    torque). Cholesky against ABA differ by rounding: relative 1e-12 is ~1e4 ulps of the terms
    (cond(M) of the Panda is ~1e3).
    """
    model = RobotModel.two_link() if robot == 'two_link' else _panda()
    n, h = model.n, 1e-3
    L, V, out, dq0, q1 = np.empty((n, n)), np.empty((2, n)), np.empty(n), np.empty(n), np.empty(n)
    cases = {'scaled': 0, 'limited': 0}
    for k in range(200):
        q, qdot = rng.uniform(-1.5, 1.5, n), rng.uniform(-1.0, 1.0, n)
        G = model.gravity_torque(q) if model.gravity_enabled else np.empty(0)
        tau_a = rng.normal(0.0, 10.0 ** rng.uniform(0, 3), n)
        tau = tau_a + rng.normal(0.0, 5.0, n) + (G if G.size else 0.0)
        limits = np.full(n, 20.0) if k % 2 else np.empty(0)
        D, kinetic = int(rng.integers(0, 4)), float(rng.uniform(0.0, 2.0))
        held = rng.normal(0.0, 20.0, n)
        M, factored = model.mass_matrix(q), k % 4 >= 2
        if factored:  # as the plan gives it: accelerate's qddot, and its factor of M in L
            a = np.empty(n)
            kernels.accelerate(M, model.bias_torque(q, qdot), held, L, a)
        else:
            a = model.forward_dynamics(q, qdot, held)
        s = kernels.steer(h, D, kinetic, 0.05, 0.02, True, M, factored, q, qdot, a, held, tau,
                          tau_a, G, limits, L, V, out, dq0, q1)
        s_def, out_def, dq0_def = _by_definition(model, q, qdot, tau, tau_a,
                                                 G if G.size else np.zeros(n), limits, h, D,
                                                 kinetic, 0.05, 0.02)
        assert s == pytest.approx(s_def, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(out, out_def, rtol=1e-12, atol=1e-12 * np.abs(tau).max())
        np.testing.assert_allclose(dq0, dq0_def, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(q1, q + dq0)
        cases['scaled'] += s < 1.0
        cases['limited'] += bool(limits.size and np.abs(out - (G if G.size else 0.0)).max()
                                 >= 20.0 * (1 - 1e-12))
    assert cases['scaled'] >= 50 and cases['limited'] >= 10, cases  # both branches were taken


def test_steer_off_keeps_the_law():
    """
    Switched off (|w| < w_min, or disabled): s = 1 and the law's torque, however strong tau_a is.

    Given qddot at the command itself, the motion is that acceleration's to rounding (the
    correction g^-1 (tau - tau) is zero).
    """
    model = RobotModel.two_link()
    q, qdot, tau = np.array([0.3, 1.1]), np.array([0.5, -0.2]), np.array([3.0, -1.0])
    a = model.forward_dynamics(q, qdot, tau)
    out, dq0, q1 = np.empty(2), np.empty(2), np.empty(2)
    s = kernels.steer(1e-3, 2, 0.0, 0.05, 0.02, False, model.mass_matrix(q), False, q, qdot, a,
                      tau, tau, tau * 100.0, np.empty(0), np.full(2, 1.0), np.empty((2, 2)),
                      np.empty((2, 2)), out, dq0, q1)
    assert s == 1.0
    np.testing.assert_array_equal(out, tau)
    np.testing.assert_array_equal(dq0, 1e-3 * qdot + 0.5e-6 * a)


@pytest.mark.parametrize('robot', ['two_link', 'panda'])
def test_accelerate_is_pinocchios_forward_dynamics(robot, rng):
    """
    kernels.accelerate: M^-1 (tau - C qdot - G) from RNEA and M's Cholesky factor = ABA (eq. 8).

    Relative 1e-12, as above (two factorizations of one M, cond(M) ~1e3 on the Panda); L is M's
    factor to rounding (L L' = M).
    """
    model = RobotModel.two_link() if robot == 'two_link' else _panda()
    n = model.n
    L, qddot = np.empty((n, n)), np.empty(n)
    for _ in range(100):
        q, qdot = rng.uniform(-1.5, 1.5, n), rng.uniform(-2.0, 2.0, n)
        tau = rng.normal(0.0, 20.0, n)
        M = model.mass_matrix(q)
        kernels.accelerate(M, model.bias_torque(q, qdot), tau, L, qddot)
        aba = model.forward_dynamics(q, qdot, tau)
        np.testing.assert_allclose(qddot, aba, rtol=1e-12, atol=1e-12 * np.abs(aba).max())
        np.testing.assert_allclose(np.tril(L) @ np.tril(L).T, M, rtol=1e-13, atol=1e-14)


def test_fused_kernels_are_their_parts_to_the_bit(rng):
    """
    kernels.predict = accelerate then taylor; kernels.command = steer then correction (dPhi = 0).

    The fused calls only save crossings into compiled code (what a sample costs in Python); the
    arithmetic is the parts', in their order, so the numbers are equal, not close.
    Half the states have torque limits, a quarter are switched off, the rest steered hard enough
    to scale tau_a: every branch of both runs. finite says whether the command is.
    """
    model = RobotModel.two_link()
    n, h = model.n, 1e-3

    def buffers():  # V, the steered command, dq0, q1 (L is accelerate's factor)
        return np.empty((2, n)), np.empty(n), np.empty(n), np.empty(n)

    for k in range(100):
        q, qdot = rng.uniform(-1.5, 1.5, n), rng.uniform(-1.0, 1.0, n)
        M, bias, held = model.mass_matrix(q), model.bias_torque(q, qdot), rng.normal(0, 20, n)
        a1, a2, qs1, qs2 = np.empty(n), np.empty(n), np.empty((2, n)), np.empty((2, n))
        L1, L2 = np.empty((n, n)), np.empty((n, n))
        kernels.accelerate(M, bias, held, L1, a1)
        kernels.taylor(q, qdot, a1, 0.5 * h, qs1[0], qs1[1])
        kernels.predict(M, bias, held, L2, a2, q, qdot, 0.5 * h, qs2[0], qs2[1])
        for x, y in ((a1, a2), (qs1, qs2), (np.tril(L1), np.tril(L2))):
            np.testing.assert_array_equal(x, y)
        tau_a = rng.normal(0.0, 10.0 ** rng.uniform(0, 3), n)
        tau = tau_a + rng.normal(0.0, 5.0, n)
        limits = np.full(n, 20.0) if k % 2 else np.empty(0)
        gq, qq = M @ qdot, float(qdot @ M @ qdot)
        D, e = int(rng.integers(0, 4)), float(rng.normal(0.0, 1e-3))
        common = (h, D, 0.5 * qq, 0.05, 0.02, k % 4 != 1, M, True, q, qdot, a1, held, tau, tau_a,
                  np.empty(0), limits)
        (V, t1, d1, q1), out1 = buffers(), np.empty(n)
        s1 = kernels.steer(*common, L1.copy(), V, t1, d1, q1)
        lam_max = 0.05 / (h * (D + 1))
        lam1, c1 = kernels.correction(h, lam_max, e, 1.0 / (D + 1), qq, qdot, t1, gq, d1, 0.0,
                                      limits, out1)
        (V, t2, d2, q2), out2 = buffers(), np.empty(n)
        s2, lam2, c2, finite = kernels.command(*common, L1.copy(), V, t2, d2, q2, lam_max, e,
                                               1.0 / (D + 1), qq, gq, out2)
        assert (s1, lam1, c1) == (s2, lam2, c2) and finite
        for x, y in ((t1, t2), (d1, d2), (q1, q2), (out1, out2)):
            np.testing.assert_array_equal(x, y)
    bad = np.array([np.nan, 1.0])
    args = (h, 0, 0.5, 0.05, 0.02, True, np.eye(2), False, bad, bad, bad, bad, bad, bad,
            np.empty(0), np.empty(0), np.empty((2, 2)), *buffers(), 1.0, 0.0, 1.0, 1.0, bad,
            np.empty(2))
    assert kernels.command(*args)[3] is False  # a NaN state gives a command that says so
