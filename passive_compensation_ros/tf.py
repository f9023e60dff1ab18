"""
/tf from joint states and a URDF (ROS-free): what robot_state_publisher would publish.

No tf2_msgs wheel exists on PyPI: a node here cannot publish tf2_msgs/msg/TFMessage. The recorder
writes it into the recording instead, from every joint_states message and the robot_description it
heard: one /tf message per state (the movable joints) and one /tf_static message (the fixed ones),
as tf2_msgs/msg/TFMessage, ros2msg schema, CDR. Foxglove's 3-D panel and RViz then show the robot
moving. The transform of a URDF joint is parent link -> child link, from Pinocchio's forward
kinematics of the same URDF.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from mcap_ros2._dynamic import serialize_dynamic
import numpy as np
import pinocchio as pin

from .recording import message_definition

TF_TYPE = 'tf2_msgs/msg/TFMessage'


class TfFrames:
    """The link frames of a URDF, and their transforms at a joint state."""

    def __init__(self, urdf_text: str):
        root = ET.fromstring(urdf_text)
        self.model = pin.buildModelFromXML(urdf_text)
        self.data = self.model.createData()
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        self.moving, self.fixed = [], []
        for joint in root.findall('joint'):
            parent, child = joint.find('parent'), joint.find('child')
            if parent is None or child is None:
                continue
            pair = (parent.get('link'), child.get('link'))
            if not all(self.model.existFrame(name) for name in pair):
                continue
            ids = tuple(self.model.getFrameId(name) for name in pair)
            (self.fixed if joint.get('type') == 'fixed' else self.moving).append((pair, ids))
        self._encode = serialize_dynamic(TF_TYPE, message_definition(TF_TYPE))[TF_TYPE]

    def _transforms(self, pairs, q, stamp_ns: int) -> list:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        stamp = {'sec': int(stamp_ns // 1_000_000_000), 'nanosec': int(stamp_ns % 1_000_000_000)}
        out = []
        for (parent, child), (ip, ic) in pairs:
            T = self.data.oMf[ip].actInv(self.data.oMf[ic])
            x, y, z = T.translation.tolist()
            qx, qy, qz, qw = pin.Quaternion(T.rotation).coeffs().tolist()
            out.append({
                'header': {'stamp': stamp, 'frame_id': parent},
                'child_frame_id': child,
                'transform': {'translation': {'x': x, 'y': y, 'z': z},
                              'rotation': {'x': qx, 'y': qy, 'z': qz, 'w': qw}},
            })
        return out

    def q_of(self, names, positions) -> np.ndarray | None:
        """Return q in the URDF's joint order from a JointState's fields (None: joints missing)."""
        index = {n: i for i, n in enumerate(names)}
        if len(positions) != len(names) or any(j not in index for j in self.joint_names):
            return None
        return np.array([positions[index[j]] for j in self.joint_names], dtype=float)

    def moving_message(self, q, stamp_ns: int) -> bytes:
        """Return the CDR of the /tf message (the movable joints' transforms) at q."""
        return self._encode({'transforms': self._transforms(self.moving, q, stamp_ns)})

    def static_message(self, stamp_ns: int) -> bytes:
        """Return the CDR of the /tf_static message (the fixed joints' transforms)."""
        q = pin.neutral(self.model)
        return self._encode({'transforms': self._transforms(self.fixed, q, stamp_ns)})
