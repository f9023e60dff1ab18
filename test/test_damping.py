"""Damping after the law (control/damping.py): the arm settles at the target, never gaining."""

import os

from conftest import ROOT
import numpy as np
from passive_compensation_ros import RobotModel
from passive_compensation_ros.control.damping import Damping, within_limits
from passive_compensation_ros.model.robot import resolve_urdf
from passive_compensation_ros.recording import runs
from passive_compensation_ros.studies import reference
import pytest

SETTLE = str(ROOT / 'config' / 'ur5_settle.yaml')


def ur5():
    try:
        path = resolve_urdf('package://example-robot-data/robots/ur_description/urdf/'
                            'ur5_robot.urdf')
    except FileNotFoundError:
        pytest.skip('example-robot-data is not installed (requirements.txt pins it)')
    return RobotModel.from_urdf(path, gravity=True)


def test_the_damping_takes_energy_and_never_gives_it(rng):
    """<tau_d | qdot> = -2 d U_k (joint), -d |J qdot|^2 (task); task damping spares self-motion."""
    arm = ur5()
    for _ in range(50):
        q, v = rng.uniform(-2.0, 2.0, 6), rng.uniform(-1.0, 1.0, 6)
        gv = arm.mass_matrix(q) @ v
        joint = Damping(0.7, 'joint').torque(arm, q, v, gv)
        task = Damping(0.7, 'task').torque(arm, q, v, gv)
        J = arm.tip_jacobian(q)
        assert joint @ v == pytest.approx(-0.7 * v @ gv, rel=1e-12)
        assert task @ v == pytest.approx(-0.7 * np.sum((J @ v) ** 2), rel=1e-12)
        null = np.linalg.svd(J)[2][-1]  # a velocity the tip does not see (6 joints, 3 task)
        # |tau_d| of a unit self-motion: J null ~ 1e-16, so 1e-12 N m is rounding, not damping
        assert np.abs(Damping(0.7, 'task').torque(arm, q, null, gv)).max() < 1e-12
    assert Damping(0.0).torque(arm, q, v, gv) is None  # gain 0: the paper's law


def test_the_damping_is_scaled_as_a_whole_within_the_torque_limits():
    tau, tau_d, limits = np.array([9.0, -1.0]), np.array([-4.0, 3.0]), [10.0, 10.0]
    np.testing.assert_array_equal(within_limits(tau, tau_d, limits), tau_d)  # fits: all of it
    tau = np.array([9.0, 9.5])
    out = within_limits(tau, np.array([-4.0, 2.0]), limits)  # joint 2 has room for 0.5 of 2
    np.testing.assert_allclose(out, [-1.0, 0.5], rtol=1e-15)  # the same direction, scaled
    over = within_limits(np.array([12.0, 0.0]), np.array([1.0, -1.0]), limits)
    np.testing.assert_array_equal(over, [0.0, -0.0])  # never adds to an excess


@pytest.mark.parametrize('kwargs, why', [
    ({'gain': -0.1}, 'damping.gain must be a finite number >= 0'),
    ({'gain': float('nan')}, 'damping.gain must be a finite number >= 0'),
    ({'space': 'cartesian'}, "damping.space must be 'joint' or 'task'"),
])
def test_bad_damping_settings_are_refused_with_their_name(kwargs, why):
    d = Damping(1.0)
    with pytest.raises(ValueError, match=why):
        d.configure(**kwargs)
    assert (d.gain, d.space) == (1.0, 'joint')  # nothing changed


@pytest.mark.slow
def test_the_ur5_settles_at_its_target_and_never_gains_energy():
    """
    ur5_settle.yaml offline (the energy mode, 1 kHz, 12 s): at rest on the target by 10 s.

    U_k + U never rises from one sample to the next by more than 1e-10 J (measured 2.0e-12 J: the
    energy mode's own residual, 1e-11 of the 0.24 J at start); the damping's accounted work is the
    energy that left (E0 - E_end) to that residual times the samples.
    """
    ur5()
    m, (t, Q, V, tau), arm, law = reference.scenario_sampled(SETTLE)
    assert m['settled_s'] < 10.0  # measured 6.6 s
    assert m['target_distance_final_m'] < 1e-3 and m['max_total_rise_j'] < 1e-10
    e = [law.controller.energies(q, v).total for q, v in zip(Q[[0, -1]], V[[0, -1]])]
    assert m['damped_j'] == pytest.approx(e[0] - e[1], abs=1e-8)
    # the paper's law alone keeps U_k + U: the same start swings through the target
    plain = reference.scenario_sampled(str(ROOT / 'config' / 'ur5_target.yaml'), duration=12.0)[0]
    assert plain['total_energy_drift'] < 1e-6 and 'settled_s' not in plain


@pytest.mark.slow
def test_through_the_ros_loop_the_damped_run_is_the_offline_one(tmp_path):
    """run_scenario (lockstep nodes, 1 s) equals the offline loop to rounding, damping and all."""
    from passive_compensation_ros.studies import run_scenario

    ur5()
    run_scenario.run(SETTLE, str(tmp_path), duration=1.0,
                     domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False)
    r = runs.load(str(tmp_path / 'run.mcap'))
    t, q, _, _, _ = r.joint_states()
    _, (t0, Q, _, _), _, law = reference.scenario_sampled(SETTLE, duration=1.0)
    # CDR carries doubles exactly; the lockstep loop is the offline one (test_robot_sim) but for
    # the order of floating-point sums in Pinocchio's calls: 1e-12 rad
    np.testing.assert_allclose(q, Q, atol=1e-12)
    e = r.energy()
    assert np.all(e['damping_power'] <= 0.0)
    # the offline loop makes no command at its last state; the node answers that one too
    assert e['damped'][-2] == pytest.approx(law.damped, rel=1e-9) and law.damped > 0.1
