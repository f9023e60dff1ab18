"""
passive_controller/markers: what RViz and Foxglove draw beside the robot (visualization_msgs).

A MarkerArray in the model's base frame, at ``markers_rate`` [Hz of the states' stamps]:

  id 0  the desired curve (a line strip; TaskCurveField) or, for a potential, the tip at its
        minimum q* (a sphere)
  id 1  the tip's trail (a line strip of its last TRAIL positions, TRAIL_RATE per second)
  id 2  w's image at the tip, J w (an arrow from the tip, ARROW_SCALE s long)
"""

from __future__ import annotations

import numpy as np
from visualization_msgs.msg import Marker

from ..fields.geometry import desired_geometry
from ..recording.cdr import encode_marker_array, MarkerSpec

#: Tip positions kept for the trail, and how many per second of the stamps (not one per state:
#: the forward kinematics would run on the control path at every sample).
TRAIL = 1000
TRAIL_RATE = 100.0
#: The arrow shows where the tip would be after this long at J w [s].
ARROW_SCALE = 0.2
_NS = 'passive_controller'


def base_frame(model) -> str:
    """Return the frame the markers are drawn in: the URDF's root link (base_link if none)."""
    for f in model.model.frames:
        if f.parentJoint == 0 and str(f.type).endswith('BODY'):
            return f.name
    return 'base_link'


class Markers:
    """
    The marker message of a controller node, refilled from its law and the states.

    It runs after the command, on the control thread, so it is CDR bytes made at once
    (cdr.encode_marker_array): 1 000 trail points as Point objects through rclpy took ~2 ms, two
    periods late at 1 kHz ten times a second.
    """

    def __init__(self, model, rate_hz: float):
        self.model, self.frame = model, base_frame(model)
        self.period_ns = int(1e9 / rate_hz) if rate_hz > 0 else 0
        self._trail = np.empty((TRAIL, 3))  # a ring: the newest at _head - 1
        self._head = self._count = 0
        self.next_ns = self.next_trail_ns = None
        self._field = None
        green, blue = (0.17, 0.63, 0.17, 1.0), (0.12, 0.47, 0.71, 1.0)
        red = (0.84, 0.15, 0.16, 1.0)
        self.desired = MarkerSpec(self.frame, _NS, 0, Marker.LINE_STRIP, Marker.DELETE,
                                  scale=(0.005, 0.0, 0.0), color=green)
        self.tip_trail = MarkerSpec(self.frame, _NS, 1, Marker.LINE_STRIP, Marker.ADD,
                                    scale=(0.005, 0.0, 0.0), color=blue)
        self.arrow = MarkerSpec(self.frame, _NS, 2, Marker.ARROW, Marker.ADD,
                                scale=(0.01, 0.02, 0.03), color=red)

    @property
    def trail(self) -> np.ndarray:
        """Return the trail's points, oldest first (count x 3)."""
        if self._count < TRAIL:
            return self._trail[:self._count].copy()
        return np.concatenate((self._trail[self._head:], self._trail[:self._head]))

    def _add(self, x: np.ndarray) -> None:
        self._trail[self._head, :x.size] = x
        self._trail[self._head, x.size:] = 0.0
        self._head = (self._head + 1) % TRAIL
        self._count = min(self._count + 1, TRAIL)

    def _set_field(self, field) -> None:
        """Draw the desired curve or target of a new field (the first time, or after a change)."""
        self._field = field
        m = self.desired
        kind, points = desired_geometry(field, self.model)
        m.action, m.pose = Marker.ADD, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        if kind == 'curve':
            m.type, m.scale, m.points = Marker.LINE_STRIP, (0.005, 0.0, 0.0), points
        elif kind == 'target':
            x, y, z = points[0].tolist()
            m.type, m.points = Marker.SPHERE, np.empty((0, 3))
            m.pose, m.scale = (x, y, z, 0.0, 0.0, 0.0, 1.0), (0.03, 0.03, 0.03)
        else:  # a constant field draws no curve of its own
            m.action, m.points = Marker.DELETE, np.empty((0, 3))

    def update(self, stamp_ns: int, q, field, w) -> bytes | None:
        """
        Add the state to the trail when one is due; return the message when due (else None).

        ``w``: w(q), or a function that returns it (called only when a message is due). The
        message is visualization_msgs/MarkerArray as CDR bytes (a publisher takes them as they
        are).
        """
        if not self.period_ns:
            return None
        due = self.next_ns is None or stamp_ns >= self.next_ns
        if self.next_trail_ns is not None and stamp_ns < self.next_trail_ns and not due:
            return None
        self.next_trail_ns = stamp_ns + int(1e9 / TRAIL_RATE)
        if not due:
            self._add(self.model.tip_position(q))
            return None
        x, J = self.model.tip_kinematics(q)
        self._add(x)
        self.next_ns = stamp_ns + self.period_ns
        if field is not self._field:
            self._set_field(field)
        self.tip_trail.points = trail = self.trail
        end = x + ARROW_SCALE * (J @ (w() if callable(w) else w))
        tip = np.zeros(3)
        tip[:end.size] = end
        self.arrow.points = np.stack((trail[-1], tip))
        return encode_marker_array(stamp_ns, (self.desired, self.tip_trail, self.arrow))
