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

import numpy as np
import pinocchio as pin

from .cdr import TfEncoder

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
        # The frames, and so every offset of the CDR, are fixed: a template per message kind.
        self._moving = TfEncoder([pair for pair, _ in self.moving])
        self._fixed = TfEncoder([pair for pair, _ in self.fixed])

    def _poses(self, pairs, q) -> list:
        """Return (x, y, z, qx, qy, qz, qw) of each parent -> child transform at q."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        oMf = self.data.oMf
        out = []
        for _, (ip, ic) in pairs:
            T = oMf[ip].actInv(oMf[ic])
            out.append((*T.translation.tolist(), *pin.Quaternion(T.rotation).coeffs().tolist()))
        return out

    def q_of(self, names, positions) -> np.ndarray | None:
        """Return q in the URDF's joint order from a JointState's fields (None: joints missing)."""
        index = {n: i for i, n in enumerate(names)}
        if len(positions) != len(names) or any(j not in index for j in self.joint_names):
            return None
        return np.array([positions[index[j]] for j in self.joint_names], dtype=float)

    def moving_message(self, q, stamp_ns: int) -> bytes:
        """Return the CDR of the /tf message (the movable joints' transforms) at q."""
        return self._moving.encode(stamp_ns, self._poses(self.moving, q))

    def static_message(self, stamp_ns: int) -> bytes:
        """Return the CDR of the /tf_static message (the fixed joints' transforms)."""
        return self._fixed.encode(stamp_ns, self._poses(self.fixed, pin.neutral(self.model)))
