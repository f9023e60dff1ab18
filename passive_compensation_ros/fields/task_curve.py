"""
A curve drawn in task space, as a curve field w on the joints (ROS-free).

The task-space direction is a guiding vector field of the curve. For a circle (centre c, radius r,
unit normal n) at the frame position x:

  d = x - c, s = n.d, d_p = d - s n, rho = |d_p|, u = d_p / rho, t = n x u
  v(x) = sigma t - k [(rho - r) u + s n]

(gain k > 0 [1/m], sense sigma = +-1). An ellipse (semi-axes A, B along a = major and b = n x a)
uses its implicit function phi = (a.d / A)^2 + (b.d / B)^2 - 1:

  v(x) = sigma n x grad phi - k phi grad phi - k s n.

Planar curves (a 2-entry centre) lie in the base x-y plane: n = z and the s terms vanish.

The field is lifted to the joints with the metric (the least-kinetic-energy joint velocity whose
tip velocity is v), plus an optional posture term in the dynamically consistent null space:

  w(q) = Y Lambda v(x(q)) + N z,   Y = g^-1 J',  Lambda = (J Y)^-1,  N = I - Y Lambda J,
  z = -k_n (q - q_rest),

so that J w = v exactly. g nabla_w w, which eq. (11) needs, is computed exactly: with D the
derivative along a direction delta, D g = C(q, delta) + C(q, delta)' (Pinocchio's C), D(g^-1) =
-g^-1 (D g) g^-1, D J = Jdot(q, delta), D v = (dv/dx) J delta, the derivative D w follows by the
product rule, and g nabla_w w = g D_w w + C(q, w) w. v is undefined on the circle's axis (rho = 0):
within AXIS_FRACTION r of it v is 0, so w = 0 and the law's footnote-1 switch-off applies.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from . import kernels
from .base import _finite_vector, _positive, CurveField
from .path import PathSpline
from ..model.robot import RobotModel

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Within this fraction of the radius of the circle's axis, v = 0 (it is undefined on the axis).
AXIS_FRACTION = 1e-3


def _waypoints(points, dimension) -> np.ndarray:
    """Return curve.points (flat x, y[, z] of each waypoint) as a (N x dimension) array."""
    if dimension not in (2, 3):
        raise ValueError(f'curve.dimension must be 2 (x, y) or 3 (x, y, z), got {dimension!r}')
    p = np.asarray(list(points), dtype=float)
    if p.size == 0 or p.size % dimension:
        raise ValueError(f'curve.points must hold {dimension} numbers per waypoint '
                         f'(curve.dimension), got {p.size}')
    return p.reshape(-1, dimension)


#: The smallest curve size [m]: a circle of radius r turns the tip's direction at 1/r per metre, so
#: at 1 mm the steering needs beta ~ 1e3 (eq. 13), and below it the field is a point to a robot.
MIN_SIZE = 1e-3


def _size(name: str, value) -> float:
    v = _positive(name, value)
    if v < MIN_SIZE:
        raise ValueError(f'{name} must be >= {MIN_SIZE:g} m (a smaller curve is a point to an arm '
                         f'and needs beta ~ 1/size, eq. 13), got {value!r}')
    return v


def _reach(model: RobotModel, frame_id: int) -> tuple[np.ndarray, float]:
    """Return the first joint's origin and an upper bound of a frame's distance from it."""
    m = model.model
    joint = m.frames[frame_id].parentJoint
    chain = []
    while joint > 0:
        chain.append(joint)
        joint = m.parents[joint]
    reach = float(np.linalg.norm(m.frames[frame_id].placement.translation))
    reach += sum(float(np.linalg.norm(m.jointPlacements[j].translation)) for j in chain[:-1])
    origin = m.jointPlacements[chain[-1]].translation if chain else np.zeros(3)
    return np.asarray(origin, dtype=float).copy(), reach + 1e-9


def _unit(name: str, v) -> np.ndarray:
    v = _finite_vector(name, v, 3)
    norm = float(np.linalg.norm(v))
    if not norm > 0:
        raise ValueError(f'{name} must be a nonzero vector, got {v.tolist()}')
    return v / norm


class TaskCurveField(CurveField):
    """
    A circle, an ellipse or a path of the tip frame's position, lifted to the joints (module text).

    Not thread-safe, as RobotModel is not: the lift keeps its scratch arrays in the field.
    """

    def __init__(self, model: RobotModel, shape: str, center, normal=(0.0, 0.0, 1.0), *,
                 radius=None, axes=None, major=(1.0, 0.0, 0.0), gain=1.0, sense=1,
                 posture_gain=0.0, q_rest=None, frame=None, points=(), closed=True, dimension=2):
        if shape == 'path':  # waypoints (fields/path.py); the centre is theirs
            waypoints = _waypoints(points, dimension)
            center = waypoints.mean(axis=0)
        center = np.asarray(center, dtype=float)
        if center.shape not in ((2,), (3,)) or not np.all(np.isfinite(center)):
            raise ValueError(f'curve.center must be 2 (planar) or 3 finite numbers, got {center}')
        self.m = center.size
        if self.m > model.n:
            raise ValueError(
                f'a {self.m}-D curve needs at least {self.m} joints; the model has {model.n}'
            )
        self.center = np.append(center, 0.0) if self.m == 2 else center
        unit_normal = _unit('curve.normal', normal)  # checked for planar curves too
        self.normal = np.array([0.0, 0.0, 1.0]) if self.m == 2 else unit_normal
        self.shape = shape
        if shape == 'circle':
            self.radius = _size('curve.radius', radius)
        elif shape == 'ellipse':
            A, B = _finite_vector('curve.axes', axes, 2)
            self.axes = (_size('curve.axes[0]', A), _size('curve.axes[1]', B))
            a = _unit('curve.major', major)
            a = a - self.normal * (a @ self.normal)  # in the curve's plane
            if np.linalg.norm(a) < 1e-9:
                raise ValueError('curve.major must not be along curve.normal')
            self.major = a / np.linalg.norm(a)
            self.minor = np.cross(self.normal, self.major)
        elif shape == 'path':
            self._path = PathSpline(np.column_stack([waypoints, np.zeros(len(waypoints))])
                                    if self.m == 2 else waypoints, bool(closed))
            self.closed = bool(closed)
        else:
            raise ValueError(f"curve.shape must be 'circle', 'ellipse' or 'path', got {shape!r}")
        self.gain = _positive('curve.gain', gain)
        if sense not in (1, -1):
            raise ValueError(f'curve.sense must be 1 or -1, got {sense!r}')
        self.sense = float(sense)
        self.posture_gain = float(posture_gain)
        if not (math.isfinite(self.posture_gain) and self.posture_gain >= 0):
            raise ValueError(f'curve.posture_gain must be >= 0, got {posture_gain!r}')
        self.q_rest = (np.zeros(model.n) if q_rest is None or not len(q_rest)
                       else _finite_vector('curve.q_rest', q_rest, model.n))
        self.n = model.n
        self.frame = frame or model.tip_frame
        if not model.model.existFrame(self.frame):
            raise ValueError(f"curve frame '{self.frame}' is not in the model")
        self._fid = model.model.getFrameId(self.frame)
        self._check_directions(model)
        self._check_reach(model)
        self._kernel_set_up()
        q0 = np.clip(self.q_rest, model.lower_limits, model.upper_limits)
        self.evaluate(model, q0, model.mass_matrix(q0))  # the kernels compile now, not in a sample

    def _kernel_set_up(self) -> None:
        """Lay the curve out for fields/kernels.py: P, the spline arrays, the lift's scratch."""
        K = kernels
        if self.shape == 'path':
            P, self._spline = self._path.P.copy(), self._path.arrays()
        else:
            P = K.parameters()
            self._spline = (np.zeros(1), np.zeros((1, 12)), np.zeros(0), np.zeros((0, 3)),
                            np.zeros(0))
        P[K.SHAPE] = {'circle': K.CIRCLE, 'ellipse': K.ELLIPSE, 'path': K.PATH}[self.shape]
        P[K.CENTER: K.CENTER + 3], P[K.NORMAL: K.NORMAL + 3] = self.center, self.normal
        P[K.GAIN], P[K.SENSE], P[K.POSTURE] = self.gain, self.sense, self.posture_gain
        if self.shape == 'circle':
            P[K.RADIUS], P[K.AXIS_MIN] = self.radius, AXIS_FRACTION * self.radius
        elif self.shape == 'ellipse':
            P[K.AXIS_A], P[K.AXIS_B] = self.axes
            P[K.MAJOR: K.MAJOR + 3], P[K.MINOR: K.MINOR + 3] = self.major, self.minor
        self._P = P
        self._pg_rest = self.posture_gain * self.q_rest
        n = self.n  # the lift's scratch: Y (n x m used), Lambda, nu, u, v, the jet
        self._Y, self._Lam, self._nu = np.empty((n, 3)), np.empty((3, 3)), np.empty(3)
        self._u, self._v, self._jet = np.empty(n), np.empty(self.m), np.empty(kernels.JET)

    def _check_directions(self, model: RobotModel) -> None:
        """Refuse a curve in directions the frame cannot move (a 3-D curve on a planar arm)."""
        rng = np.random.default_rng(0)
        lo = np.where(np.isfinite(model.lower_limits), model.lower_limits, -math.pi)
        hi = np.where(np.isfinite(model.upper_limits), model.upper_limits, math.pi)
        ranks = [np.linalg.matrix_rank(pin.computeFrameJacobian(
            model.model, model.data, rng.uniform(lo, hi), self._fid, _WORLD)[: self.m])
            for _ in range(4)]
        if max(ranks) < self.m:
            raise ValueError(
                f"a {self.m}-D curve needs '{self.frame}' to move in {self.m} directions, and "
                f'it moves in {max(ranks)} (its Jacobian at four configurations): give a planar '
                'curve (a 2-entry curve.center, in the base x-y plane)'
            )

    def _check_reach(self, model: RobotModel) -> None:
        """Refuse a curve with points beyond the frame's reach (as potential.target is)."""
        origin, reach = _reach(model, self._fid)
        pts = self.points(72)
        d = np.linalg.norm(pts[:, : self.m] - origin[: self.m], axis=1)
        if d.max() > reach:
            raise ValueError(
                f'the curve (curve.center {self.center[: self.m].tolist()}) runs {d.max():.4g} m '
                f"from the arm's first joint, beyond the reach of '{self.frame}' "
                f'({reach:.4g} m, its links laid end to end): out of reach'
            )

    @classmethod
    def circle(cls, model, center, radius, normal=(0.0, 0.0, 1.0), gain=1.0, sense=1,
               frame=None, **posture):
        """Make a circle of centre ``center`` (2: planar, 3: in space) and ``radius`` [m]."""
        return cls(model, 'circle', center, normal, radius=radius, gain=gain, sense=sense,
                   frame=frame, **posture)

    @classmethod
    def ellipse(cls, model, center, axes, major=(1.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
                gain=1.0, sense=1, frame=None, **posture):
        """Make an ellipse of semi-axes ``axes`` = (A along ``major``, B across it) [m]."""
        return cls(model, 'ellipse', center, normal, axes=axes, major=major, gain=gain,
                   sense=sense, frame=frame, **posture)

    def check(self, model: RobotModel) -> None:
        if model.n != self.n:
            raise ValueError(
                f'the curve field was built for {self.n} joints, the model has {model.n}'
            )

    # -- task space
    def _x3(self, x) -> np.ndarray:
        """Return the task position x (m entries) as 3 (z = 0 in the plane)."""
        x = np.asarray(x, dtype=float)
        return np.array([x[0], x[1], 0.0]) if self.m == 2 else np.array(x[:3])

    def _direction(self, x) -> tuple[np.ndarray, int]:
        """Return (v(x) in 3-D, flag) at a task position; the jet stays in self._jet."""
        v = np.empty(3)
        flag = kernels.direction(self._P, *self._spline, self._x3(x), v, self._jet)
        return v, flag

    def task_direction(self, x) -> np.ndarray:
        """Return v(x), the guiding field at the task position x (m entries)."""
        return self._direction(x)[0][: self.m]

    def task_jacobian(self, x) -> np.ndarray:
        """Return dv/dx at the task position x (m x m): column j is dv/dx times e_j."""
        flag = self._direction(x)[1]
        out = np.empty((self.m, 3))  # row j: (dv/dx) e_j
        for j, e in enumerate(np.eye(self.m)):
            kernels.dv_times(self._P, self._jet, flag, e, out[j])
        return out[:, : self.m].T

    def distance(self, x) -> float:
        """Return the distance from the task position x to the curve [m] (ellipse: approximate)."""
        if self.shape == 'path':
            return self._path.distance(self._x3(x))
        d = self._x3(x) - self.center
        s = float(self.normal @ d)
        if self.shape == 'circle':
            return math.hypot(float(np.linalg.norm(d - s * self.normal)) - self.radius, s)
        (A, B), a, b = self.axes, self.major, self.minor
        xi, eta = float(a @ d), float(b @ d)
        theta = np.linspace(0.0, 2.0 * math.pi, 721)
        return float(np.sqrt(np.min((A * np.cos(theta) - xi) ** 2 + (B * np.sin(theta) - eta) ** 2)
                             + s * s))

    def points(self, count: int = 361) -> np.ndarray:
        """Return ``count`` points of the curve in the base frame (count x 3), for drawing."""
        if self.shape == 'path':
            return self._path.points(count)
        theta = np.linspace(0.0, 2.0 * math.pi, count)
        if self.shape == 'circle':
            a = np.cross(self.normal, [1.0, 0.0, 0.0])
            if np.linalg.norm(a) < 1e-9:
                a = np.cross(self.normal, [0.0, 1.0, 0.0])
            a = a / np.linalg.norm(a)
            b = np.cross(self.normal, a)
            A = B = self.radius
        else:
            (A, B), a, b = self.axes, self.major, self.minor
        return self.center + np.outer(A * np.cos(theta), a) + np.outer(B * np.sin(theta), b)

    # -- the field on the joints
    def _parts(self, model, q):
        """
        Return w(q) and what its derivative reuses (J, the flag of v), the rest in the scratch.

        With lambda = Lambda v and mu = Lambda J z (the posture's task part), nu = lambda - mu
        and u = Y nu, w = u + z (= Y Lambda v + N z): kernels.lift.
        """
        pin.computeJointJacobians(model.model, model.data, q)
        x = pin.updateFramePlacement(model.model, model.data, self._fid).translation
        J = pin.getFrameJacobian(model.model, model.data, self._fid, _WORLD)[: self.m]
        w, flag = kernels.lift(self._P, *self._spline, J, model.inverse_mass_matrix(q), x, q,
                               self._pg_rest, self._Y, self._Lam, self._nu, self._u, self._v,
                               self._jet)
        return w, (J, flag)

    def w(self, model, q):
        return self._parts(model, q)[0]

    def _g_derivative(self, model, q, parts, w, delta, g_delta, J_delta=None, coriolis=False):
        """
        Return g D_delta w (D: the derivative along delta at q), exactly; + C(q, delta) w if asked.

        With D g = C + C' (Pinocchio's C, dM/dt = C + C'), D(g^-1) = -g^-1 (D g) g^-1,
        D J = Jdot(q, delta) and D v = (dv/dx) J delta, the product rule on w = Y nu + z gives

          R = Jdot' nu - (D g) u,   K = D v - Jdot w - Y' R + k_n J delta,
          g D_delta w = R + J' Lambda K - k_n g delta,

        (D z = -k_n delta, and A D(nu) = K: the derivative of A nu = v - J z, A = J Y).
        ``g_delta`` is g delta, ``J_delta`` J delta if known (J w = v). kernels.lift_rate.
        """
        J, flag = parts
        C, Jdot = model.coriolis_matrix_and_frame_rate(q, delta, self._fid)
        return kernels.lift_rate(self._P, self._jet, flag, J, self._Y, self._Lam, self._nu,
                                 self._u, w, C, Jdot, J.dot(delta) if J_delta is None else J_delta,
                                 g_delta, coriolis)

    def evaluate(self, model, q, M):
        w, parts = self._parts(model, q)
        gw = M.dot(w)
        # g nabla_w w = g D_w w + g Gamma(w, w), g Gamma(w, w) = C(q, w) w (Pinocchio's C: C v is
        # the Coriolis torque of v); J w = v exactly, so J delta is v.
        return w, gw, None, self._g_derivative(model, q, parts, w, w, gw, self._v, True)

    def _g_columns(self, model, q, M):
        """Return the columns g D_(e_j) w of g dw/dq, from lift_rate directly (M = g(q))."""
        w, parts = self._parts(model, q)  # the lift's scratch at q, which lift_rate reads
        return [self._g_derivative(model, q, parts, w, e, M[j])  # M symmetric: row j is g e_j
                for j, e in enumerate(np.eye(model.n))]

    def _g_jacobian(self, model, q, M):
        """Return g dw/dq as it comes (CurveField.killing_form's), with no g^-1 and then g."""
        return np.column_stack(self._g_columns(model, q, M))

    def jacobian(self, model, q):
        """Return dw/dq exactly, column j the derivative along e_j."""
        M, Minv = model.mass_matrix(q), model.inverse_mass_matrix(q)
        return np.column_stack([Minv.dot(c) for c in self._g_columns(model, q, M)])

    def __repr__(self):
        what = (f'radius={self.radius}' if self.shape == 'circle'
                else f'{len(self._path.knots) - self.closed} points, closed={self.closed}, '
                f'length={self._path.length:.4g}' if self.shape == 'path'
                else f'axes={list(self.axes)}, major={self.major.tolist()}')
        return (f'TaskCurveField.{self.shape}(center={self.center[: self.m].tolist()}, {what}, '
                f'normal={self.normal.tolist()}, gain={self.gain}, sense={int(self.sense)}'
                + (f', posture_gain={self.posture_gain}' if self.posture_gain else '') + ')')
