"""The joint-limit barrier (control/barrier.py): a conservative U_b that keeps joints off stops."""

import os

from conftest import ROOT
import numpy as np
from passive_compensation_ros import RobotModel
from passive_compensation_ros.control.barrier import JointBarrier
from passive_compensation_ros.model.robot import resolve_urdf
from passive_compensation_ros.params import build, scenario
from passive_compensation_ros.recording import runs
from passive_compensation_ros.studies import reference
import pytest
from test_model import limited_two_link

LIMIT = str(ROOT / 'config' / 'panda_joint_limit.yaml')
PANDA_JOINT4_UPPER = -0.0698  # panda.urdf


def panda_limit_scenario(**controller):
    """panda_joint_limit.yaml with passive_controller values replaced (skips without the URDF)."""
    try:
        resolve_urdf('package://example-robot-data/robots/panda_description/urdf/panda.urdf')
    except FileNotFoundError:
        pytest.skip('example-robot-data is not installed (requirements.txt pins it)')
    cfg = scenario.load(LIMIT)
    cfg['passive_controller'].update(controller)
    return cfg


def test_the_barrier_is_c2_where_it_begins_and_has_stiffness_k_at_the_limit(tmp_path):
    arm = RobotModel.from_urdf(limited_two_link(tmp_path))  # joints in [-2.5, 2.5]
    b = JointBarrier(arm, margin=0.2, stiffness=50.0)
    assert b.value(np.array([2.3, -2.3])) == 0.0 and b.gradient(np.array([2.29, 0.0])) is None
    assert b.height == pytest.approx(50.0 * 0.04 / 6.0, rel=1e-15)  # k m^2 / 6 at a limit
    assert b.value(np.array([2.5, 0.0])) == pytest.approx(b.height, rel=1e-12)

    def d2(x, h=1e-4):  # d^2 U_b / dq1^2, central differences (error ~ h^2 U'''' = 0 for a cubic)
        return (b.value(np.array([x + h, 0])) - 2 * b.value(np.array([x, 0]))
                + b.value(np.array([x - h, 0]))) / (h * h)

    # U_b, its force and its stiffness start from 0 (C^2); k at the limit. Tolerances: the
    # second difference's rounding, 1e-16 U / h^2 ~ 1e-8 for U ~ 1e-1.
    assert d2(2.3 + 1e-4) == pytest.approx(50.0 / 0.2 * 1e-4, abs=1e-6)
    assert d2(2.5) == pytest.approx(50.0, rel=1e-6)
    for q in ([2.45, -2.42], [2.6, 0.1], [-2.38, 2.31]):
        q = np.array(q)
        fd = [(b.value(q + 1e-6 * e) - b.value(q - 1e-6 * e)) / 2e-6 for e in np.eye(2)]
        np.testing.assert_allclose(b.gradient(q), fd, atol=1e-7)  # h^2 U''' / 6 ~ 1e-10
    # pushes back inside from either side: -dU_b points away from each limit
    g = b.gradient(np.array([2.45, -2.45]))
    assert g[0] > 0.0 and g[1] < 0.0


@pytest.mark.parametrize('margin, stiffness, why', [
    (0.0, 10.0, 'limits.margin must be a finite number > 0'),
    (2.6, 10.0, 'limits.margin must be <= 1'),
    (0.3, float('nan'), 'limits.stiffness must be a finite number > 0'),
])
def test_bad_barriers_are_refused_with_the_reason(tmp_path, margin, stiffness, why):
    with pytest.raises(ValueError, match=why):
        JointBarrier(RobotModel.from_urdf(limited_two_link(tmp_path)), margin, stiffness)


def test_a_barrier_needs_limits_and_room_for_its_margins(tmp_path):
    with pytest.raises(ValueError, match='the model has no joint position limits'):
        JointBarrier(RobotModel.two_link(), 0.1, 10.0)
    narrow = RobotModel.from_urdf(limited_two_link(tmp_path, -0.2, 0.2))
    with pytest.raises(ValueError, match='less than half the range of joint1'):
        JointBarrier(narrow, 0.25, 10.0)


def test_the_limit_hold_pushes_back_inside_and_never_further(tmp_path):
    """Past a limit: G(q) - dU_b(q) within the torque limit; without a barrier G(q) alone."""
    urdf = str(limited_two_link(tmp_path))
    p = {'model.urdf': urdf, 'limits.margin': 0.3, 'limits.stiffness': 100.0}
    ctrl = build.controller(p)
    q = np.array([2.9, -2.6])  # 0.4 and 0.1 rad past the upper and the lower stop
    held = ctrl.limit_hold(q)
    assert held[0] < 0.0 and held[1] > 0.0  # inwards on both (this arm: G = 0)
    np.testing.assert_allclose(held, -ctrl.barrier.gradient(q) / max(
        1.0, np.abs(ctrl.barrier.gradient(q) / ctrl.torque_limits).max()), rtol=1e-15)
    plain = build.controller({'model.urdf': urdf})
    np.testing.assert_array_equal(plain.limit_hold(q), plain.model.gravity_torque(q))


def test_the_barrier_is_a_part_of_u_the_law_exchanges(tmp_path):
    """Eq. 14 with U + U_b: tau = tau_a - dU - dU_b, <tau | qdot> = -dU_b . qdot, Phi has U_b."""
    urdf = str(limited_two_link(tmp_path))
    ctrl = build.controller({'model.urdf': urdf, 'limits.margin': 0.3, 'field.w': [1.0, -2.0]})
    q, v = np.array([2.4, 0.3]), np.array([0.7, -0.2])
    t = ctrl.evaluate(q, v)
    assert abs(float(t.tau_a @ v)) < 1e-12  # tau_a still workless (eq. 12)
    np.testing.assert_allclose(t.dU, ctrl.barrier.gradient(q), rtol=1e-15)
    assert float(t.tau @ v) == pytest.approx(-float(ctrl.barrier.gradient(q) @ v), rel=1e-12)
    assert ctrl.storage(q) == ctrl.barrier.value(q) > 0.0
    assert ctrl.energies(q, v).total == pytest.approx(0.5 * v @ ctrl.model.mass_matrix(q) @ v
                                                      + ctrl.barrier.value(q), rel=1e-14)


@pytest.mark.slow
def test_no_joint_reaches_a_limit_whose_barrier_holds_more_than_the_arm_can_spend():
    """
    The passive guarantee (control/barrier.py): U_k + U + U_b is kept, so U_b never exceeds E.

    panda_joint_limit.yaml without damping: U(q0) - U(limit) = 3.32 J < H_4 = 3.75 J, so joint 4
    turns back before its limit (measured 0.048 rad short); U_k + U + U_b kept to 2e-6 relative
    (the energy mode's residual over 6 s at 1 kHz, measured 4.1e-7). Without the barrier the same
    field drives joint 4 onto the plant's stop (RK4 stops: at most 0.02 rad in, measured 1.3e-3).
    """
    m, (t, Q, V, tau), arm, law = reference.scenario_sampled(
        panda_limit_scenario(**{'damping.gain': 0.0}))
    assert Q[:, 3].max() < PANDA_JOINT4_UPPER - 0.03
    assert m['total_energy_drift'] < 2e-6
    assert m['limit_clearance_min'] > 0.03  # no joint near a limit (measured: joint 5, 0.045)
    m0, (_, Q0, _, _), _, _ = reference.scenario_sampled(
        panda_limit_scenario(**{'damping.gain': 0.0, 'limits.margin': 0.0}))
    assert Q0[:, 3].max() > PANDA_JOINT4_UPPER - 1e-3  # at the stop
    assert -0.02 < m0['limit_clearance_min'] < 1e-3


@pytest.mark.slow
def test_through_the_ros_loop_the_barrier_keeps_the_panda_off_its_joint_4_stop(tmp_path):
    """
    run_scenario panda_joint_limit.yaml (lockstep nodes, 3 s): every state answered, none refused.

    Joint 4 comes to rest inside the barrier's margin, short of its limit; U_k + U (U_b included)
    never rises from one sample to the next by more than 1e-9 J (measured 3.6e-12: the damping
    takes the rest); the energy topic's barrier field is U_b of the recorded states; and the run
    is the offline loop's to 1e-12 rad (as the damped UR5's, test_damping).
    """
    from passive_compensation_ros.studies import run_scenario

    cfg = panda_limit_scenario()
    m = run_scenario.run(LIMIT, str(tmp_path), duration=3.0, quiet=True, figures=False,
                         domain_id=int(os.environ['ROS_DOMAIN_ID']))
    assert m['lockstep_timeouts'] == 0 and m['samples'] == 3001
    r = runs.load(str(tmp_path / 'run.mcap'))
    t, q, _, _, _ = r.joint_states()
    assert q[:, 3].max() < PANDA_JOINT4_UPPER and m['limit_clearance_min'] > 0.0
    assert m['max_total_rise_j'] < 1e-9
    e = r.energy()
    ctrl = r.controller()
    np.testing.assert_allclose(e['barrier'], [ctrl.barrier.value(x) for x in q], rtol=1e-12)
    assert e['barrier'].max() > 0.01  # it held joint 4 (measured 0.06 J)
    _, (_, Q, _, _), _, _ = reference.scenario_sampled(cfg, duration=3.0)
    np.testing.assert_allclose(q, Q, atol=1e-12)
