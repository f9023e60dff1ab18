"""The plants: our RK4 and MuJoCo give the same arm; friction takes energy, never gives it."""

from conftest import FIG6_Q0, FIG6_QDOT0, ROOT
import numpy as np
from passive_compensation_ros import RobotModel
from passive_compensation_ros.sim.plants import (
    JointFriction,
    JointStops,
    mujoco_urdf,
    MujocoIntegrator,
)
from passive_compensation_ros.sim.robot import RK4Integrator, simulate
from passive_compensation_ros.studies import reference
import pytest

mujoco = pytest.importorskip('mujoco', reason='the MuJoCo plant needs mujoco (requirements.txt)')

PANDA = 'package://example-robot-data/robots/panda_description/urdf/panda.urdf'
FINGERS = ['panda_finger_joint1', 'panda_finger_joint2']


@pytest.mark.slow
@pytest.mark.parametrize('scenario', ['fig6_lines', 'fig7_potential'])
def test_both_plants_run_the_paper_scenarios_alike(scenario):
    """
    20 s at 1 kHz with the energy mode, the closed loop on each plant: the same trajectory.

    1e-9 rad: MuJoCo's RK4 and ours take the same stages on the same M(q) and bias forces; they
    differ by rounding (measured 1e-13-1e-10 rad), which the law's feedback does not amplify
    over 20 s.
    """
    config = str(ROOT / 'config' / f'{scenario}.yaml')
    m_rk4, (t, q_rk4, v_rk4, _), _, _ = reference.scenario_sampled(config)
    m_mj, (_, q_mj, v_mj, _), _, _ = reference.scenario_sampled(
        config, plant={'plant.type': 'mujoco'})
    assert len(t) == 20001
    assert np.abs(q_mj - q_rk4).max() < 1e-9
    assert np.abs(v_mj - v_rk4).max() < 1e-8
    for key in ('kinetic_drift_before_push', 'total_drift', 'kinetic_drift'):
        if key in m_rk4:
            assert m_mj[key] == pytest.approx(m_rk4[key], rel=1e-3, abs=1e-12), key


def test_mujoco_steps_as_rk4_on_a_panda_with_gravity(rng):
    """One step from random states: MuJoCo's RK4 and ours to 1e-12 (rounding of two codes)."""
    arm = RobotModel.from_urdf(PANDA, 'panda_hand_tcp', locked_joints=FINGERS, gravity=True)
    mj, rk = MujocoIntegrator(arm, 1e-3), RK4Integrator(arm, 1e-3)
    assert mj.mass_matrix_error < 1e-13
    for _ in range(5):
        q, v, tau = (rng.uniform(-1.0, 1.0, arm.n) for _ in range(3))
        (qa, va), (qb, vb) = rk.step(q, v, tau), mj.step(q, v, tau)
        np.testing.assert_allclose(qb, qa, atol=1e-12)
        np.testing.assert_allclose(vb, va, atol=1e-12)


def test_mujoco_pitfalls_are_handled_not_inherited(tmp_path):
    """URDF damping, joint limits and effort limits act in MuJoCo only: off unless asked."""
    arm = RobotModel.two_link()
    text = arm.urdf().replace('<axis xyz="0 0 1"/>',
                              '<axis xyz="0 0 1"/><dynamics damping="3.0" friction="1.0"/>')
    text = text.replace('lower="-10000" upper="10000" effort="50"',
                        'lower="-0.1" upper="0.1" effort="0.01"')
    arm = RobotModel.from_urdf_string(text)
    plain, rk = MujocoIntegrator(arm, 1e-3), RK4Integrator(arm, 1e-3)
    q, v, tau = np.array([0.5, 0.5]), np.array([1.0, -1.0]), np.array([5.0, 5.0])
    np.testing.assert_allclose(plain.step(q, v, tau)[1], rk.step(q, v, tau)[1], atol=1e-12)
    # asked for: MuJoCo's reading of the URDF's damping, friction and limits acts
    urdf = MujocoIntegrator(arm, 1e-3, urdf_dynamics=True)
    assert urdf.m.dof_damping.tolist() == [3.0, 3.0]
    assert urdf.m.dof_frictionloss.tolist() == [1.0, 1.0] and urdf.m.jnt_limited.all()
    assert np.abs(urdf.step(q, v, tau)[1] - rk.step(q, v, tau)[1]).max() > 1e-3
    # a mimic joint is an equality constraint our model does not have: the model refuses it
    mimic = text.replace('<axis xyz="0 0 1"/><dynamics damping="3.0" friction="1.0"/>\n'
                         '    <limit lower="-0.1" upper="0.1" effort="0.01" velocity="1000"/>\n'
                         '  </joint>\n  <link name="link2">',
                         '<axis xyz="0 0 1"/>\n    <limit lower="-0.1" upper="0.1" effort="0.01" '
                         'velocity="1000"/>\n    <mimic joint="joint1"/>\n  </joint>\n'
                         '  <link name="link2">', 1)
    assert mimic != text
    with pytest.raises(ValueError, match="joint 'joint2' mimics 'joint1'"):
        MujocoIntegrator(RobotModel.from_urdf_string(mimic), 1e-3)
    assert '<visual' not in mujoco_urdf(arm.urdf()) and 'fusestatic="false"' in mujoco_urdf(
        arm.urdf())


def test_a_link_without_inertia_is_refused_with_the_reason():
    """A massless link: MuJoCo would take mass from geoms or not compile; never another arm."""
    arm = RobotModel.two_link()
    text = arm.urdf()
    start = text.index('<inertial>', text.index('<link name="link2">'))
    end = text.index('</inertial>', start) + len('</inertial>')
    massless = text[:start] + text[end:]
    with pytest.raises(ValueError, match='MuJoCo|inertia|mass'):
        MujocoIntegrator(RobotModel.from_urdf_string(massless), 1e-3)


@pytest.mark.parametrize('plant', ['rk4', 'mujoco'])
def test_friction_only_takes_energy(plant):
    """
    Free motion under joint damping and Coulomb friction: U_k never rises, and it goes to rest.

    Checked at every sample (1e-12 J of rounding allowed): friction's power -d qdot^2 - f |qdot|
    (smoothed) is <= 0, and nothing else acts.
    """
    arm = RobotModel.two_link()
    friction = JointFriction(2, [0.2], [0.05])
    integrator = (RK4Integrator(arm, 1e-3, 1, friction) if plant == 'rk4'
                  else MujocoIntegrator(arm, 1e-3, friction=friction))
    t, q, v, _ = simulate(arm, None, FIG6_Q0, FIG6_QDOT0, 10.0, 1000.0, integrator=integrator)
    K = np.array([arm.kinetic_energy(a, b) for a, b in zip(q, v)])
    assert np.diff(K).max() < 1e-12
    assert K[-1] < 1e-3 * K[0]


def test_bad_friction_parameters_are_refused_with_their_name():
    with pytest.raises(ValueError, match='plant.joint_damping'):
        JointFriction(2, [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match='plant.joint_friction'):
        JointFriction(2, [], [-1.0])
    assert not JointFriction(2).on and JointFriction(2, [0.1]).d.tolist() == [0.1, 0.1]


@pytest.mark.ros
def test_robot_sim_takes_the_plant_by_one_parameter(tmp_path):
    """
    Fig. 6 for 1 s through the ROS loop on each plant (plant.type): the same joint_states.

    The same 1e-9 rad as offline; effort is the torque the plant applied, the command it got.
    """
    import os

    from passive_compensation_ros.recording import runs
    from passive_compensation_ros.studies import run_scenario

    states = {}
    for plant in ('rk4', 'mujoco'):
        run_scenario.run(str(ROOT / 'config' / 'fig6_lines.yaml'), str(tmp_path / plant),
                         duration=1.0, domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True,
                         figures=False, overrides={'robot_sim': {'plant.type': plant}})
        r = runs.load(str(tmp_path / plant / 'run.mcap'))
        assert r.parameters['robot_sim']['plant.type'] == plant
        t, q, _, effort, _ = r.joint_states()
        np.testing.assert_array_equal(effort[1:], r.commands()[: len(t) - 1])
        states[plant] = q
    assert len(states['rk4']) == 1001
    assert np.abs(states['mujoco'] - states['rk4']).max() < 1e-9


def test_a_box_pushes_the_tip_out_and_its_work_is_the_energy_the_arm_lost():
    """
    The tip swings into a box: pushed out of it, losing what the contact work says.

    No torque is applied: the force on the tip points out of the box, and the arm's energy change
    is the contact work (its power integrated over the 10 kHz substeps).

    1e-2 relative: the measured work misses MuJoCo's own numerical dissipation of a soft contact
    (measured 0.2 % of the 1.27 J exchanged) and only ever that way: the arm never ends with more
    energy than the account gives it.
    """
    from passive_compensation_ros.sim.plants import Environment

    arm = RobotModel.two_link()
    env = Environment([0.0, 1.25, 0.0], [2.0, 0.05, 0.5], [0.02], [1.0], [0.5])
    mj = MujocoIntegrator(arm, 1e-3, 10, environment=env)
    q, v = np.array([0.0, 0.5]), np.array([1.0, 0.0])
    E0, forces = arm.kinetic_energy(q, v), []
    for _ in range(3000):
        q, v = mj.step(q, v, np.zeros(2))
        if mj.contacts:
            forces.append(mj.contact_force.copy())
    E = arm.kinetic_energy(q, v)
    assert forces and all(f[1] < 0 for f in forces)  # the box is above: it pushes the tip down
    assert E < 0.05 * E0  # a damped wall: most of the energy is gone
    assert abs(E - E0 - mj.contact_work) < 1e-2 * E0 and E <= E0 + mj.contact_work + 1e-12


def test_an_environment_is_refused_where_it_cannot_act():
    from passive_compensation_ros.params import build

    with pytest.raises(ValueError, match='need plant.type: mujoco'):
        build.plant({'environment.box_center': [0, 1, 0], 'environment.box_size': [1, 1, 1]},
                    RobotModel.two_link())
    with pytest.raises(ValueError, match='3 numbers per box'):
        build.plant({'plant.type': 'mujoco', 'environment.box_center': [0, 1],
                     'environment.box_size': [1, 1]}, RobotModel.two_link())


def _panda_into_joint4(integrator, arm, q0, seconds=3.0):
    """Hold gravity and push joint 4 down into its lower limit (-3.0718 rad) with 20 N m."""
    q, v, work, deepest = q0.copy(), np.zeros(arm.n), 0.0, 0.0
    for _ in range(int(seconds * 1000)):
        tau = arm.gravity_torque(q)
        tau[3] -= 20.0
        qn, v = integrator.step(q, v, tau)
        work += float(tau @ (qn - q))  # exact: tau is held over the step
        q = qn
        deepest = max(deepest, float(arm.lower_limits[3] - q[3]))
    return q, v, work, deepest


def test_the_rk4_plants_joint_stops_hold_the_panda_and_say_what_they_did():
    """
    plant.joint_limits: a stiff one-sided spring-damper at the URDF's limits (sim/plants.py).

    Joint 4 driven into its stop at speed (20 N m beyond gravity for 3 s; the inertial coupling
    takes another joint into its own): no joint goes more than 1.1e-2 rad past a limit (measured,
    at an impact; joint 4 3.7e-3), and the arm's energy balance closes with the stops' reported
    work (U_k + V - E0 = actuator work + stop work, 1e-6 J: the RK4's own error is ~5e-9 J here).
    """
    arm = RobotModel.from_urdf(PANDA, locked_joints=FINGERS, gravity=True)
    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    stops = JointStops(arm, 1e-3, q0)
    q, v, work, deepest = _panda_into_joint4(RK4Integrator(arm, 1e-3, 1, None, stops), arm, q0)
    assert deepest <= stops.deepest < 0.02
    energy = arm.kinetic_energy(q, v) + arm.gravity_potential(q)
    e0 = arm.gravity_potential(q0)
    assert energy - e0 == pytest.approx(work + stops.work, abs=1e-6)
    assert stops.work < -1.0  # it took the impact's energy (measured -17.4 J), gave none
    assert not JointStops(RobotModel.two_link(), 1e-3, [0.0, 0.0]).on  # the built-in arm: none


def test_mujocos_limited_joints_hold_the_panda_within_their_soft_depth():
    """plant.joint_limits on MuJoCo: its limited joints (soft constraint; 5.2 cm at the impact)."""
    arm = RobotModel.from_urdf(PANDA, locked_joints=FINGERS, gravity=True)
    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    mj = MujocoIntegrator(arm, 1e-3, 1, joint_limits=True)
    _, _, _, deepest = _panda_into_joint4(mj, arm, q0)
    assert 0.0 < deepest < 0.1
    free = MujocoIntegrator(arm, 1e-3, 1, joint_limits=False)
    _, _, _, through = _panda_into_joint4(free, arm, q0, seconds=1.5)
    assert through > 0.5  # without the limits the joint goes on through the stop
