"""
passive_controller/markers: what RViz and Foxglove draw beside the robot (visualization_msgs).

A MarkerArray in the model's base frame, at ``markers_rate`` [Hz of the states' stamps]:

  id 0  the desired curve (a line strip; TaskCurveField) or, for a potential, the tip at its
        minimum q* (a sphere)
  id 1  the tip's trail (a line strip of its last TRAIL positions, TRAIL_RATE per second)
  id 2  w's image at the tip, J w (an arrow from the tip, ARROW_SCALE s long)
"""

from __future__ import annotations

from collections import deque

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..fields.geometry import desired_geometry

#: Tip positions kept for the trail, and how many per second of the stamps (not one per state:
#: the forward kinematics would run on the control path at every sample).
TRAIL = 1000
TRAIL_RATE = 100.0
#: The arrow shows where the tip would be after this long at J w [s].
ARROW_SCALE = 0.2


def base_frame(model) -> str:
    """Return the frame the markers are drawn in: the URDF's root link (base_link if none)."""
    for f in model.model.frames:
        if f.parentJoint == 0 and str(f.type).endswith('BODY'):
            return f.name
    return 'base_link'


class Markers:
    """The marker message of a controller node, refilled from its law and the states."""

    def __init__(self, model, rate_hz: float):
        self.model, self.frame = model, base_frame(model)
        self.period_ns = int(1e9 / rate_hz) if rate_hz > 0 else 0
        self.trail = deque(maxlen=TRAIL)  # (x, y, z)
        self.next_ns = self.next_trail_ns = None
        self._field = None
        self.msg = MarkerArray()
        self.msg.markers = [self._marker(i) for i in range(3)]
        self.msg.markers[1].type = self.msg.markers[1].LINE_STRIP
        self.msg.markers[1].color = ColorRGBA(r=0.12, g=0.47, b=0.71, a=1.0)
        self.msg.markers[2].type = Marker.ARROW
        self.msg.markers[2].scale.x, self.msg.markers[2].scale.y = 0.01, 0.02
        self.msg.markers[2].scale.z = 0.03
        self.msg.markers[2].color = ColorRGBA(r=0.84, g=0.15, b=0.16, a=1.0)

    def _marker(self, i: int) -> Marker:
        m = Marker()
        m.header.frame_id = self.frame
        m.ns, m.id, m.action = 'passive_controller', i, Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = 0.005
        m.lifetime = Duration(sec=0)
        return m

    def _set_field(self, field) -> None:
        """Draw the desired curve or target of a new field (the first time, or after a change)."""
        self._field = field
        m = self.msg.markers[0]
        m.color = ColorRGBA(r=0.17, g=0.63, b=0.17, a=1.0)
        kind, points = desired_geometry(field, self.model)
        m.action = Marker.ADD
        if kind == 'curve':
            m.type, m.scale.x = Marker.LINE_STRIP, 0.005
            m.points = [Point(x=x, y=y, z=z) for x, y, z in points.tolist()]
        elif kind == 'target':
            x, y, z = points[0].tolist()
            m.type, m.points = Marker.SPHERE, []
            m.pose.position = Point(x=x, y=y, z=z)
            m.scale.x = m.scale.y = m.scale.z = 0.03
        else:  # a constant field draws no curve of its own
            m.action = Marker.DELETE

    def update(self, stamp_ns: int, q, field, w) -> MarkerArray | None:
        """
        Add the state to the trail when one is due; return the message when due (else None).

        ``w``: w(q), or a function that returns it (called only when a message is due).
        """
        if not self.period_ns:
            return None
        due = self.next_ns is None or stamp_ns >= self.next_ns
        if self.next_trail_ns is not None and stamp_ns < self.next_trail_ns and not due:
            return None
        self.next_trail_ns = stamp_ns + int(1e9 / TRAIL_RATE)
        if not due:
            self.trail.append(tuple(self.model.tip_position(q).tolist()))
            return None
        x, J = self.model.tip_kinematics(q)
        self.trail.append(tuple(x.tolist()))
        self.next_ns = stamp_ns + self.period_ns
        if field is not self._field:
            self._set_field(field)
        trail, arrow = self.msg.markers[1], self.msg.markers[2]
        trail.points = [Point(x=a, y=b, z=c) for a, b, c in self.trail]
        end = x + ARROW_SCALE * (J @ (w() if callable(w) else w))
        arrow.points = [trail.points[-1], Point(x=float(end[0]), y=float(end[1]), z=float(end[2]))]
        for m in self.msg.markers:
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        return self.msg
