"""
/tf from joint states and a URDF (ROS-free): what robot_state_publisher would publish.

No tf2_msgs wheel exists on PyPI: a node here cannot publish tf2_msgs/msg/TFMessage. The recorder
writes it into the recording instead, from every joint_states message and the robot_description it
heard: one /tf message per state (the movable joints) and one /tf_static message (the fixed ones),
as tf2_msgs/msg/TFMessage, ros2msg schema, CDR. Foxglove's 3-D panel and RViz then show the robot
moving. The transform of a URDF joint is parent link -> child link, from Pinocchio's forward
kinematics of the same URDF.

A movable joint's transform is A X(theta) B: A the parent link's frame to the joint's placement,
X the joint's motion (a rotation about or a translation along its axis), B the joint to the child
link's frame; A, B and the axis are constant. ``poses`` (compiled) makes every pair's pose from q
in one call (~1 us; Pinocchio's kinematics and a quaternion per pair from Python, ~10 us a pair).
The constants are checked against Pinocchio's forward kinematics when the frames are made; a joint
of another kind (continuous, helical, ...) leaves every pair to the kinematics pass.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from .cdr import TfEncoder
from ..fields.kernels import njit

TF_TYPE = 'tf2_msgs/msg/TFMessage'
REVOLUTE, PRISMATIC = 0, 1


@njit(cache=True, error_model='numpy')
def poses(q, kind, iq, axis, RA, tA, RB, tB, out):
    """Write (x, y, z, qx, qy, qz, qw) of each pair A X(q_iq) B into out (see the module doc)."""
    R, X, M, tj = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    for p in range(kind.size):
        th, u = q[iq[p]], axis[p]
        tj[:] = 0.0
        if kind[p] == REVOLUTE:  # Rodrigues: c I + s [u]x + (1 - c) u u'
            c, s = math.cos(th), math.sin(th)
            for i in range(3):
                for j in range(3):
                    X[i, j] = (1.0 - c) * u[i] * u[j] + (c if i == j else 0.0)
            X[0, 1] -= s * u[2]
            X[1, 0] += s * u[2]
            X[0, 2] += s * u[1]
            X[2, 0] -= s * u[1]
            X[1, 2] -= s * u[0]
            X[2, 1] += s * u[0]
        else:
            for i in range(3):
                for j in range(3):
                    X[i, j] = 1.0 if i == j else 0.0
                tj[i] = th * u[i]
        for i in range(3):  # M = RA X; R = M RB; t = tA + RA (X tB + tj)
            for j in range(3):
                M[i, j] = RA[p, i, 0] * X[0, j] + RA[p, i, 1] * X[1, j] + RA[p, i, 2] * X[2, j]
        for i in range(3):
            for j in range(3):
                R[i, j] = M[i, 0] * RB[p, 0, j] + M[i, 1] * RB[p, 1, j] + M[i, 2] * RB[p, 2, j]
            v = tj[i] + X[i, 0] * tB[p, 0] + X[i, 1] * tB[p, 1] + X[i, 2] * tB[p, 2]
            tj[i] = v  # X tB + tj, row by row: tj[i] is not read again below
        for i in range(3):
            out[p, i] = tA[p, i] + RA[p, i, 0] * tj[0] + RA[p, i, 1] * tj[1] + RA[p, i, 2] * tj[2]
        _quaternion(R, out[p, 3:])


@njit(cache=True, error_model='numpy')
def _quaternion(m, xyzw):
    """Write the unit quaternion of the rotation m as Eigen makes it (its sign included)."""
    t = m[0, 0] + m[1, 1] + m[2, 2]
    if t > 0.0:
        t = math.sqrt(t + 1.0)
        xyzw[3] = 0.5 * t
        t = 0.5 / t
        xyzw[0] = (m[2, 1] - m[1, 2]) * t
        xyzw[1] = (m[0, 2] - m[2, 0]) * t
        xyzw[2] = (m[1, 0] - m[0, 1]) * t
        return
    i = 0
    if m[1, 1] > m[0, 0]:
        i = 1
    if m[2, 2] > m[i, i]:
        i = 2
    j, k = (i + 1) % 3, (i + 2) % 3
    t = math.sqrt(m[i, i] - m[j, j] - m[k, k] + 1.0)
    xyzw[i] = 0.5 * t
    t = 0.5 / t
    xyzw[3] = (m[k, j] - m[j, k]) * t
    xyzw[j] = (m[j, i] + m[i, j]) * t
    xyzw[k] = (m[k, i] + m[i, k]) * t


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
        self._index = None  # (names, the positions' index of each URDF joint) of the last state
        self._form = self._closed_form()  # poses()'s constants, or None: the kinematics pass
        self._out = np.empty((len(self.moving), 7))

    @property
    def closed_form(self) -> bool:
        """Tell whether the movable joints' poses come from ``poses`` (else from Pinocchio)."""
        return self._form is not None

    def _closed_form(self):
        """Return ``poses``' constants of the movable pairs, checked, or None (see the module)."""
        m, d, k = self.model, self.data, len(self.moving)
        kind, iq = np.zeros(k, dtype=np.int64), np.zeros(k, dtype=np.int64)
        axis, tA, tB = np.zeros((k, 3)), np.zeros((k, 3)), np.zeros((k, 3))
        RA, RB = np.zeros((k, 3, 3)), np.zeros((k, 3, 3))
        for p, (_, (ip, ic)) in enumerate(self.moving):
            fp, fc = m.frames[ip], m.frames[ic]
            j = fc.parentJoint
            if j == 0 or m.nqs[j] != 1 or m.nvs[j] != 1 or fp.parentJoint != m.parents[j]:
                return None
            q = pin.neutral(m)
            q[m.idx_qs[j]] = 1.0
            pin.forwardKinematics(m, d, q)
            X = m.jointPlacements[j].actInv(d.liMi[j])  # the joint's motion at q_j = 1
            if np.abs(X.rotation - np.eye(3)).max() < 1e-12:
                kind[p], axis[p] = PRISMATIC, X.translation
            elif np.abs(X.translation).max() < 1e-12:
                kind[p], axis[p] = REVOLUTE, pin.log3(X.rotation)  # the unit axis, times 1 rad
            else:
                return None
            A = fp.placement.actInv(m.jointPlacements[j])
            iq[p], RA[p], tA[p] = m.idx_qs[j], A.rotation, A.translation
            RB[p], tB[p] = fc.placement.rotation, fc.placement.translation
        form = (kind, iq, axis, RA, tA, RB, tB)
        rng, out = np.random.default_rng(0), np.empty((k, 7))
        for _ in range(5):
            q = pin.neutral(m)
            q[iq] = rng.uniform(-3.0, 3.0, k)
            poses(q, *form, out)
            for a, b in zip(out, self._poses(self.moving, q)):
                b = np.array(b)
                flipped = np.concatenate([b[:3], -b[3:]])  # q and -q are one rotation
                if min(np.abs(a - b).max(), np.abs(a - flipped).max()) > 1e-9:
                    return None
        return form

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
        if self._index is None or self._index[0] != names:  # a loop's names do not change
            index = {n: i for i, n in enumerate(names)}
            take = None
            if all(j in index for j in self.joint_names):
                take = np.array([index[j] for j in self.joint_names], dtype=np.int64)
            self._index = (list(names), take)
        take = self._index[1]
        if take is None or len(positions) != len(names):
            return None
        return np.asarray(positions, dtype=float)[take]

    def moving_poses(self, q) -> list:
        """Return (x, y, z, qx, qy, qz, qw) of each movable pair at q, in ``moving``'s order."""
        if self._form is None:
            return self._poses(self.moving, q)
        poses(np.asarray(q, dtype=float), *self._form, self._out)
        return self._out.tolist()

    def moving_message(self, q, stamp_ns: int) -> bytes:
        """Return the CDR of the /tf message (the movable joints' transforms) at q."""
        return self._moving.encode(stamp_ns, self.moving_poses(q))

    def static_message(self, stamp_ns: int) -> bytes:
        """Return the CDR of the /tf_static message (the fixed joints' transforms)."""
        return self._fixed.encode(stamp_ns, self._poses(self.fixed, pin.neutral(self.model)))
