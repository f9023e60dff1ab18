"""The viewer node: robot_description and joint_states in, MeshCat commands out."""

from geometry_msgs.msg import Point
import numpy as np
from passive_compensation_ros import RobotModel
from passive_compensation_ros.nodes.wire import DESCRIPTION_QOS
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosutil import add, ros_context, spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

view = pytest.importorskip('passive_compensation_ros.analysis.view', reason='needs meshcat')
umsgpack = pytest.importorskip('umsgpack')

pytestmark = pytest.mark.ros


def _last(log, kind, path):
    for c in reversed(log.commands):
        d = umsgpack.unpackb(c)
        if d['type'] == kind and d['path'] == path:
            return d
    return None


def test_the_viewer_draws_the_published_robot_state_and_curve():
    """
    The tip follows joint_states, unmappable states are not drawn, marker 0 is the curve.

    The tip to 1e-12 m: the model's own kinematics.
    """
    from passive_compensation_ros.nodes.viewer import Viewer

    arm = RobotModel.two_link()
    log = view.CommandLog()
    with ros_context() as (ctx, ex, nodes):
        viewer = Viewer(window=log, context=ctx,
                        parameter_overrides=[Parameter('rate_hz', value=1000.0)])
        peer = Node('peer', context=ctx)
        add(ex, nodes, viewer, peer)
        desc = peer.create_publisher(String, 'robot_description', DESCRIPTION_QOS)
        states = peer.create_publisher(JointState, 'joint_states', 10)
        markers = peer.create_publisher(MarkerArray, 'passive_controller/markers', 10)
        desc.publish(String(data=arm.urdf()))
        assert spin_until(ex, lambda: viewer.scene is not None, 30.0)
        assert spin_until(ex, lambda: peer.count_subscribers('joint_states') > 0, 30.0)

        q = np.array([0.4, -1.1])
        states.publish(JointState(name=['joint2', 'joint1'], position=[q[1], q[0]]))
        assert spin_until(ex, lambda: viewer.drawn >= 1, 30.0)
        tip = _last(log, 'set_transform', '/meshcat/tip')
        np.testing.assert_allclose(np.array(tip['matrix']).reshape(4, 4).T[:3, 3],
                                   arm.tip_position(q), atol=1e-12)

        drawn = viewer.drawn
        states.publish(JointState(name=['shoulder', 'elbow'], position=[0.0, 0.0]))
        spin_until(ex, lambda: viewer.drawn > drawn, 0.5)
        assert viewer.drawn == drawn  # unknown joints: nothing drawn

        m = Marker(id=0, type=Marker.LINE_STRIP)
        m.points = [Point(x=float(np.cos(a)), y=float(np.sin(a)), z=0.0)
                    for a in np.linspace(0, 2 * np.pi, 50)]
        markers.publish(MarkerArray(markers=[m]))
        assert spin_until(ex, lambda: _last(log, 'set_object', '/meshcat/desired'), 30.0)
