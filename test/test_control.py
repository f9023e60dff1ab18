"""PassiveController: the paper's claims (Theorems 1-3, Remark 2) on this code."""

import math

from conftest import FIG6_Q0, FIG6_QDOT0, FIG7_Q0, FIG7_QDOT0
import numpy as np
from passive_compensation_ros import (
    ConstantField,
    PassiveController,
    PotentialField,
    RobotModel,
    Sample,
)
from passive_compensation_ros.studies.reference import simulate_continuous
import pytest
import scipy.linalg


def power_scale(ctrl, q, qdot):
    """
    |qdot| times the sum of the sizes of the four terms of eqs.

    (11)-(12): what <tau_a|qdot> = 0 cancels, so the scale that rounding errors are relative
    to.
    """
    M = ctrl.model.mass_matrix(q)
    w, gw, _, g_nww = ctrl.field.evaluate(ctrl.model, q, M)
    ww, qw = w @ gw, qdot @ gw
    p = qdot - qw / ww * w
    sizes = [
        qw**2 / ww**2 * np.linalg.norm(g_nww),
        abs(qw * (g_nww @ qdot)) / ww**2 * np.linalg.norm(gw),
        ctrl.beta * (p @ M @ p) / np.sqrt(ww) * np.linalg.norm(gw),
        ctrl.beta * abs(qw) / np.sqrt(ww) * np.linalg.norm(M @ p),
    ]
    return np.linalg.norm(qdot) * sum(sizes)


def controllers():
    arm = RobotModel.two_link()
    wrong = RobotModel.two_link(
        m1=1.5, m2=0.7
    )  # Fig. 8 / Remark 2: the controller's model is wrong
    three = RobotModel.planar([1.0, 0.8, 0.5], [1.0, 0.6, 0.3])
    return {
        'constant': PassiveController(arm, ConstantField([1.0, -2.0]), 1.5),
        'potential': PassiveController(
            arm, PotentialField.task_space_quadratic(arm, [0.0, 1.0], 1.0), 2.0
        ),
        'wrong_model': PassiveController(wrong, ConstantField([1.0, -2.0]), 1.5),
        'three_dof': PassiveController(three, ConstantField([1.0, -0.5, 0.7]), 1.0),
        'three_dof_potential': PassiveController(
            three, PotentialField.joint_space_quadratic(three, [0.2, 0.9, -0.4], 1.0), 1.0
        ),
        'limited': PassiveController(arm, ConstantField([1.0, -2.0]), 1.5, torque_limit=0.05),
    }


@pytest.mark.parametrize('name', list(controllers()))
def test_power_continuity(name, rng):
    """
    <tau_a | qdot> = 0 for every state (Theorem 2).

    <tau_a | qdot> = 0 for every state (Theorem 2; Remark 2: for any model). 1000 random states.
    tau_a . qdot is a sum of terms that cancel exactly, so only rounding (~1e-16 of their size)
    remains; 1e-13 of the terms' size leaves room for the few dozen operations that produce them.
    """
    ctrl = controllers()[name]
    n = ctrl.n
    worst = 0.0
    for q, qdot in zip(
        rng.uniform(-math.pi, math.pi, size=(1000, n)), rng.normal(scale=2.0, size=(1000, n))
    ):
        terms = ctrl.evaluate(q, qdot)
        scale = power_scale(ctrl, q, qdot)
        worst = max(worst, abs(terms.tau_a @ qdot) / scale, abs(terms.tau_n @ qdot) / scale)
    print(f'{name}: worst |<tau_a|qdot>| relative to its terms = {worst:.2e}')
    assert worst < 1e-13, worst


def test_torque_limit_scales_the_whole_vector(rng):
    free = controllers()['constant']
    limited = controllers()['limited']
    acted = 0
    for q, qdot in zip(rng.uniform(-3, 3, size=(200, 2)), rng.normal(scale=2.0, size=(200, 2))):
        a, b = free.evaluate(q, qdot), limited.evaluate(q, qdot)
        assert np.max(np.abs(b.tau)) <= 0.05 * (1 + 1e-12)
        if b.limited:
            acted += 1
            # Same direction: b.tau = s * a.tau with 0 < s < 1 (no clipped components).
            s = (b.tau @ a.tau) / (a.tau @ a.tau)
            np.testing.assert_allclose(b.tau, s * a.tau, atol=1e-14)
            assert 0 < s < 1
    assert acted > 50


def test_beta0_matches_brute_force_and_known_supremum():
    ctrl = controllers()['constant']
    arm = ctrl.model
    # Brute force over unit vectors v = L^-T (cos t, sin t) of the metric, eq. (13) literally.
    for q in ([0.1, 0.5], [-1.0, 2.0], [2.0, -2.5]):
        q = np.array(q)
        L = np.linalg.cholesky(arm.mass_matrix(q))
        w = ctrl.field.w(arm, q)
        w_norm = math.sqrt(w @ arm.mass_matrix(q) @ w)
        best = 0.0
        for t in np.linspace(0, math.pi, 20001):
            v = np.linalg.solve(L.T, [math.cos(t), math.sin(t)])
            best = max(
                best,
                abs(ctrl.field.covariant_derivative(arm, q, v) @ arm.mass_matrix(q) @ v) / w_norm,
            )
        assert ctrl.beta0(q) == pytest.approx(
            best, rel=1e-6
        )  # grid of 2e4 angles: error ~ (pi/2e4)^2
    # M depends on q2 only, so sup over q2 is sup over Q; the scenarios quote sup beta_0 ~ 1.21
    # for w = [1, -2].
    sup = max(ctrl.beta0(np.array([0.0, x])) for x in np.linspace(-math.pi, math.pi, 3601))
    assert sup == pytest.approx(1.2118, abs=5e-4)
    assert ctrl.beta > sup


def test_fused_law_equals_eqs_11_12_as_printed(rng):
    """
    The fast law equals eqs. (11)-(12) as printed.

    evaluate() builds tau_a from g nabla_w w, g w and g qdot on Python floats (the fast path);
    control.tau_a_as_printed writes eqs. (11)-(12) term by term with p, <.,.> and |.| in numpy, as
    the paper prints them. Rounding: a few ulps of the terms' sizes.
    """
    from passive_compensation_ros.control.passive import tau_a_as_printed

    for name, ctrl in controllers().items():
        if ctrl.torque_limit is not None:
            continue  # the limit's scaling: test_torque_limit_scales_the_whole_vector
        model = ctrl.model
        for _ in range(100):
            q, qdot = rng.uniform(-2, 2, ctrl.n), rng.uniform(-2, 2, ctrl.n)
            M = model.mass_matrix(q)
            w, gw, _, g_nww = ctrl.field.evaluate(model, q, M)
            tau_n, tau_a, p = tau_a_as_printed(M, w, g_nww, qdot, ctrl.beta)
            terms = ctrl.evaluate(q, qdot)
            scale = power_scale(ctrl, q, qdot) / np.linalg.norm(qdot)
            assert np.abs(terms.tau_a - tau_a).max() <= 1e-13 * scale, name
            assert np.abs(terms.tau_n - tau_n).max() <= 1e-13 * scale, name
            np.testing.assert_allclose(terms.p, p, rtol=0, atol=1e-14 * np.abs(qdot).max())
            assert abs(tau_a @ qdot) <= 1e-13 * scale * np.linalg.norm(qdot)  # Remark 2


def test_pencil_closed_form_matches_the_general_eigensolver(rng):
    """
    Check beta_0's 2x2 fast path and the reuse of a sample's terms.

    beta_0's 2x2 fast path (the roots of det(S - lambda g) = 0) against Cholesky + eigvalsh, and
    the reuse of this sample's terms against a fresh evaluation, for both field kinds and n = 3.
    """
    from passive_compensation_ros.control.passive import _pencil_spectral_radius

    for _ in range(200):
        A = rng.normal(size=(2, 2))
        M = A @ A.T + 0.1 * np.eye(2)
        S = rng.normal(size=(2, 2))
        S = S + S.T
        Linv = np.linalg.inv(np.linalg.cholesky(M))
        ref = np.max(np.abs(np.linalg.eigvalsh(Linv @ S @ Linv.T)))
        assert _pencil_spectral_radius(S, M) == pytest.approx(ref, rel=1e-10)
    for n in (3, 7):  # the compiled form: scipy's generalized eigh (another LAPACK path) judges
        A = rng.normal(size=(n, n))
        M = A @ A.T + 0.1 * np.eye(n)
        S = rng.normal(size=(n, n))
        S = S + S.T
        ref = np.max(np.abs(scipy.linalg.eigh(S, M, eigvals_only=True)))
        assert _pencil_spectral_radius(S, M) == pytest.approx(ref, rel=1e-10)
    for ctrl in controllers().values():
        q, v = rng.uniform(-2, 2, ctrl.n), rng.uniform(-2, 2, ctrl.n)
        terms = ctrl.evaluate(q, v)
        assert ctrl.beta0(q, terms) == pytest.approx(ctrl.beta0(q), rel=1e-12)
        # Reusing the sample's terms gives the same energies to rounding (g w is dU itself there).
        # ... and so do the metric terms alone (what the energy topic uses when the law ran at the
        # midpoint).
        state = ctrl.sample(q, v)
        # One per-sample state: the law's ControlTerms carry the same Sample fields as sample()
        # (computed by the field's evaluate() there, by field.w() here: equal to rounding).
        for name in Sample.__slots__:
            assert np.allclose(getattr(terms, name), getattr(state, name), rtol=1e-12, atol=1e-15)
        assert ctrl.beta0(q, state) == pytest.approx(ctrl.beta0(q), rel=1e-12)
        fresh = ctrl.energies(q, v)
        for reused in (ctrl.energies(q, v, terms), ctrl.energies(q, v, state)):
            for name in ('kinetic', 'kinetic_w', 'kinetic_p', 'potential', 'total'):
                assert getattr(reused, name) == pytest.approx(
                    getattr(fresh, name), rel=1e-12, abs=1e-15
                ), name


def test_theorem1_velocity_along_w_stays_along_w(arm):
    """tau_n alone (beta -> 0 would still add nothing when p = 0): start with qdot0 = alpha0 w."""

    class Nominal:

        def __init__(self, c):
            self.c = c

        def torque(self, q, qdot):
            return self.c.tau_n(q, qdot)

    for ctrl in (controllers()['constant'], controllers()['three_dof']):
        model = ctrl.model
        q0 = np.full(model.n, 0.3)
        q0[1] = 1.2
        qdot0 = 0.7 * ctrl.field.w(model, q0)
        tr = simulate_continuous(model, Nominal(ctrl), q0, qdot0, 5.0, samples_per_second=50)
        angles = [ctrl.angle(q, v) for q, v in zip(tr.q, tr.qdot)]
        # DOP853 at rtol 1e-10: the angle (a square root of the p-energy ratio) stays below ~1e-6.
        assert max(angles) < 1e-6
        ek = [model.kinetic_energy(q, v) for q, v in zip(tr.q, tr.qdot)]
        assert np.ptp(ek) / ek[0] < 1e-8


def test_theorem2_p_energy_decreases_and_angle_converges(arm):
    ctrl = controllers()['constant']
    tr = simulate_continuous(arm, ctrl, FIG6_Q0, FIG6_QDOT0, 20.0, samples_per_second=100)
    e = [ctrl.energies(q, v) for q, v in zip(tr.q, tr.qdot)]
    ek = np.array([x.kinetic for x in e])
    kp = np.array([x.kinetic_p for x in e])
    assert np.ptp(ek) / ek[0] < 1e-8  # power continuity, at the integrator's accuracy
    assert (
        np.max(np.diff(kp)) <= 1e-10 * kp[0]
    )  # 1/2<p,p> non-increasing (beta = 1.5 > sup beta_0)
    assert kp[-1] < 1e-12 * kp[0]
    assert (
        ctrl.angle(tr.q[-1], tr.qdot[-1]) < 1e-6
    )  # -> 0 (the start is 45 deg off, closer to 0 than pi)
    # Objective 1 in the workspace: w = [1, -2] traces straight lines through the origin.
    tip = np.array([arm.tip_position(q)[:2] for q in tr.q[tr.t >= 18.0]])
    direction = np.mod(np.arctan2(tip[:, 1], tip[:, 0]), math.pi)
    assert np.ptp(direction) < math.radians(0.01)


def test_theorem3_total_energy_constant_and_torque_bounded(arm):
    ctrl = controllers()['potential']
    tr = simulate_continuous(arm, ctrl, FIG7_Q0, FIG7_QDOT0, 20.0, samples_per_second=200)
    total = np.array([ctrl.energies(q, v).total for q, v in zip(tr.q, tr.qdot)])
    assert np.ptp(total) / total[0] < 1e-8
    w_norm = np.array([ctrl.evaluate(q, v).w_norm for q, v in zip(tr.q, tr.qdot)])
    tau = np.array([np.abs(ctrl.torque(q, v)).max() for q, v in zip(tr.q, tr.qdot)])
    assert w_norm.min() < 0.05 * w_norm.max()  # the run passes close to the minimum ...
    assert tau.max() < 10.0 * total[0] / 1.0  # ... with torques of the order of the energy scale
    assert np.all(np.isfinite(tau))


def test_switch_off_near_w_zero(arm):
    ctrl = controllers()['potential']
    q_star = ctrl.field.q_star
    terms = ctrl.evaluate(q_star, np.array([0.3, -0.2]))
    assert terms.switched_off
    np.testing.assert_array_equal(terms.tau_a, 0.0)
    np.testing.assert_allclose(terms.tau, 0.0, atol=1e-12)
    # Close to, but outside, the threshold the torque stays bounded (Section V), no 1/|w| blow-up.
    for d in (1e-3, 1e-4, 1e-5):
        t = ctrl.evaluate(q_star + np.array([d, -d]), np.array([0.3, -0.2]))
        assert not t.switched_off and np.abs(t.tau).max() < 1.0
    e = ctrl.energies(q_star, np.array([0.3, -0.2]))
    assert math.isnan(e.kinetic_w) and math.isnan(e.kinetic_p) and e.kinetic > 0


def test_disabled_keeps_only_the_conservative_part(arm):
    on = controllers()['potential']
    off = PassiveController(arm, on.field, 2.0, enabled=False)
    q, qdot = np.array([0.2, 1.0]), np.array([0.3, 0.1])
    np.testing.assert_allclose(off.torque(q, qdot), -on.field.dU(arm, q), atol=1e-14)


def test_gravity_compensation_is_added():
    # A vertical two-link arm: rotate the base so joints turn about y and gravity acts in the
    # plane.
    import pinocchio as pin

    m = RobotModel.two_link(gravity=True)
    m.model.jointPlacements[1] = pin.SE3(pin.utils.rotate('x', math.pi / 2), np.zeros(3))
    m2 = RobotModel(m.model, 'tip', gravity=True)
    ctrl = PassiveController(m2, ConstantField([1.0, -2.0]), 1.5)
    q = np.array([0.3, 0.4])
    G = m2.gravity_torque(q)
    assert np.abs(G).max() > 1.0
    no_g = RobotModel(m.model, 'tip', gravity=False)
    ref = PassiveController(no_g, ConstantField([1.0, -2.0]), 1.5).torque(q, np.array([0.1, 0.2]))
    np.testing.assert_allclose(ctrl.torque(q, np.array([0.1, 0.2])), ref + G, atol=1e-12)


@pytest.mark.parametrize(
    'q, qdot, msg',
    [
        ([float('nan'), 0.0], [0.0, 0.0], 'q must be finite'),
        ([0.0, 0.0], [0.0, float('inf')], 'qdot must be finite'),
        ([0.0, 0.0, 0.0], [0.0, 0.0], r'q must have shape \(2,\)'),
        ([0.0, 0.0], [0.0], r'qdot must have shape \(2,\)'),
    ],
)
def test_bad_state_is_refused(q, qdot, msg):
    with pytest.raises(ValueError, match=msg):
        controllers()['constant'].torque(q, qdot)


def test_bad_parameters_are_refused(arm):
    f = ConstantField([1.0, -2.0])
    for beta in (0.0, -1.0, float('nan'), 'x'):
        with pytest.raises(ValueError, match='beta must be'):
            PassiveController(arm, f, beta)
    with pytest.raises(ValueError, match='torque_limit'):
        PassiveController(arm, f, 1.0, torque_limit=-1.0)
    with pytest.raises(ValueError, match='w_min'):
        PassiveController(arm, f, 1.0, w_min=-1e-3)


def test_per_joint_torque_limits_scale_the_whole_vector_to_the_tightest_joint(arm, rng):
    """
    One limit per joint (a URDF's effort limits): each |tau_i| <= L_i, one at it, same direction.

    Before, the smallest URDF limit bounded every joint: on a UR5 the wrist's 28 N m capped the
    shoulder (150 N m), whose gravity compensation alone nearly reaches it.
    """
    limits = [0.3, 0.05]
    free = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    limited = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5, torque_limit=limits)
    assert limited.torque_limits == limits and limited.torque_limit == 0.05
    acted = 0
    for q, qdot in zip(rng.uniform(-3, 3, size=(200, 2)), rng.normal(scale=2.0, size=(200, 2))):
        a, b = free.evaluate(q, qdot), limited.evaluate(q, qdot)
        assert np.all(np.abs(b.tau) <= np.array(limits) * (1 + 1e-12))
        if b.limited:
            acted += 1
            s = (b.tau @ a.tau) / (a.tau @ a.tau)
            np.testing.assert_allclose(b.tau, s * a.tau, atol=1e-14)
            assert np.max(np.abs(b.tau) / limits) == pytest.approx(1.0, rel=1e-12)
            assert abs(b.tau_a @ qdot) < 1e-12 * max(1.0, np.abs(b.tau_a).max())
    assert acted > 50
    with pytest.raises(ValueError, match='torque_limit must be'):
        PassiveController(arm, ConstantField([1.0, -2.0]), 1.5, torque_limit=[1.0, 2.0, 3.0])


_PLAIN_LAW = """
import test_control as t
rng = np.random.default_rng(5)
out = {}
for name, ctrl in t.controllers().items():
    out[name] = [ctrl.evaluate(rng.uniform(-2, 2, ctrl.n), rng.uniform(-2, 2, ctrl.n)).tau.tolist()
                 for _ in range(50)]
"""


def test_the_compiled_law_is_its_plain_python_source():
    """control/kernels.py run by Python (NUMBA_DISABLE_JIT: what a machine without numba runs)."""
    from uncompiled import run_uncompiled

    plain = run_uncompiled(_PLAIN_LAW)
    rng = np.random.default_rng(5)
    for name, ctrl in controllers().items():
        for ref in plain[name]:
            tau = ctrl.evaluate(rng.uniform(-2, 2, ctrl.n), rng.uniform(-2, 2, ctrl.n)).tau
            # the same operations in the same order, compiled or not: equal to rounding
            assert np.abs(tau - ref).max() <= 1e-12 * max(1.0, np.abs(tau).max()), name
