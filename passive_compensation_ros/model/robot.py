"""
Robot model on Pinocchio: the metric g = M(q), its Levi-Civita connection, kinematics.

A :class:`RobotModel` owns one Pinocchio ``Model`` (the constant description, copied from the one
given) and one ``Data`` (scratch space). It is not thread-safe: give each node or integrator its
own instance.

Notation follows the paper (Duindam, Stramigioli, Scherpen 2004, Section II):
  g_ij = M(q)_ij                            the metric (inertia tensor)
  U_k  = 1/2 <qdot, qdot> = 1/2 qdot' M qdot   (7)
  M qddot + C(q, qdot) qdot = tau            (8)-(9) in matrix form, zero gravity.

Levi-Civita symbols (standard form; the paper's printed formula has a typo in its last term):
  Gamma_ljk = 1/2 (dg_lj/dq^k + dg_lk/dq^j - dg_jk/dq^l).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os

import numpy as np
import pinocchio as pin

from .resources import resolve_urdf
from .urdf import lock_joints, planar_urdf, reduced_model, refuse_mimic

GRAVITY = np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0])
_NO_GRAVITY = np.zeros(6)
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: The torque bound [N m] of a model without URDF effort limits (the built-in benchmark arm).
DEFAULT_TORQUE_LIMIT = 50.0


@dataclass(frozen=True)
class TwoLinkParameters:
    """The contract's benchmark arm (paper Fig. 5): planar, uniform slender rods, q2 relative."""

    l1: float = 1.0
    l2: float = 1.0
    m1: float = 1.0
    m2: float = 1.0
    # Rotational inertia of each link about its centre of mass; None = uniform rod m l^2 / 12.
    I1: float | None = None
    I2: float | None = None

    def inertia(self, k: int) -> float:
        l, m, i = ((self.l1, self.m1, self.I1), (self.l2, self.m2, self.I2))[k]
        return m * l * l / 12.0 if i is None else i


def _owned(a: np.ndarray) -> np.ndarray:
    """Copy a result only if Pinocchio returned a view of Data (older bindings; 4 returns new)."""
    return a if a.flags.owndata else a.copy()


class RobotModel:
    """Pinocchio-backed model of a fixed-base robot, n single-DOF (revolute/prismatic) joints."""

    def __init__(
        self,
        model: pin.Model,
        tip_frame: str | None = None,
        *,
        gravity: bool = False,
        source: str = 'pinocchio',
    ):
        if model.nq != model.nv:
            raise ValueError(
                f'model has nq={model.nq} != nv={model.nv}: only single-DOF joints (revolute, '
                'prismatic) are supported; continuous and floating joints are not'
            )
        if model.nv == 0:
            raise ValueError('model has no actuated joints')
        self.model = model = model.copy()  # own copy: set_gravity() must not reach other instances
        self.data = model.createData()
        # A zero-gravity twin: RNEA on it gives the Coriolis/centrifugal terms alone.
        self._model0 = model.copy()
        self._model0.gravity = pin.Motion.Zero()
        self._data0 = self._model0.createData()
        i, j = np.tril_indices(model.nv, -1)
        self._lower, self._upper = i * model.nv + j, j * model.nv + i  # flat: M_ij and M_ji
        self.source = source
        self._urdf = None  # (URDF text, locked joints, their positions) where known
        self.joint_names = [model.names[i] for i in range(1, model.njoints)]
        if tip_frame is None:
            tip_frame = model.frames[model.nframes - 1].name
        if not model.existFrame(tip_frame):
            raise ValueError(
                f"tip frame '{tip_frame}' is not in the model; frames: "
                f'{[f.name for f in model.frames]}'
            )
        self.tip_frame = tip_frame
        self.tip_frame_id = model.getFrameId(tip_frame)
        self.gravity_enabled = False
        self.set_gravity(gravity)
        self._zero = np.zeros(model.nv)
        lo, hi = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
        self.lower_limits = np.where(lo > -1e300, lo, -np.inf)  # Pinocchio's none: +-max double
        self.upper_limits = np.where(hi < 1e300, hi, np.inf)
        self.has_position_limits = bool(
            np.isfinite(self.lower_limits).any() or np.isfinite(self.upper_limits).any()
        )
        eff = np.asarray(model.effortLimit)
        self.effort_limits = np.where((eff > 0) & (eff < 1e300), eff, np.inf)

    @property
    def default_torque_limits(self) -> np.ndarray:
        """
        Return the controller's per-joint torque bounds when none is given [N m].

        Each joint's URDF effort limit, else DEFAULT_TORQUE_LIMIT (the benchmark arm: about 4x
        the largest torque of the paper's scenarios at 1 kHz, 12 N m, and above plain hold's
        44 N m at 100 Hz).
        """
        return np.where(np.isfinite(self.effort_limits), self.effort_limits, DEFAULT_TORQUE_LIMIT)

    @property
    def default_torque_limit(self) -> float:
        """Return the smallest of default_torque_limits [N m]."""
        return float(self.default_torque_limits.min())

    # ------------------------------------------------------------------ construction
    @classmethod
    def two_link(
        cls,
        l1: float = 1.0,
        l2: float = 1.0,
        m1: float = 1.0,
        m2: float = 1.0,
        I1: float | None = None,
        I2: float | None = None,
        *,
        gravity: bool = False,
    ) -> 'RobotModel':
        """
        Build the benchmark arm (contract defaults).

        Joints rotate about z; the arm moves in the x-y plane.
        """
        p = TwoLinkParameters(l1, l2, m1, m2, I1, I2)
        out = cls.planar([l1, l2], [m1, m2], [I1, I2], gravity=gravity)
        out.source = (
            f'two_link(l=[{l1}, {l2}], m=[{m1}, {m2}], I=[{p.inertia(0)}, {p.inertia(1)}])'
        )
        out.two_link_parameters = p
        return out

    @classmethod
    def planar(cls, lengths, masses, inertias=None, *, gravity: bool = False) -> 'RobotModel':
        """
        Build a planar serial arm of uniform slender rods.

        n = len(lengths) links, joints about z, each joint angle relative to the previous link;
        ``inertias`` (about each centre of mass) default m l^2/12.
        """
        lengths = [float(x) for x in lengths]
        masses = [float(x) for x in masses]
        if len(lengths) == 0 or len(lengths) != len(masses):
            raise ValueError(
                f'planar arm: need one mass per link, got {len(lengths)} lengths and '
                f'{len(masses)} masses'
            )
        if inertias is None:
            inertias = [None] * len(lengths)
        if len(inertias) != len(lengths):
            raise ValueError(f'planar arm: need one inertia per link, got {len(inertias)}')
        model = pin.Model()
        model.name = f'planar_{len(lengths)}link'
        parent = 0
        placement = pin.SE3.Identity()
        for k, (l, m, i) in enumerate(zip(lengths, masses, inertias)):
            izz = m * l * l / 12.0 if i is None else float(i)
            for name, v in (
                (f'length {k + 1}', l),
                (f'mass {k + 1}', m),
                (f'inertia {k + 1}', izz),
            ):
                if not (math.isfinite(v) and v > 0):
                    raise ValueError(
                        f'planar arm: link {name} must be a finite number > 0, got {v!r}'
                    )
            jid = model.addJoint(parent, pin.JointModelRZ(), placement, f'joint{k + 1}')
            # A slender rod along x: izz about the y and z axes through its centre, ~0 about x.
            inertia = pin.Inertia(
                m, np.array([l / 2.0, 0.0, 0.0]), np.diag([1e-9 * izz, izz, izz])
            )
            model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
            model.addFrame(
                pin.Frame(f'link{k + 1}', jid, 0, pin.SE3.Identity(), pin.FrameType.BODY)
            )
            parent = jid
            placement = pin.SE3(np.eye(3), np.array([l, 0.0, 0.0]))
        model.addFrame(pin.Frame('tip', parent, 0, placement, pin.FrameType.OP_FRAME))
        out = cls(model, 'tip', gravity=gravity, source=f'planar(l={lengths}, m={masses})')
        out._set_urdf(planar_urdf(lengths, masses, inertias, model.name))
        return out

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike,
        tip_frame: str | None = None,
        *,
        gravity: bool = False,
        locked_joints=(),
        locked_positions=None,
    ) -> 'RobotModel':
        """
        Load a fixed-base URDF (a path, or package://pkg/... resolved by resolve_urdf).

        ``tip_frame`` defaults to the last frame of the model. ``locked_joints`` are fixed at
        ``locked_positions`` (default 0 each; Panda's fingers, a fixed axis): the model then has
        the remaining joints only, and so do its joint_states.
        """
        path = resolve_urdf(os.fspath(path))
        with open(path) as f:
            xml = f.read()
        return cls._from_xml(xml, path, f'URDF {path}', tip_frame, gravity, locked_joints,
                             locked_positions)

    @classmethod
    def from_urdf_string(
        cls, xml: str, tip_frame: str | None = None, *, gravity: bool = False,
        locked_joints=(), locked_positions=None,
    ) -> 'RobotModel':
        """Build from URDF text (ROS's robot_description), as from_urdf."""
        return cls._from_xml(xml, 'robot_description', 'the URDF text (robot_description)',
                             tip_frame, gravity, locked_joints, locked_positions)

    @classmethod
    def _from_xml(cls, xml, source, what, tip_frame, gravity, locked_joints, locked_positions):
        try:
            model = pin.buildModelFromXML(xml)
        except (RuntimeError, ValueError) as exc:
            raise ValueError(f'cannot parse {what}: {exc}') from None
        locked = reduced_model(model, locked_joints, locked_positions)  # names unknown ones first
        refuse_mimic(xml, what, locked_joints)
        out = cls(locked, tip_frame, gravity=gravity, source=source)
        out._set_urdf(xml, locked_joints, locked_positions)
        return out

    def _set_urdf(self, text: str, locked_joints=(), locked_positions=None) -> None:
        locked = list(locked_joints)
        positions = list(locked_positions) if locked_positions is not None and len(
            locked_positions) else [0.0] * len(locked)
        self._urdf = (text, locked, positions)

    def urdf(self) -> str:
        """Return the URDF text of the model, locked joints fixed (robot_sim publishes it)."""
        if self._urdf is None:
            raise ValueError(f'no URDF is known for the model {self.source}')
        text, locked, positions = self._urdf
        return lock_joints(text, locked, positions)

    # ------------------------------------------------------------------ properties
    @property
    def n(self) -> int:
        """Degrees of freedom."""
        return self.model.nv

    def set_gravity(self, enabled: bool) -> None:
        self.gravity_enabled = bool(enabled)
        self.model.gravity = pin.Motion(GRAVITY if enabled else _NO_GRAVITY)

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """G = M(q), symmetric (Pinocchio's CRBA fills the upper triangle only)."""
        M = self.mass_matrix_upper(q)
        M.reshape(-1)[self._lower] = M.reshape(-1)[self._upper]
        return M

    def mass_matrix_upper(self, q: np.ndarray) -> np.ndarray:
        """M(q)'s upper triangle as Pinocchio's CRBA leaves it (the lower one is not M's)."""
        return _owned(pin.crba(self._model0, self._data0, q))

    def inverse_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Return g^-1 = M(q)^-1, symmetric (Pinocchio's ABA-based computeMinverse, no solve)."""
        Minv = _owned(pin.computeMinverse(self._model0, self._data0, q))
        f = Minv.reshape(-1)
        f[self._lower] = f[self._upper]
        return Minv

    def coriolis(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """C(q, qdot) qdot = Gamma_ijk qdot^j qdot^k (lowered index), gravity excluded."""
        return _owned(pin.rnea(self._model0, self._data0, q, qdot, self._zero))

    def coriolis_matrix(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Return Pinocchio's C(q, qdot): C qdot = coriolis, dM/dt = C + C' (skew M_dot - 2C)."""
        return _owned(pin.computeCoriolisMatrix(self._model0, self._data0, q, qdot))

    def coriolis_matrix_and_frame_rate(self, q: np.ndarray, v: np.ndarray, frame_id: int):
        """Return C(q, v) and a frame's Jdot along v (6 x n, LOCAL_WORLD_ALIGNED) in one pass."""
        C = _owned(pin.computeCoriolisMatrix(self._model0, self._data0, q, v))
        # computeCoriolisMatrix fills data.J, data.dJ and data.ov: all this reads (test_model)
        return C, pin.getFrameJacobianTimeVariation(self._model0, self._data0, frame_id, _LWA)

    def christoffel(self, q: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """
        Return the lowered symmetric contraction Gamma_ijk u^j v^k.

        By polarization of u -> Gamma(u, u) (exact: Gamma is bilinear and symmetric in j, k).
        """
        return 0.25 * (self.coriolis(q, u + v) - self.coriolis(q, u - v))

    def mass_matrix_derivative(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """D_v M = sum_k dM/dq^k v^k (the time derivative of M along velocity v)."""
        C = self.coriolis_matrix(q, v)
        return C + C.T

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """G(q) (zero while gravity is off)."""
        if not self.gravity_enabled:
            return np.zeros(self.n)
        return _owned(pin.computeGeneralizedGravity(self.model, self.data, q))

    def inverse_mass_times(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Return g^-1 tau = M(q)^-1 tau (ABA at zero velocity, no gravity: no factorization)."""
        return _owned(pin.aba(self._model0, self._data0, q, self._zero, tau))

    def gravity_potential(self, q: np.ndarray) -> float:
        """V(q) with G = dV/dq (zero while gravity is off)."""
        if not self.gravity_enabled:
            return 0.0
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    def bias_torque(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Return C qdot + G at (q, qdot): M qddot = tau - bias (RNEA, Pinocchio's nle)."""
        return _owned(pin.nonLinearEffects(self.model, self.data, q, qdot))

    def forward_dynamics(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Qddot from M qddot + C qdot + G = tau (ABA)."""
        return _owned(pin.aba(self.model, self.data, q, qdot, tau))

    def kinetic_energy(self, q: np.ndarray, qdot: np.ndarray) -> float:
        """U_k = 1/2 qdot' M(q) qdot, eq. (7)."""
        return 0.5 * float(qdot @ self.mass_matrix(q) @ qdot)

    # ------------------------------------------------------------------ kinematics
    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """Tip position in the base frame, 3-vector."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(
            self.model, self.data, self.tip_frame_id
        ).translation.copy()

    def tip_kinematics(self, q: np.ndarray):
        """(tip position, linear tip Jacobian 3 x n), base frame, from one kinematics pass."""
        pin.computeJointJacobians(self.model, self.data, q)
        x = pin.updateFramePlacement(self.model, self.data, self.tip_frame_id).translation
        J = pin.getFrameJacobian(
            self.model, self.data, self.tip_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return x.copy(), _owned(J)[:3]

    def tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Linear part (3 x n) of the tip Jacobian, expressed in the base frame."""
        J = pin.computeFrameJacobian(
            self.model, self.data, q, self.tip_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return J[:3].copy()

    def tip_jacobian_derivative(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """dJ/dt along velocity v (3 x n): sum_k dJ/dq^k v^k, linear part, base frame."""
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, v)
        pin.updateFramePlacement(self.model, self.data, self.tip_frame_id)
        dJ = pin.getFrameJacobianTimeVariation(
            self.model, self.data, self.tip_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return _owned(dJ)[:3]

    def link_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions of every joint and of the tip ((n+1) x 3), for drawing the arm."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pts = [self.data.oMi[i].translation.copy() for i in range(1, self.model.njoints)]
        pts.append(self.data.oMf[self.tip_frame_id].translation.copy())
        return np.array(pts)

    def limit_violation(self, q: np.ndarray, tolerance: float) -> str | None:
        """
        Say which joints are outside the position limits, if any.

        None if q is within the model's position limits widened by ``tolerance`` [rad or m], else
        which joints are outside and by how much (a wrong calibration, joint map or model).
        """
        if not self.has_position_limits:
            return None
        out = (q < self.lower_limits - tolerance) | (q > self.upper_limits + tolerance)
        if not out.any():
            return None
        return ', '.join(
            f'{self.joint_names[i]} = {q[i]:.6g} outside [{self.lower_limits[i]:.6g}, '
            f'{self.upper_limits[i]:.6g}]'
            for i in np.flatnonzero(out)
        )

    def describe(self) -> str:
        return f"{self.source}: {self.n} DOF, joints {self.joint_names}, tip '{self.tip_frame}'"
