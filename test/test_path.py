"""Your own path (fields/path.py, curve.shape path): a spline through waypoints, live on ~/path."""

import math

from conftest import ROOT
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
from passive_compensation_ros import RobotModel, TaskCurveField
from passive_compensation_ros.fields.path import END_FRACTION, PathSpline
from passive_compensation_ros.model.resources import resolve_urdf
from passive_compensation_ros.nodes.passive_controller import ENERGY_FIELDS, PassiveControllerNode
from passive_compensation_ros.nodes.robot_sim import RobotSim
from passive_compensation_ros.studies import reference
import pytest
from rosutil import add, Collector, ros_context, scenario_parameters, spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

F = {name: i for i, name in enumerate(ENERGY_FIELDS)}


def peanut(n=10, centre=(0.0, 1.2), r=0.4):
    th = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    rho = r * (1.0 + 0.2 * np.cos(2 * th))
    return np.column_stack([centre[0] + rho * np.cos(th), centre[1] + rho * np.sin(th),
                            np.zeros(n)])


def test_the_spline_passes_through_every_waypoint_and_closes_smoothly():
    P = peanut()
    s = PathSpline(P, closed=True)
    knots = s.spline.x
    np.testing.assert_allclose(s.spline(knots[:-1]), P, atol=1e-12)  # through each waypoint
    for d in range(3):  # C^2 at the seam: the periodic spline's value and two derivatives agree
        a, b = s.spline(0.0, d), s.spline(s.length, d)
        np.testing.assert_allclose(a, b, atol=1e-9 * max(1.0, np.abs(a).max()))
    # the closest point of a point off the path: the distance is the perpendicular's
    x = P[0] + np.array([0.03, 0.0, 0.0])
    sx = s.closest(x)
    c, c1, _ = s.jet(sx)
    assert abs(np.dot(x - c, c1)) < 1e-12 and s.distance(x) == pytest.approx(0.03, abs=2e-3)


def test_an_open_path_flows_to_its_end_and_stops_there():
    two = RobotModel.two_link()
    f = TaskCurveField(two, 'path', [0.0, 0.0], points=[-0.5, 1.0, 0.0, 1.4, 0.5, 1.0],
                       closed=False, dimension=2, gain=3.0)
    end = np.array([0.5, 1.0])
    assert np.all(f.task_direction(end) == 0.0)  # v = 0 at the end: w = 0, footnote 1
    assert np.linalg.norm(f.task_direction([0.0, 1.4])) == pytest.approx(1.0, abs=1e-9)
    beyond = end + [0.1, -0.05]  # past the end: straight back to it, v = -k (x - end)
    np.testing.assert_allclose(f.task_direction(beyond), -3.0 * (beyond - end), atol=1e-12)
    near = f._path.length * (1 - 0.5 * END_FRACTION)  # half way through the slowing ramp
    c = f._path.jet(near)[0][:2]
    assert 0.0 < np.linalg.norm(f.task_direction(c)) < 1.0


@pytest.mark.parametrize('kwargs, why', [
    ({'points': [0.0, 1.0, 0.5], 'dimension': 2}, 'curve.points must hold 2 numbers per waypoint'),
    ({'points': [0.0, 1.0, 0.5, 1.0], 'closed': True}, 'a closed path needs at least 3'),
    ({'points': [0.0, 1.0, 0.0, 1.0, 0.5, 1.2]}, 'two consecutive waypoints coincide'),
    ({'points': [0.0, 1.0, 0.2, 1.0], 'dimension': 4}, 'curve.dimension must be 2'),
])
def test_bad_paths_are_refused_with_the_reason(kwargs, why):
    with pytest.raises(ValueError, match=why):
        TaskCurveField(RobotModel.two_link(), 'path', [0.0, 0.0],
                       **dict({'closed': False}, **kwargs))


@pytest.mark.slow
def test_the_panda_follows_its_path_within_a_millimetre():
    """config/panda_path.yaml offline (20 s, 1 kHz, energy mode, beta_auto)."""
    try:
        resolve_urdf('package://example-robot-data/robots/panda_description/urdf/panda.urdf')
    except FileNotFoundError:
        pytest.skip('example-robot-data is not installed (requirements.txt pins it)')
    m = reference.scenario_sampled(str(ROOT / 'config' / 'panda_path.yaml'))[0]
    # measured 4.4e-6 m after 10 s and 3.1e-7 kinetic drift; the issue asks 1 mm and 1e-6
    assert m['curve_distance_max_after_settle_m'] < 1e-3 and m['kinetic_drift'] < 1e-6


def _path_msg(points, frame='base_link'):
    msg = Path()
    msg.header.frame_id = frame
    for p in points:
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in p)
        msg.poses.append(ps)
    return msg


@pytest.mark.slow
def test_a_path_published_mid_run_is_followed_and_a_foreign_frame_refused():
    """
    The two-link circle; at 1 s a path (another frame: refused), then the peanut on ~/path.

    The law stays workless through the switch (power_a ~ 1e-15 W); 6 s later the tip is within
    1 mm of the new path (the circle's field reaches 1 mm in 2.5 s from 186 mm).
    """
    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(context=ctx, parameter_overrides=scenario_parameters(
            'two_link_circle', 'robot_sim', duration=0.0))
        ctl = PassiveControllerNode(context=ctx, parameter_overrides=scenario_parameters(
            'two_link_circle', 'passive_controller'))
        col = Collector(ctx, {'passive_controller/energy': Float64MultiArray,
                              'joint_states': JointState})
        pub = col.create_publisher(Path, 'passive_controller/path', 1)
        add(ex, nodes, sim, ctl, col)
        assert spin_until(ex, lambda: sim.k >= 1000 and pub.get_subscription_count(), 30)
        said = []
        ctl.log = lambda level, kind, text: said.append((kind, text))
        pub.publish(_path_msg(peanut(), frame='world'))
        assert spin_until(ex, lambda: said, 10)
        assert said[0][0] == 'path' and "not the model's base frame 'base_link'" in said[0][1]
        assert ctl.controller.field.shape == 'circle'  # refused: the circle goes on
        pub.publish(_path_msg(np.vstack([peanut(), peanut()[:1]])))  # first = last: closed
        assert spin_until(ex, lambda: ctl.controller.field.shape == 'path', 10)
        k0 = sim.k
        assert ctl.controller.field.closed and ctl.get_parameter('curve.shape').value == 'path'
        assert spin_until(ex, lambda: sim.k > k0 + 6000, 60)
    arm = RobotModel.two_link()
    field = ctl.controller.field
    q = np.array(col.msgs['joint_states'][-1].position)
    assert field.distance(arm.tip_position(q)) < 1e-3
    power_a = [m.data[F['power_a']] for m in col.msgs['passive_controller/energy']]
    assert max(map(abs, power_a)) < 1e-9  # workless before, through and after the switch
