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

from .base import _finite_vector, _positive, CurveField
from .path import PathSpline
from ..model.robot import RobotModel

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Within this fraction of the radius of the circle's axis, v = 0 (it is undefined on the axis).
AXIS_FRACTION = 1e-3


def _cross(a, b) -> list:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _waypoints(points, dimension) -> np.ndarray:
    """Return curve.points (flat x, y[, z] of each waypoint) as a (N x dimension) array."""
    if dimension not in (2, 3):
        raise ValueError(f'curve.dimension must be 2 (x, y) or 3 (x, y, z), got {dimension!r}')
    p = np.asarray(list(points), dtype=float)
    if p.size == 0 or p.size % dimension:
        raise ValueError(f'curve.points must hold {dimension} numbers per waypoint '
                         f'(curve.dimension), got {p.size}')
    return p.reshape(-1, dimension)


def _inverse(A: np.ndarray) -> np.ndarray:
    """Return the inverse of a 2 x 2 or 3 x 3 matrix by its adjugate (A symmetric definite)."""
    if A.shape == (2, 2):
        (a, b), (c, d) = A.tolist()
        det = a * d - b * c
        return np.array([[d, -b], [-c, a]]) / det
    (a, b, c), (d, e, f), (g, h, i) = A.tolist()
    co = [[e * i - f * h, c * h - b * i, b * f - c * e],
          [f * g - d * i, a * i - c * g, c * d - a * f],
          [d * h - e * g, b * g - a * h, a * e - b * d]]
    det = a * co[0][0] + b * co[1][0] + c * co[2][0]
    return np.array(co) / det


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
    """A circle or an ellipse of the tip frame's position, lifted to the joints (module text)."""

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
        self._c, self._n = self.center.tolist(), self.normal.tolist()
        if shape == 'ellipse':
            self._a, self._b = self.major.tolist(), self.minor.tolist()
        self.frame = frame or model.tip_frame
        if not model.model.existFrame(self.frame):
            raise ValueError(f"curve frame '{self.frame}' is not in the model")
        self._fid = model.model.getFrameId(self.frame)
        self._check_reach(model)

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
        x = np.asarray(x, dtype=float)
        return np.append(x[:2], 0.0) if self.m == 2 else x[:3]

    def task_direction(self, x) -> np.ndarray:
        """Return v(x), the guiding field at the task position x (m entries)."""
        return np.array(self._direction(self._x3(x))[0][: self.m])

    def task_jacobian(self, x) -> np.ndarray:
        """Return dv/dx at the task position x (m x m): column j is dv/dx times e_j."""
        v, jet = self._direction(self._x3(x))
        eye = np.eye(3)[: self.m]
        return np.column_stack([self._dv_times(jet, e)[: self.m] for e in eye])

    def _direction(self, x3):
        """
        Return (v, jet) in 3-D at x3: v as a list, jet what dv/dx times a vector needs.

        Python floats: a numpy call costs ~1 us here, and dv/dx is only ever needed times one
        vector (J delta), so the 3 x 3 matrix is never formed.
        """
        n, k, sigma = self._n, self.gain, self.sense
        if self.shape == 'path':
            return self._path.direction(x3, sigma, k)
        d = [a - b for a, b in zip(x3.tolist(), self._c)]
        s = n[0] * d[0] + n[1] * d[1] + n[2] * d[2]
        if self.shape == 'circle':
            dp = [d[0] - s * n[0], d[1] - s * n[1], d[2] - s * n[2]]
            rho = math.sqrt(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2])
            if rho < AXIS_FRACTION * self.radius:
                return [0.0, 0.0, 0.0], None
            u = [dp[0] / rho, dp[1] / rho, dp[2] / rho]
            e = rho - self.radius
            t = _cross(n, u)
            return [sigma * t[i] - k * (e * u[i] + s * n[i]) for i in range(3)], (u, rho, e)
        (A, B), a, b = self.axes, self._a, self._b
        xi = a[0] * d[0] + a[1] * d[1] + a[2] * d[2]
        eta = b[0] * d[0] + b[1] * d[1] + b[2] * d[2]
        phi = (xi / A) ** 2 + (eta / B) ** 2 - 1.0
        grad = [2.0 * (xi / A**2 * a[i] + eta / B**2 * b[i]) for i in range(3)]
        t = _cross(n, grad)
        return [sigma * t[i] - k * phi * grad[i] - k * s * n[i] for i in range(3)], (grad, phi)

    def _dv_times(self, jet, x) -> list:
        """
        Return (dv/dx) x for a task vector x (m or 3 entries): 3 entries.

        Circle, with du/dx = (P_n - u u') / rho and dt/dx = [n]x du/dx:
          dv/dx x = sigma n x (du x) - k [u (u.x) + (rho - r) du x + n (n.x)].
        Ellipse, with H = d^2 phi/dx^2 = 2 (a a' / A^2 + b b' / B^2):
          dv/dx x = sigma n x (H x) - k [grad (grad.x) + phi H x + n (n.x)].
        """
        if jet is None:  # on the circle's axis, where v = 0 around it
            return [0.0, 0.0, 0.0]
        x = list(x) + [0.0] * (3 - len(x))
        n, k, sigma = self._n, self.gain, self.sense
        if self.shape == 'path':
            return self._path.dv_times(jet, x, sigma, k)
        nx = n[0] * x[0] + n[1] * x[1] + n[2] * x[2]
        if self.shape == 'circle':
            u, rho, e = jet
            ux = u[0] * x[0] + u[1] * x[1] + u[2] * x[2]
            dx = [(x[i] - n[i] * nx - u[i] * ux) / rho for i in range(3)]  # (du/dx) x
            t = _cross(n, dx)
            return [sigma * t[i] - k * (u[i] * ux + e * dx[i] + n[i] * nx) for i in range(3)]
        grad, phi = jet
        (A, B), a, b = self.axes, self._a, self._b
        ax = (a[0] * x[0] + a[1] * x[1] + a[2] * x[2]) / A**2
        bx = (b[0] * x[0] + b[1] * x[1] + b[2] * x[2]) / B**2
        Hx = [2.0 * (a[i] * ax + b[i] * bx) for i in range(3)]
        gx = grad[0] * x[0] + grad[1] * x[1] + grad[2] * x[2]
        t = _cross(n, Hx)
        return [sigma * t[i] - k * (grad[i] * gx + phi * Hx[i] + n[i] * nx) for i in range(3)]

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
    def _parts(self, model, q, M):
        pin.computeJointJacobians(model.model, model.data, q)
        x = pin.updateFramePlacement(model.model, model.data, self._fid).translation
        J = pin.getFrameJacobian(model.model, model.data, self._fid, _WORLD)[: self.m].copy()
        Minv = model.inverse_mass_matrix(q)  # g^-1, used in Y and in its derivative
        Y = Minv @ J.T  # g^-1 J'
        Ainv = _inverse(J @ Y)  # Lambda = (J g^-1 J')^-1
        v3, jet = self._direction(self._x3(x))
        lam = Ainv @ v3[: self.m]
        w = w_t = Y @ lam
        z = mu = y = None
        if self.posture_gain:
            z = -self.posture_gain * (q - self.q_rest)
            mu = Ainv @ (J @ z)
            y = Y @ mu
            w = w_t + z - y
        return w, (J, Y, Ainv, jet, lam, w_t, z, mu, y)

    def w(self, model, q):
        return self._parts(model, q, model.mass_matrix(q))[0]

    def _g_derivative(self, model, q, M, parts, delta):
        """
        Return g D_delta w (D: the derivative along delta at q), exactly, by vector products.

        With w_t = Y lambda: D(Y) lambda = g^-1 r, r = Jdot' lambda - (D g) w_t, and
        D(A) lambda = Jdot w_t + Y' r, so g D w_t = r + J' A^-1 (D v - D(A) lambda). The posture
        part N z = z - Y mu the same way, with mu = A^-1 J z and y = Y mu in place of lambda
        and w_t: g D(Y mu) = r_mu + J' D mu, D mu = A^-1 (Jdot z + J D z - Jdot y - Y' r_mu),
        D z = -k_n delta.
        """
        J, Y, Ainv, jet, lam, w_t, z, mu, y = parts
        C = model.coriolis_matrix(q, delta)
        Dg = C + C.T  # D g = C + C' (dM/dt = C + C')
        pin.computeJointJacobiansTimeVariation(model.model, model.data, q, delta)
        pin.updateFramePlacement(model.model, model.data, self._fid)
        Jdot = pin.getFrameJacobianTimeVariation(model.model, model.data, self._fid, _WORLD)
        Jdot = Jdot[: self.m]
        Jd = J @ delta
        r = Jdot.T @ lam - Dg @ w_t
        Dv = np.array(self._dv_times(jet, Jd.tolist())[: self.m])  # D v = (dv/dx) J delta
        Dlam = Dv - Jdot @ w_t - Y.T @ r  # A D lambda, A^-1 applied below
        if z is None:
            return r + J.T @ (Ainv @ Dlam)
        pg = self.posture_gain
        r_mu = Jdot.T @ mu - Dg @ y
        Dmu = Jdot @ (z - y) - pg * Jd - Y.T @ r_mu
        return (r - r_mu) + J.T @ (Ainv @ (Dlam - Dmu)) - pg * (M @ delta)

    def evaluate(self, model, q, M):
        w, parts = self._parts(model, q, M)
        gw = M @ w
        # g nabla_w w = g D_w w + g Gamma(w, w), g Gamma(w, w) = C(q, w) w (RNEA, no gravity).
        g_nww = self._g_derivative(model, q, M, parts, w) + model.coriolis(q, w)
        return w, gw, None, g_nww

    def jacobian(self, model, q):
        """Return dw/dq exactly, column j the derivative along e_j."""
        M = model.mass_matrix(q)
        _, parts = self._parts(model, q, M)
        Minv = model.inverse_mass_matrix(q)
        return np.column_stack(
            [Minv @ self._g_derivative(model, q, M, parts, e) for e in np.eye(model.n)]
        )

    def __repr__(self):
        what = (f'radius={self.radius}' if self.shape == 'circle'
                else f'{len(self._path.spline.x) - self.closed} points, closed={self.closed}, '
                f'length={self._path.length:.4g}' if self.shape == 'path'
                else f'axes={list(self.axes)}, major={self.major.tolist()}')
        return (f'TaskCurveField.{self.shape}(center={self.center[: self.m].tolist()}, {what}, '
                f'normal={self.normal.tolist()}, gain={self.gain}, sense={int(self.sense)}'
                + (f', posture_gain={self.posture_gain}' if self.posture_gain else '') + ')')
