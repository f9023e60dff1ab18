"""The PVFC baseline (control.pvfc): Li-Horowitz's properties, then sampling."""

from conftest import FIG6_Q0, FIG6_QDOT0, FIG7_Q0, FIG7_QDOT0
import numpy as np
from passive_compensation_ros import ConstantField, PotentialField, RobotModel, simulate
from passive_compensation_ros.control.pvfc import max_field_energy, PVFController, SampledPVFC
import pytest
from scipy.integrate import solve_ivp


def laws():
    arm = RobotModel.two_link()
    return {
        'constant': PVFController(arm, ConstantField([1.0, -2.0]), 2.0, 1.0, 0.1),
        'potential': PVFController(
            arm, PotentialField.task_space_quadratic(arm, [0.0, 1.0], 1.0), 15.0, 1.0, 0.1
        ),
    }


@pytest.mark.parametrize('kind', ['constant', 'potential'])
def test_pvfc_torque_is_workless_in_the_augmented_space(kind, rng):
    """qdot_bar' tau_bar = 0 (both matrices skew) at 1000 random states, to rounding."""
    law = laws()[kind]
    for _ in range(1000):
        q, qdot, qdot_r = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-5, 5)
        t = law.evaluate(q, qdot, qdot_r)
        scale = (np.abs(t.tau).max() + abs(t.tau_r)) * (np.abs(qdot).max() + abs(qdot_r))
        assert abs(t.power) <= 1e-13 * max(scale, 1.0)
        assert t.power == pytest.approx(t.tau @ qdot + t.tau_r * qdot_r, abs=1e-13 * scale)


def _continuous(law, q0, qdot0, duration=20.0):
    x0 = np.concatenate([q0, [0.0], qdot0, [0.0]])
    sol = solve_ivp(
        lambda t, x: law.augmented_rhs(x), (0, duration), x0, method='DOP853', rtol=1e-10,
        atol=1e-12, dense_output=True,
    )
    return [law.evaluate(x[:2], x[3:5], x[5]) for x in sol.sol(np.linspace(0, duration, 401)).T]


def test_pvfc_conserves_K_bar_and_turns_the_velocity_onto_beta_V_bar():
    """
    Continuous loop (DOP853, rtol 1e-10): K_bar constant, qdot_bar -> beta V_bar.

    The Fig. 6 start, flywheel at rest. K_bar drifts by what the integrator allows (9.2e-11
    measured; 1e-9 allows for another platform's rounding); the velocity error relative to
    beta V_bar falls from ~0.7 to below 1e-6 in 20 s (gamma = 1).
    """
    out = _continuous(laws()['constant'], FIG6_Q0, FIG6_QDOT0)
    K = np.array([t.augmented for t in out])
    assert np.ptp(K) / K[0] < 1e-9
    err = np.array([t.beta_error for t in out])
    assert err[0] > 0.5 and err[-1] < 1e-6
    # Energy goes between the robot and the flywheel: the robot's own is not kept.
    kinetic = np.array([t.kinetic for t in out])
    assert np.ptp(kinetic) / kinetic[0] > 0.5


def _sampled(law, q0, qdot0, rate, update, duration=5.0):
    class Recorded:

        def __init__(self, s):
            self.s, self.out = s, []

        def command(self, t, q, qdot, applied):
            o = self.s.command(t, q, qdot, applied)
            self.out.append((o.augmented, self.s.deficit))
            return o

    rec = Recorded(SampledPVFC(law, 0.0, update, period=1.0 / rate))
    simulate(law.model, rec, q0, qdot0, duration, rate)
    K, deficit = np.array(rec.out).T
    return K, deficit


@pytest.mark.parametrize('kind', ['constant', 'potential'])
def test_sampled_flywheel_exchange_keeps_K_bar_exact_under_zero_order_hold(kind):
    """
    K_bar exact under hold with the exchange update; drifting with the flywheel's own torque.

    1 kHz, 5 s, flywheel at rest. Measured: 'exchange' 3.6e-12 (Fig. 6, over 20 s), 'torque'
    1.8e-3 (as a simulation of the augmented system gives: the hold's error). The bound 1e-9 is
    the RK4 plant's energy error at 1 kHz with room; the 'torque' update must be far above it.
    """
    law = laws()[kind]
    q0, qdot0 = (FIG6_Q0, FIG6_QDOT0) if kind == 'constant' else (FIG7_Q0, FIG7_QDOT0)
    K, deficit = _sampled(law, q0, qdot0, 1000.0, 'exchange')
    assert np.ptp(K) / K[0] < 1e-9
    # What the damping's prediction of the interval's work misses (third order in h: 8e-12 J
    # measured on the potential) is owed for a sample, then repaid.
    assert deficit.max() < 1e-9
    if kind == 'constant':
        K_torque, _ = _sampled(law, q0, qdot0, 1000.0, 'torque')
        assert np.ptp(K_torque) / K_torque[0] > 1e-5


def test_a_flywheel_at_rest_is_not_left_owing_energy_at_100_hz():
    """
    At rest, the flywheel cannot pay an interval that gives the robot energy; the damping does.

    Without it (measured before it was added) the flywheel stayed at zero for 1.35 s at 100 Hz and
    K_bar rose by 7.5e-3 of its start. With it: 1.3e-8 over 20 s; 1e-7 over 5 s leaves room.
    """
    K, deficit = _sampled(laws()['constant'], FIG6_Q0, FIG6_QDOT0, 100.0, 'exchange')
    assert np.ptp(K) / K[0] < 1e-7
    assert deficit.max() < 1e-9


def test_E_bar_at_or_below_the_field_energy_is_refused_with_the_number():
    arm = RobotModel.two_link()
    w = ConstantField([1.0, -2.0])
    top = max_field_energy(arm, w)
    # max 1/2 w' M(q) w = 4/3 J for this arm and w (straight arm, q2 = 0; on the grid).
    assert top == pytest.approx(4.0 / 3.0, rel=1e-12)
    for bad in (top, 1.0):
        with pytest.raises(ValueError, match=r'must exceed max 1/2 V.M\(q\)V = 1\.33333 J'):
            PVFController(arm, w, bad)
    for name, value in (('gamma', 0.0), ('flywheel_inertia', -1.0)):
        with pytest.raises(ValueError, match=name):
            PVFController(arm, w, 2.0, **{name: value})
    with pytest.raises(ValueError, match='flywheel_update'):
        SampledPVFC(PVFController(arm, w, 2.0), update='euler')


def test_the_potential_fast_path_is_the_jacobian_form():
    """
    w_bar and d(1/2 V'MV)/dq from two Hessian-vector products equal the dV/dq forms.

    M dV/dt + C V and (dV/dq)' M V + C(q, V)' V with dV/dq from PotentialField.jacobian (RNEA
    derivatives and a solve), at 200 random states on the two-link and a planar 4-link arm; 1e-12
    relative is rounding of O(1) terms (1e-14 measured).
    """
    rng = np.random.default_rng(3)
    for arm in (RobotModel.two_link(), RobotModel.planar([1.0, 0.8, 0.6, 0.4], [1.0] * 4)):
        n = arm.n
        f = (
            PotentialField.task_space_quadratic(arm, [0.0, 1.0], 1.0)
            if n == 2
            else PotentialField.joint_space_quadratic(arm, np.full(n, 0.3), 1.0)
        )
        law = PVFController(arm, f, 1e6, check_E_bar=False)
        for _ in range(200):
            q, v = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
            V, w_bar, grad = law._field_terms(q, v)
            M, dV = arm.mass_matrix(q), -f.jacobian(arm, q)  # V = -w on a potential
            assert np.allclose(V, -f.w(arm, q), rtol=1e-12, atol=1e-12)
            ref = M @ dV @ v + arm.coriolis_matrix(q, v) @ V
            assert np.allclose(w_bar, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
            ref = dV.T @ M @ V + arm.coriolis_matrix(q, V).T @ V
            assert np.allclose(grad, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_pvfc_on_a_potential_goes_downhill_and_slows_towards_the_minimum():
    """
    Fig. 7's potential and start under PVFC (V = -g^-1 dU, no -dU): the tip creeps to the target.

    E_bar = 15 J (above 13.8 J on the joint grid) against 0.05 J in the arm: beta = 0.058, and the
    arm gives its energy to the flywheel. Measured through the ROS loop at 1 kHz: distance 1.50 m
    -> 0.30 m at 10 s, robot kinetic energy 0.050 J -> 3e-4 J. Bounds with room: < 0.4 m, < 1e-3 J.
    """
    arm = RobotModel.two_link()
    law = laws()['potential']
    rec = SampledPVFC(law, 0.0, 'exchange', period=1e-2)
    t, Q, V, _ = simulate(arm, rec, FIG7_Q0, FIG7_QDOT0, 10.0, 100.0)
    dist = [np.linalg.norm(arm.tip_position(q)[:2] - [0.0, 1.0]) for q in Q]
    assert dist[0] == pytest.approx(1.5033, abs=1e-4) and dist[-1] < 0.4
    assert np.all(np.diff(dist[100:]) < 0)  # after the first second: always closer
    assert arm.kinetic_energy(Q[-1], V[-1]) < 1e-3
