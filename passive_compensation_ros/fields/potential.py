"""Potential fields (paper Section V, eq. 14-15): U(q) and the field w = -g^-1 dU it implies."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .base import _finite_vector, _positive, CurveField
from ..model.robot import RobotModel


class TaskSpaceQuadratic:
    """U(q) = 1/2 (x(q) - x*)' K (x(q) - x*) on the first len(x*) tip coordinates (x, y[, z])."""

    def __init__(self, K: np.ndarray, target: np.ndarray):
        self.K = np.array(K, dtype=float)
        self.target = np.array(target, dtype=float)
        self.m = self.target.size

    def error(self, model, q):
        return model.tip_position(q)[: self.m] - self.target

    def value(self, model, q):
        e = self.error(model, q)
        return 0.5 * float(e.dot(self.K.dot(e)))

    def gradient(self, model, q):
        return self.gradient_parts(model, q)[0]

    def gradient_parts(self, model, q):
        """Return (dU = J' K e, (J, K e)) from one kinematics pass (for hessian_vector)."""
        x, J = model.tip_kinematics(q)
        m = self.m
        J = J[:m]
        Ke = self.K.dot(x[:m] - self.target)
        return J.T.dot(Ke), (J, Ke)

    def hessian_vector(self, model, q, v, parts, dJ=None):
        """
        H v = J' K J v + (dJ/dt along v)' K e, with (J, K e) of gradient_parts at this q.

        ``dJ``: the tip's dJ/dt along v (6 x n) if known.
        """
        J, Ke = parts
        dJ = model.tip_jacobian_derivative(q, v) if dJ is None else dJ
        return J.T.dot(self.K.dot(J.dot(v))) + dJ[: self.m].T.dot(Ke)

    def hessian(self, model, q):
        """
        Return d^2U/dq^2 = J' K J + sum_a (K e)_a d^2 x_a/dq^2.

        Column k of the second term is (dJ/dq^k)' K e, and dJ/dq^k is the Jacobian time variation
        along e_k.
        """
        e = self.error(model, q)
        J = model.tip_jacobian(q)[: self.m]
        Ke = self.K @ e
        H = J.T @ self.K @ J
        eye = np.eye(model.n)
        for k in range(model.n):
            H[:, k] += model.tip_jacobian_derivative(q, eye[k])[: self.m].T @ Ke
        return 0.5 * (H + H.T)


class JointSpaceQuadratic:
    """U(q) = 1/2 (q - q*)' K (q - q*): works for any number of joints."""

    def __init__(self, K: np.ndarray, q_star: np.ndarray):
        self.K = np.array(K, dtype=float)
        self.q_star = np.array(q_star, dtype=float)

    def value(self, model, q):
        e = q - self.q_star
        return 0.5 * float(e @ self.K @ e)

    def gradient(self, model, q):
        return self.K @ (q - self.q_star)

    def gradient_parts(self, model, q):
        return self.K.dot(q - self.q_star), None

    def hessian_vector(self, model, q, v, parts, dJ=None):
        return self.K.dot(v)

    def hessian(self, model, q):
        return self.K.copy()


class PotentialField(CurveField):
    """
    w = g^{-1} dU, eq. (15); the controller then applies tau = tau_a - dU, eq. (14).

    ``model`` is the controller's own model: it defines g, hence both w and the Section V
    Hessian condition d^2U/dq^2 (q*) = mu g(q*).
    """

    has_potential = True

    def __init__(self, potential, n: int, description: str = 'potential', q_star=None, mu=None):
        self.potential = potential
        self.n = n
        self.description = description
        self.q_star = None if q_star is None else np.array(q_star, dtype=float)
        self.mu = mu

    # -- constructors
    @classmethod
    def task_space_quadratic(
        cls, model: RobotModel, target, mu: float = 1.0, q_guess=None
    ) -> 'PotentialField':
        """
        Make the tip-distance potential of Section VI, for any arm with n >= len(target).

        Quadratic in the tip's distance from ``target`` ([x, y] or [x, y, z]) with stiffness
        K = mu (J g^-1 J')^-1 at a minimum q* (x(q*) = target): mu times the task-space inertia.
        Then d^2U/dq^2 (q*) = J' K J = mu g P, P = g^-1 J' (J g^-1 J')^-1 J the dynamically
        consistent projector on the task directions: mu g itself when J is square (Section VI's
        K = mu J^-T g J^-1), and mu g on the task directions, 0 across them, on a redundant arm
        (m < n). There the minima form a self-motion manifold; U is flat along it, w = g^-1 dU
        vanishes on it, and footnote 1's switch-off leaves the arm coasting along it, passive.

        q* solves x(q*) = target from ``q_guess`` (least-squares Newton steps; for the two-link
        arm the default is the elbow with q2 > 0).
        """
        mu = _positive('potential.mu', mu)
        target = _finite_vector('potential.target', target)
        n = model.n
        if target.size not in (2, 3) or target.size > n:
            raise ValueError(
                f'potential.target has {target.size} coordinates but the model has {n} joints: a '
                'task-space quadratic needs 2 (x, y) or 3 (x, y, z) coordinates, at most one per '
                'joint; use potential.space: joint (PotentialField.joint_space_quadratic)'
            )
        q_star = _inverse_kinematics(model, target, q_guess)
        J = model.tip_jacobian(q_star)[: target.size]
        A = J @ np.linalg.solve(model.mass_matrix(q_star), J.T)  # J g^-1 J'
        if np.linalg.cond(A) > 1e12:
            raise ValueError(
                f'the tip Jacobian is singular at the minimum q* = {q_star.tolist()}: '
                'choose a target inside the workspace, away from a singularity'
            )
        K = mu * np.linalg.inv(A)
        K = 0.5 * (K + K.T)
        return cls(
            TaskSpaceQuadratic(K, target),
            n,
            f'task_space_quadratic(target={target.tolist()}, mu={mu})',
            q_star,
            mu,
        )

    @classmethod
    def joint_space_quadratic(cls, model: RobotModel, q_star, mu: float = 1.0) -> 'PotentialField':
        """U = 1/2 mu (q - q*)' M(q*) (q - q*): Hessian mu g(q*) at its minimum, for any n."""
        mu = _positive('potential.mu', mu)
        q_star = _finite_vector('potential.q_star', q_star, model.n)
        return cls(
            JointSpaceQuadratic(mu * model.mass_matrix(q_star), q_star),
            model.n,
            f'joint_space_quadratic(q_star={q_star.tolist()}, mu={mu})',
            q_star,
            mu,
        )

    def check(self, model: RobotModel) -> None:
        if model.n != self.n:
            raise ValueError(
                f'the potential was built for {self.n} joints but the model has {model.n}'
            )

    # -- the field
    def U(self, model, q):
        return self.potential.value(model, q)

    def dU(self, model, q):
        return self.potential.gradient(model, q)

    def w(self, model, q):
        return model.inverse_mass_times(q, self.potential.gradient(model, q))

    def jacobian(self, model, q):
        """Return dw/dq = M^-1 (H - B), B = d(M(q) w)/dq with w fixed (RNEA derivative)."""
        return np.linalg.solve(model.mass_matrix(q), self.metric_jacobian(model, q))

    def metric_jacobian(self, model, q, w=None):
        """Return g dw/dq = H - B (no solve), at w = w(q) if given."""
        w = self.w(model, q) if w is None else w
        zero = np.zeros(model.n)
        dtau_dq, _, _ = pin.computeRNEADerivatives(model._model0, model._data0, q, zero, w)
        return self.potential.hessian(model, q) - dtau_dq

    def evaluate(self, model, q, M):
        dU, parts = self.potential.gradient_parts(model, q)
        w = model.inverse_mass_times(q, dU)  # (15)
        # g nabla_w w = H w - Gamma^l_jk dU_l w^k (Section V), and Gamma^l_jk dU_l w^k
        # = 1/2 d(w' g w)/dq^j with w frozen = C(q, w)' w for any C with C w = Gamma(w, w),
        # C + C' = dM/dt.
        # C and the tip's dJ/dt in one pass (a joint-space U does not read dJ)
        C, dJ = model.coriolis_matrix_and_frame_rate(q, w, model.tip_frame_id)
        return w, dU, dU, self.potential.hessian_vector(model, q, w, parts, dJ) - w.dot(C)

    def __repr__(self):
        return f'PotentialField.{self.description}'


def _inverse_kinematics(model: RobotModel, target: np.ndarray, q_guess=None) -> np.ndarray:
    """Solve x(q) = target by Newton (square case) from q_guess or a closed-form two-link start."""
    m = target.size
    if q_guess is not None:
        q = _finite_vector('potential.q_guess', q_guess, model.n)
    elif getattr(model, 'two_link_parameters', None) is not None:
        p = model.two_link_parameters
        c2 = (target @ target - p.l1**2 - p.l2**2) / (2 * p.l1 * p.l2)
        if abs(c2) > 1.0:
            raise ValueError(f"potential.target {target.tolist()} is out of the arm's reach")
        q2 = math.acos(c2)  # elbow q2 > 0
        q1 = math.atan2(target[1], target[0]) - math.atan2(
            p.l2 * math.sin(q2), p.l1 + p.l2 * math.cos(q2)
        )
        q = np.array([q1, q2])
    else:
        q = (
            0.5 * (np.clip(model.lower_limits, -1.0, 0.0) + np.clip(model.upper_limits, 0.0, 1.0))
            + 0.1
        )
    for _ in range(100):
        e = model.tip_position(q)[:m] - target
        if np.linalg.norm(e) < 1e-13:
            return q
        J = model.tip_jacobian(q)[:m]
        q = q - np.linalg.lstsq(J, e, rcond=None)[0]
    raise ValueError(
        f'could not find a configuration whose tip is at {target.tolist()} '
        '(out of reach? give potential.q_guess)'
    )
