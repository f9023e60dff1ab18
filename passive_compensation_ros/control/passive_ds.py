"""
Passive DS (Kronander and Billard, 2016) on our task-space fields: the third controller (ROS-free).

A desired task-space velocity f(x) (a curve's guiding field, or a target's f = -gamma (x - x*))
is tracked by a damping about it, mapped to the joints with J' (tip frame, base axes):

  F = -D(x) (xdot - f(x)),   D = lambda_2 I + (lambda_1 - lambda_2) e e',   e = f / |f|
  tau = J' F - d_n N qdot - beta k_p N (q - q_rest) + G(q),   N = I - J+ J,   J+ = J' (J J')^-1

D's first eigenvector is along f (eigenvalue lambda_1), the others across it (lambda_2), so
F = -D xdot + lambda_1 f: it damps the velocity across f (and along f, towards |f|). The null-space
damping d_n (a redundant arm's self-motion, which F does not see) is passive: N is an orthogonal
projector. The posture spring k_p (a redundant arm's self-motion drifts to the joint limits
without one) is not conservative once projected: it is paid from the tank with f_r. With
f = f_c + f_r, f_c = -grad V_c its conservative part (a target's f is all f_c; a
curve's is all f_r), the controller's power is

  <qdot, tau - G> = -xdot' D xdot - d_n |N qdot|^2 - lambda_1 dV_c/dt + lambda_1 xdot' f_r.

The last term may add energy; it is paid from a tank s, s' = alpha xdot' D xdot - beta lambda_1
xdot' f_r, so that W = U_k + lambda_1 V_c + s never rises beyond the external work: alpha in
[0, 1] fills the tank with the damping's power until it holds s_max, beta in [0, 1] lets f_r drain
it only down to s_min.

Sampled, with the command held (zero-order hold), the tank is this controller's energy account: at
each sample it gives up exactly the work the held command did on the arm over the interval,
A_k = tau_k . (q_k+1 - q_k) - (V(q_k+1) - V(q_k)) (the gravity compensation's exact share taken
out), less the conservative part's storage change:

  s_k+1 = min(s_max, s_k - A_k - lambda_1 (V_c(x_k+1) - V_c(x_k)))

(alpha = 1 below s_max: the damping's dissipation -xdot' D xdot h is in -A_k; the cap is alpha's
switch-off). So W = U_k + lambda_1 V_c + s changes by what a full tank lets go and by nothing else:
the sampling's errors, the torque limit's scaling and a held f_r are all paid from the tank.
beta is chosen before the command from the interval's predicted work of f_r (and the posture),
h tau_r . qdot + 1/2 h^2 tau_r' M^-1 tau_r; what the prediction misses can leave s below s_min for
a sample (``deficit`` if below 0).
Unlike K&B, a full tank discards what comes in instead of switching f_r off: the tracking goes on.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .passive import per_joint_limits
from ..floats import over

#: |f| [m/s] below which D is lambda_1 I (e is undefined at f = 0: a target reached).
F_MIN = 1e-9


class DSField:
    """
    f(x) on the tip's task coordinates (m = 2 planar or 3), and V_c of its conservative part.

    ``curve``: a TaskCurveField, f = speed v(x) (all of it non-conservative: a limit cycle);
    ``target``: x*, f = -gamma (x - x*) = -grad V_c, V_c = gamma / 2 |x - x*|^2.
    """

    def __init__(self, *, curve=None, speed: float = 0.1, target=None, gamma: float = 1.0):
        if (curve is None) == (target is None):
            raise ValueError('passive DS: give a curve or a target')
        self.curve, self.speed, self.gamma = curve, float(speed), float(gamma)
        self.target = None if target is None else np.asarray(target, dtype=float)
        self.m = curve.m if curve is not None else self.target.size
        self.conservative = curve is None

    def f(self, x: np.ndarray) -> np.ndarray:
        """Return the desired velocity at x [m/s] (x: m task coordinates)."""
        if self.curve is not None:
            return self.speed * self.curve.task_direction(x)
        return -self.gamma * (x - self.target)

    def V_c(self, x: np.ndarray) -> float:
        """Return V_c at x [m^2/s], the potential of f's conservative part (0 for a curve)."""
        if self.curve is not None:
            return 0.0
        d = x - self.target
        return 0.5 * self.gamma * float(d @ d)

    def distance(self, x: np.ndarray) -> float:
        """Return the distance to the curve or the target [m]."""
        if self.curve is not None:
            return self.curve.distance(x)
        return float(np.linalg.norm(x - self.target))

    def __repr__(self):
        if self.curve is not None:
            return f'DSField({self.curve!r}, speed={self.speed:g} m/s)'
        return f'DSField(target={self.target.tolist()}, gamma={self.gamma:g}/s)'


class DSTerms(NamedTuple):
    """One command of SampledPassiveDS and what it was made of."""

    tau: np.ndarray  # the command, gravity compensation included
    x: np.ndarray  # tip position (m coordinates)
    f: np.ndarray  # f(x)
    xdot: np.ndarray
    beta: float  # the share of f_r commanded (1: all)
    damping_power: float  # <qdot, tau_d> of the damping terms (<= 0)
    nonconservative_power: float  # beta (lambda_1 xdot' f_r + the posture's power)
    stored: float  # lambda_1 V_c(x)
    limited: bool


class Kinematics(NamedTuple):
    """What the law needs of a state, computed once: the tip x, J (m x n), xdot = J qdot, f(x)."""

    x: np.ndarray
    J: np.ndarray
    xdot: np.ndarray
    f: np.ndarray
    N: np.ndarray | None  # I - J+ J, the null space's projector (None: n = m)
    posture: np.ndarray | None  # -k_p N (q - q_rest), or None


class PassiveDS:
    """The law of the module docstring at one state; ``SampledPassiveDS`` adds the tank."""

    def __init__(self, model, field: DSField, lambda1: float, lambda2: float,
                 null_damping: float = 0.0, torque_limit=None, posture_stiffness: float = 0.0,
                 q_rest=None):
        for name, v, least in (('ds.lambda1', lambda1, 0.0), ('ds.lambda2', lambda2, None),
                               ('ds.null_damping', null_damping, None),
                               ('ds.posture_stiffness', posture_stiffness, None)):
            if not (math.isfinite(v) and v >= 0.0 and (least is None or v > least)):
                bound = '> 0' if least is not None else '>= 0'
                raise ValueError(f'{name} must be a finite number {bound}, got {v!r}')
        self.model, self.field = model, field
        self.lambda1, self.lambda2 = float(lambda1), float(lambda2)
        self.null_damping = float(null_damping)
        self.posture_stiffness = float(posture_stiffness)
        self.q_rest = np.zeros(model.n) if q_rest is None or not len(q_rest) else np.asarray(
            q_rest, dtype=float)
        if self.q_rest.shape != (model.n,):
            raise ValueError(f'curve.q_rest must have {model.n} entries, got {self.q_rest.size}')
        self.redundant = model.n > field.m
        self.torque_limits = per_joint_limits(torque_limit, model.n)
        self.m = field.m

    def kinematics(self, q: np.ndarray, qdot: np.ndarray) -> Kinematics:
        x3, J3 = self.model.tip_kinematics(q)
        x, J = x3[: self.m], J3[: self.m]
        N = posture = None
        if self.redundant and (self.null_damping or self.posture_stiffness):
            N = np.eye(self.model.n) - J.T @ np.linalg.solve(J @ J.T, J)  # I - J+ J
            if self.posture_stiffness:
                posture = -self.posture_stiffness * (N @ (q - self.q_rest))
        return Kinematics(x, J, J @ qdot, self.field.f(x), N, posture)

    def torque(self, qdot: np.ndarray, k: Kinematics, beta: float = 1.0):
        """Return (tau without G, tau_d: the damping terms' part of it, limited)."""
        J, xdot, f = k.J, k.xdot, k.f
        nf = float(np.linalg.norm(f))
        l1, l2 = self.lambda1, self.lambda2
        if nf > F_MIN:
            e = f / nf
            Dx = l2 * xdot + (l1 - l2) * float(e @ xdot) * e  # D xdot
        else:
            Dx = l1 * xdot
        # F = -D xdot + lambda_1 (f_c + beta f_r): a curve's f is all f_r, a target's all f_c
        drive = l1 * (f if self.field.conservative else beta * f)
        tau_d = -(J.T @ Dx)
        if k.N is not None and self.null_damping:
            tau_d = tau_d - self.null_damping * (k.N @ qdot)
        tau = tau_d + J.T @ drive
        if k.posture is not None:
            tau = tau + beta * k.posture
        limited = False
        if self.torque_limits is not None and (r := over(tau.tolist(), self.torque_limits)) > 1:
            tau, tau_d, limited = tau / r, tau_d / r, True
        return tau, tau_d, limited


class SampledPassiveDS:
    """
    PassiveDS with its tank, in a sampled loop (the module docstring's account).

    ``tank_max``, ``tank_min``, ``tank_initial``: s_max, s_min, s(0) [J]; ``period``: the
    interval the first command's beta is predicted over (later ones: the last interval).
    """

    def __init__(self, law: PassiveDS, tank_max: float = 1.0, tank_min: float = 0.0,
                 tank_initial: float = 0.5, period: float = 1e-3):
        self.law = law
        self.period = float(period)  # h of the first command's prediction [s]
        self.tank_max, self.tank_min = _bounds(tank_max, tank_min)
        if not (self.tank_min <= tank_initial <= self.tank_max):
            raise ValueError(f'ds.tank_initial must lie in [ds.tank_min, ds.tank_max] = '
                             f'[{tank_min:g}, {tank_max:g}], got {tank_initial!r}')
        self.tank = float(tank_initial)
        self.discarded = 0.0  # what a full tank let go [J]
        self._prev = None  # (t, q, tau sent, stored, V)
        self._h = None

    def configure(self, law: PassiveDS | None = None, tank_max=None, tank_min=None) -> None:
        """
        Set a new law or tank bounds (checked before either changes).

        The level stays, but for what a lower ``tank_max`` no longer holds: that is let go
        (``discarded``), as what comes into a full tank is.
        """
        hi, lo = _bounds(self.tank_max if tank_max is None else tank_max,
                         self.tank_min if tank_min is None else tank_min)
        self.tank_max, self.tank_min = hi, lo
        if self.tank > hi:
            self.discarded += self.tank - hi
            self.tank = hi
        if law is not None:
            self.law = law

    @property
    def deficit(self) -> float:
        """Return what the tank owes [J] (> 0 when a prediction missed and it went below 0)."""
        return max(0.0, -self.tank)

    def restart(self) -> None:
        """Forget the last sample: the next interval is not this controller's (not accounted)."""
        self._prev = None

    def limit_hold(self, q: np.ndarray) -> np.ndarray:
        """Return the command beyond the joint limits: gravity compensation only (restart())."""
        self.restart()
        return self.law.model.gravity_torque(q)

    def command(self, t: float, q, qdot, applied=None) -> DSTerms:
        """
        Return the command for the sample at t [s], after the tank paid the last interval.

        ``applied``: the actuator torque the robot applied over the interval that ends at t (a
        JointState's effort); None = the last command.
        """
        law = self.law
        model = law.model
        q, qdot, t = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float), float(t)
        if not (np.isfinite(q).all() and np.isfinite(qdot).all()):
            raise ValueError(f'non-finite state q={q.tolist()}, qdot={qdot.tolist()}')
        k = law.kinematics(q, qdot)
        stored = law.lambda1 * law.field.V_c(k.x)
        V = model.gravity_potential(q) if model.gravity_enabled else 0.0
        if self._prev is not None:
            self._account(t, q, stored, V, applied)
        beta = self._beta(q, qdot, k)
        tau, tau_d, limited = law.torque(qdot, k, beta)
        sent = tau + model.gravity_torque(q) if model.gravity_enabled else tau
        if not np.isfinite(sent).all():
            raise FloatingPointError(f'non-finite passive-DS torque at q={q.tolist()}')
        self._prev = (t, q.copy(), sent, stored, V)
        nc = 0.0 if law.field.conservative else law.lambda1 * beta * float(k.f @ k.xdot)
        if k.posture is not None:
            nc += beta * float(k.posture @ qdot)
        return DSTerms(sent, k.x, k.f, k.xdot, beta, float(tau_d @ qdot), nc, stored, limited)

    def _account(self, t, q, stored, V, applied) -> None:
        """Let the tank give up the interval's work beyond the storage change (module doc)."""
        t0, q0, sent0, stored0, V0 = self._prev
        if applied is not None:  # what the robot applied over the interval
            sent0 = np.asarray(applied, dtype=float)
        self._h = t - t0
        # (tau - G) . dq, the held G's own error included: tau . dq - (V(q_k+1) - V(q_k))
        work = float(sent0 @ (q - q0)) - (V - V0)
        s = self.tank - work - (stored - stored0)
        if s > self.tank_max:
            self.discarded += s - self.tank_max
            s = self.tank_max
        self.tank = s

    def _beta(self, q, qdot, k: Kinematics) -> float:
        """
        Return the share of f_r (and the posture) the tank can pay over the coming interval.

        Their torque tau_r held for h does the work h tau_r . qdot + 1/2 h^2 tau_r' M^-1 tau_r
        (to second order: from rest too); beta is the share of it the tank holds above s_min.
        """
        law = self.law
        tau_r = None if law.field.conservative else law.lambda1 * (k.J.T @ k.f)
        if k.posture is not None:
            tau_r = k.posture if tau_r is None else tau_r + k.posture
        if tau_r is None:
            return 1.0
        h = self._h or self.period
        P = h * float(tau_r @ qdot) + 0.5 * h * h * float(
            tau_r @ law.model.inverse_mass_times(q, tau_r))
        if P <= 0.0:
            return 1.0  # it fills the tank
        return min(1.0, max(0.0, (self.tank - self.tank_min) / P))


def _bounds(tank_max, tank_min) -> tuple[float, float]:
    hi, lo = float(tank_max), float(tank_min)
    if not (math.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(f'the tank needs 0 <= ds.tank_min < ds.tank_max, got ds.tank_min = '
                         f'{tank_min!r}, ds.tank_max = {tank_max!r}')
    return hi, lo
