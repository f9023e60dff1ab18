"""Passive DS (control/passive_ds.py, nodes/passive_ds_controller.py): the third controller."""

import os

from conftest import ROOT
import numpy as np
from passive_compensation_ros.control.passive_ds import SampledPassiveDS
from passive_compensation_ros.params import build, scenario
from passive_compensation_ros.recording import runs
from passive_compensation_ros.studies import reference
import pytest

CIRCLE = str(ROOT / 'config' / 'two_link_circle.yaml')


def circle_ds(**ds):
    """Return (PassiveDS, settings) of two_link_circle.yaml's passive DS, ``ds`` replaced."""
    cfg = scenario.load(CIRCLE)
    p = {k: v for k, v in cfg['passive_controller'].items() if k.startswith(('field.', 'curve.'))}
    return build.passive_ds({**p, **cfg['passive_ds_controller'], **ds})


def test_d_has_its_first_eigenvector_along_f():
    """F = -D (xdot - f): zero on f; across f, -lambda_2 xdot + lambda_1 f (J square here)."""
    law, _ = circle_ds(**{'ds.lambda1': 30.0, 'ds.lambda2': 7.0})
    q = np.array([0.3, 1.9])
    k0 = law.kinematics(q, np.zeros(2))
    Jinv = np.linalg.inv(k0.J)
    f = k0.f
    on = Jinv @ f  # the joint velocity whose tip velocity is f(x)
    tau, _, _ = law.torque(on, law.kinematics(q, on))
    np.testing.assert_allclose(tau, 0.0, atol=1e-12)  # rounding of J^-1 and of the products
    across = Jinv @ np.array([-f[1], f[0]])  # xdot perpendicular to f, |xdot| = |f|
    tau, tau_d, _ = law.torque(across, law.kinematics(q, across))
    F = np.linalg.solve(k0.J.T, tau)
    np.testing.assert_allclose(F, -7.0 * np.array([-f[1], f[0]]) + 30.0 * f, atol=1e-12)
    np.testing.assert_allclose(np.linalg.solve(k0.J.T, tau_d), -7.0 * np.array([-f[1], f[0]]),
                               atol=1e-12)


@pytest.mark.parametrize('rate', [100.0, 1000.0])
def test_its_storage_never_rises_whatever_the_sampling(rate):
    """
    W = U_k + lambda_1 V_c + s is non-increasing (no external work): the tank pays everything held.

    two_link_circle.yaml under passive DS, 20 s, the plant's RK4 at 10 kHz (10 substeps at 100 Hz;
    at 100 Hz in one step its own energy error, 1e-6 J, would hide the account): W rises by at most
    1e-10 J per interval (RK4's error at 10 kHz; measured 6e-12), at 100 Hz as at 1 kHz. At 1 kHz
    the tip goes round the circle at ds.speed (within 2 % after 10 s); at 100 Hz lambda = 100
    N s/m over-corrects within a sample (h lambda / m ~ 3) and the tip's speed chatters (0.56 to
    1.6 m/s), its kinetic energy bounded by W(0) = U_k(0) + s(0): passive, not tracking.
    """
    plant = {'substeps': int(10_000 / rate)}
    (t, Q, V, tau), ds, tanks = reference.scenario_passive_ds(CIRCLE, rate, duration=20.0,
                                                              plant=plant)
    arm = ds.law.model
    K = np.array([arm.kinetic_energy(a, b) for a, b in zip(Q, V)])
    W = K[:-1] + tanks  # tanks[k]: after the interval that ended at sample k
    assert np.diff(W).max() < 1e-10
    late = t >= 10.0
    speed = [np.linalg.norm(arm.tip_jacobian(a)[:2] @ b) for a, b in zip(Q[late], V[late])]
    if rate == 1000.0:
        assert np.allclose(speed, 0.57, rtol=0.02)
    assert K.max() <= W[0] + 1e-10
    assert ds.deficit == 0.0 and tanks.min() > 0.5


def test_an_empty_tank_pays_nothing():
    """From rest with an empty tank a curve's f (all non-conservative) gets beta = 0: no motion."""
    law, settings = circle_ds(**{'ds.tank_initial': 0.0})
    ds = SampledPassiveDS(law, **settings)
    q, v = np.array([0.3, 1.9]), np.zeros(2)
    for k in range(5):
        out = ds.command(k * 1e-3, q, v)
        assert out.beta == 0.0
        np.testing.assert_array_equal(out.tau, np.zeros(2))
    full = SampledPassiveDS(law, **dict(settings, tank_initial=1.0))
    out = full.command(0.0, q, v)
    assert out.beta == 1.0 and np.abs(out.tau).max() > 1.0  # a tank pays to start
    full.configure(tank_max=0.25)  # live: what the tank no longer holds is let go, and said
    assert full.tank == 0.25 and full.discarded == 0.75


@pytest.mark.parametrize('change, why', [
    ({'field.type': 'constant'}, 'passive DS needs a task-space field'),
    ({'field.type': 'potential', 'potential.space': 'joint'}, "potential.space 'joint'"),
    ({'ds.tank_initial': 5.0}, r'ds.tank_initial must lie in \[ds.tank_min, ds.tank_max\]'),
    ({'ds.tank_min': 3.0}, 'the tank needs 0 <= ds.tank_min < ds.tank_max'),
])
def test_what_it_cannot_run_is_refused_with_the_reason(change, why):
    with pytest.raises(ValueError, match=why):
        law, settings = circle_ds(**change)
        SampledPassiveDS(law, **settings)


@pytest.mark.slow
def test_through_the_ros_loop_it_is_the_offline_loop(tmp_path):
    """
    run_scenario --controller passive_ds_controller (lockstep, 1 s) is the offline loop to 1e-12.

    And the energy topic explains itself: its storage W never rises (1e-12 J), the tank it
    publishes is the offline tank to rounding.
    """
    from passive_compensation_ros.studies import run_scenario

    m = run_scenario.run(CIRCLE, str(tmp_path), duration=1.0, quiet=True, figures=False,
                         domain_id=int(os.environ['ROS_DOMAIN_ID']),
                         controller='passive_ds_controller')
    assert m['lockstep_timeouts'] == 0 and m['storage_rise_max_j'] < 1e-12
    r = runs.load(str(tmp_path / 'run.mcap'))
    assert r.controller_node == 'passive_ds_controller'
    _, q, _, _, _ = r.joint_states()
    (_, Q, _, _), _, tanks = reference.scenario_passive_ds(CIRCLE, duration=1.0)
    # CDR carries doubles exactly; the lockstep loop is the offline one (test_robot_sim) but for
    # the order of floating-point sums in Pinocchio's calls
    np.testing.assert_allclose(q, Q, atol=1e-12)
    np.testing.assert_allclose(r.energy()['tank'][:-1], tanks, atol=1e-12)


def test_the_node_refuses_a_joint_field_in_one_line_and_a_bad_tank_live():
    from passive_compensation_ros.nodes.parameters import ConfigError
    from passive_compensation_ros.nodes.passive_ds_controller import PassiveDSControllerNode
    from rclpy.parameter import Parameter
    from rosutil import ros_context

    with ros_context() as (ctx, ex, nodes):
        with pytest.raises(ConfigError, match='passive DS needs a task-space field'):
            PassiveDSControllerNode(context=ctx)  # the default field: constant
        cfg = scenario.load(CIRCLE)
        over = [Parameter(k, value=v) for k, v in cfg['passive_controller'].items()
                if k.startswith(('field.', 'curve.'))]
        node = PassiveDSControllerNode(context=ctx, parameter_overrides=over)
        nodes.append(node)
        (r,) = node.set_parameters([Parameter('ds.tank_min', value=5.0)])
        assert not r.successful and 'ds.tank_min < ds.tank_max' in r.reason
        (r,) = node.set_parameters([Parameter('ds.lambda1', value=40.0)])
        assert r.successful and node.sampled.law.lambda1 == 40.0
