"""
viewer: the robot live in a browser (MeshCat), from robot_description and joint_states.

It waits for robot_description (transient local: robot_sim's, or robot_state_publisher's on a real
robot), starts MeshCat's server and prints the page's address; then it redraws the robot and the
tip's trail from joint_states at most ``rate_hz`` times a second, and the desired curve or target
from the controller's markers (id 0). No ROS install is needed beyond rclpy: this is the pip user's
RViz. A recorded run is replayed in the browser by ``plot_run run.mcap --html`` instead.
"""

from __future__ import annotations

from collections import deque
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from .parameters import (
    check_no_unknown_parameters,
    ConfigError,
    declare_from_schema,
    enforce_declared_ranges,
    value,
)
from .runtime import run
from .wire import DESCRIPTION_QOS
from ..control.joint_state import JointStateReader
from ..params import build


class Viewer(Node):

    def __init__(self, window=None, **kwargs):
        """``window``: where the MeshCat commands go (None: its server; tests: a CommandLog)."""
        super().__init__('viewer', **kwargs)
        declare_from_schema(self, 'viewer')
        check_no_unknown_parameters(self)
        enforce_declared_ranges(self)
        try:  # MeshCat: imported by the node that uses it, not by the package
            from ..analysis import view
        except ImportError as exc:
            raise ConfigError(f'the viewer needs MeshCat ({exc}): pip install meshcat') from None
        self.view = view
        self.period = 1.0 / value(self, 'rate_hz')
        self.window, self.scene, self.reader = window, None, None
        self.trail = deque(maxlen=max(value(self, 'trail'), 2))
        self.last_draw = -np.inf
        self.drawn = 0  # redraws, for tests and the log
        self.desired = None  # the last marker 0 heard before the scene existed
        self.create_subscription(String, 'robot_description', self._on_description,
                                 DESCRIPTION_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_state,
                                 qos_profile_sensor_data)
        if value(self, 'markers_topic'):
            self.create_subscription(MarkerArray, value(self, 'markers_topic'), self._on_markers,
                                     10)
        self.get_logger().info('waiting for robot_description')

    def _on_description(self, msg: String) -> None:
        if self.scene is not None:
            self.get_logger().warning('a new robot_description is ignored: restart the viewer',
                                      throttle_duration_sec=10.0)
            return
        try:
            model = build.model({'model.robot_description': msg.data})
            self.scene = self.view.Scene(model, meshes=value(self, 'meshes'), window=self.window)
        except (ValueError, RuntimeError) as exc:
            self.get_logger().error(f'robot_description refused: {exc}; still waiting')
            return
        self.reader = JointStateReader(model, limit_tolerance=np.inf, need_velocity=False)
        if self.desired is not None:
            self.scene.draw_desired(*self.desired)
        self.get_logger().info(
            f'{model.describe()}; {self.scene.meshes} meshes; open '
            f'{self.scene.url or "(no server)"}'
        )

    def _on_markers(self, msg: MarkerArray) -> None:
        for m in msg.markers:
            if m.id != 0:
                continue
            if m.action == Marker.DELETE:
                desired = ('none', np.zeros((0, 3)))
            elif m.type == Marker.SPHERE:
                p = m.pose.position
                desired = ('target', np.array([[p.x, p.y, p.z]]))
            else:
                desired = ('curve', np.array([[p.x, p.y, p.z] for p in m.points]))
            if self.desired is None or desired[0] != self.desired[0] or not np.array_equal(
                    desired[1], self.desired[1]):
                self.desired = desired
                if self.scene is not None:
                    self.scene.draw_desired(*desired)

    def _on_state(self, msg: JointState) -> None:
        now = time.monotonic()
        if self.scene is None or now - self.last_draw < self.period:
            return
        reading = self.reader.read(msg.name, msg.position, msg.velocity)
        if isinstance(reading, str):
            self.get_logger().warning(f'joint_states not drawn: {reading}',
                                      throttle_duration_sec=5.0)
            return
        self.last_draw = now
        self.trail.append(self.scene.show(reading.q))
        if not self.drawn:  # the camera on the arm as it is now, and on its curve if known
            pts = [self.scene.model.link_positions(reading.q)]
            if self.desired is not None:
                pts.append(self.desired[1])
            self.scene.frame_camera(np.vstack(pts))
        if value(self, 'trail') and len(self.trail) > 1:
            self.scene.draw_trail(np.array(self.trail))
        self.drawn += 1

    def close(self) -> None:
        proc = getattr(getattr(self.scene, 'window', None), 'server_proc', None)
        if proc is not None:  # the MeshCat server this node started
            proc.kill()
            proc.wait()


def main(args=None) -> int:
    return run(Viewer, args, schema='viewer', doc=__doc__)


if __name__ == '__main__':
    raise SystemExit(main())
