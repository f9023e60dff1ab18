"""
The passive curve-tracking controller of Duindam, Stramigioli, Scherpen (2004), eqs. (11)-(15).

With <a, b> = a' g b (eq. 1), |a| = sqrt(<a, a>) (eq. 2), and the decomposition
qdot = alpha w + p with <w, p> = 0 (Theorem 2):

  tau_n = g <qdot,w>^2/<w,w>^2 nabla_w w - g <qdot,w> <nabla_w w, qdot>/<w,w>^2 w        (11)
  tau_a = tau_n + beta g <p,p> sign<qdot,w>/|w| w - beta g |<qdot,w>|/|w| p              (12)
  beta_0(q) = max_{|v|=1} |<nabla_v w, v>| / |w|                                        (13)
  tau = tau_a - dU,   w = g^-1 dU                                                        (14), (15)

<tau_a | qdot> = 0 for every qdot and for any model g (Remark 2): the controller is power
continuous.
"""

from __future__ import annotations

import math

import numpy as np

from . import kernels
from .terms import ControlTerms, Energies, Metric, Sample
from ..fields.base import _positive, CurveField
from ..floats import dot, over, scaled
from ..model.robot import RobotModel
from ..params import schema as parameter_schema

#: Default |w| (metric norm) below which tau_a is switched off (paper footnote 1): the robot then
#: flows through the point along a geodesic (plus -dU). At |w| = 1e-6 the rounding error of the
#: cancelling 1/|w| terms of eq. (11) near a potential minimum is ~1e-16/|w| = 1e-10 N m.
DEFAULT_W_MIN = parameter_schema.defaults('passive_controller')['w_min']  # 1e-6
#: The smallest torque limit [N m] (a tiny one, 1e-300, scaled the law to nothing without a word).
MIN_TORQUE_LIMIT = 1e-3


class PassiveController:
    """
    tau = tau_a - dU for a curve field w (ConstantField: dU = 0, eq. 12; PotentialField: eq. 14).

    Parameters
    ----------
    model : the controller's own model (may differ from the plant: Remark 2, Fig. 8).
    field : a CurveField.
    beta : > 0; Theorem 2 needs beta > beta_0(q) along the motion for monotone 1/2 <p, p>.
    w_min : |w| below which tau_a switches off (footnote 1).
    torque_limit : max |tau_i| [N m]: one number for every joint, one per joint, or None. tau_a
        is first scaled as a whole vector (power continuity kept); if tau_a - dU still exceeds a
        limit the whole command is scaled. ``torque_limits`` holds them per joint,
        ``torque_limit`` the smallest.
    enabled : False switches tau_a off; -dU and gravity compensation stay.
    barrier : a barrier.JointBarrier, or None: its U_b is one more conservative term of U
        (tau = tau_a - dU - dU_b; storage and energies count it).
    If the model has gravity on, its G(q) is added (eq. 8 assumes gravity compensated).

    """

    def __init__(
        self,
        model: RobotModel,
        field: CurveField,
        beta: float,
        *,
        w_min: float = DEFAULT_W_MIN,
        torque_limit=None,
        enabled: bool = True,
        barrier=None,
    ):
        field.check(model)
        self.model = model
        self.field = field
        self.beta = _positive('beta', beta)
        self.w_min = _nonnegative('w_min', w_min)
        self.torque_limits = per_joint_limits(torque_limit, model.n)
        self.enabled = bool(enabled)
        self.barrier = barrier
        self.n = model.n
        self._zero_dU = np.zeros(self.n)
        self._zero_dU.flags.writeable = False  # shared by every ControlTerms of a pure curve field
        self._none = np.empty(0)  # the kernel's "no dU"
        kernels.warm_up()  # compiled (or loaded from the cache) here, never inside a sample

    @property
    def torque_limits(self) -> list | None:
        """Return the torque limit of each joint [N m], or None."""
        return self._torque_limits

    @torque_limits.setter
    def torque_limits(self, limits) -> None:
        self._torque_limits = limits
        # the same as one float vector (empty: none), for the kernels
        self.torque_limit_vector = np.empty(0) if limits is None else np.array(limits, dtype=float)

    @property
    def torque_limit(self) -> float | None:
        """Return the smallest torque limit [N m], or None."""
        return None if self._torque_limits is None else min(self._torque_limits)

    # ------------------------------------------------------------------ the control law
    def evaluate(self, q, qdot) -> ControlTerms:
        """
        Return every term of the law at (q, qdot), validated: eq. (11), (12), the limit, (14).

        The fast form of tau_a_as_printed: the same equations on Python floats (test_control
        checks the two agree to rounding).
        """
        return self.evaluate_at(self.metric_terms(q, qdot))  # validated; g, g qdot, <qdot, qdot>

    def evaluate_at(self, metric: Metric) -> ControlTerms:
        """Return the law at a state whose metric_terms() (or trusted_metric()) are known."""
        q, qdot, M, gq, qq = metric
        w, gw, dU, g_nww = self.field.evaluate(self.model, q, M)  # g w, and g nabla_w w
        if self.barrier is not None and (dU_b := self.barrier.gradient(q)) is not None:
            dU = dU_b if dU is None else dU + dU_b  # U + U_b: the barrier is a part of U
        tau_a, tau, out = np.empty(self.n), np.empty(self.n), np.empty(kernels.OUT_SIZE)
        # (11), (12), and (14) within the torque limit, compiled (control/kernels.py)
        kernels.law(w, gw, g_nww, qdot, gq, qq, self._none if dU is None else dU,
                    float(self.beta), float(self.w_min), bool(self.enabled),
                    self.torque_limit_vector, tau_a, tau, out)
        ww, w_norm, qw, alpha, a, b, off, limited, finite = out.tolist()
        if not finite:
            raise FloatingPointError(f'non-finite torque at q={q.tolist()}, qdot={qdot.tolist()}')
        G = None
        if self.model.gravity_enabled:
            G = self.model.gravity_torque(q)
            tau += G
        return ControlTerms(
            q=q, qdot=qdot, M=M, g_qdot=gq, qq=qq, w=w, gw=gw, ww=ww, w_norm=w_norm, qw=qw,
            tau=tau, tau_a=tau_a, dU=self._zero_dU if dU is None else dU, alpha=alpha,
            switched_off=off != 0.0, limited=limited != 0.0, g_nww=g_nww, a=a, b=b, gravity=G,
        )

    def metric_terms(self, q, qdot) -> Metric:
        """Return the metric part of evaluate() alone, q and qdot validated (once per sample)."""
        q = np.ascontiguousarray(q, dtype=float)  # as the kernels take them
        qdot = np.ascontiguousarray(qdot, dtype=float)
        if q.shape != (self.n,) or qdot.shape != (self.n,):
            self._check_state(q, qdot)  # raises, naming the argument
        metric = self.trusted_metric(q, qdot)
        if not math.isfinite(metric.qq + sum(q.tolist())):  # NaN/inf in q or qdot (qq: qdot's)
            self._check_state(q, qdot)
        return metric

    def trusted_metric(self, q: np.ndarray, qdot: np.ndarray) -> Metric:
        """Return metric_terms() of float arrays of the right size, not checked (a prediction)."""
        M, gq = self.model.mass_matrix_upper(q), np.empty(self.n)
        qq = kernels.metric(M, qdot, gq)  # M symmetric, g qdot, <qdot, qdot>: one compiled call
        return Metric(q, qdot, M, gq, qq)

    def sample(self, q, qdot, metric: Metric | None = None) -> Sample:
        """
        Return the per-sample state at (q, qdot), validated, without the law.

        ``metric``: this state's metric_terms() if already computed.
        """
        metric = self.metric_terms(q, qdot) if metric is None else metric
        w = self.field.w(self.model, metric.q)
        return self._sample(metric, w, metric.M.dot(w))

    @staticmethod
    def _sample(metric: Metric, w, gw) -> Sample:
        gwl = gw.tolist()
        ww = dot(w.tolist(), gwl)
        return Sample(
            q=metric.q,
            qdot=metric.qdot,
            M=metric.M,
            g_qdot=metric.g_qdot,
            qq=metric.qq,
            w=w,
            gw=gw,
            ww=ww,
            w_norm=math.sqrt(ww) if ww > 0.0 else 0.0,
            qw=dot(metric.qdot.tolist(), gwl),
        )

    def torque(self, q, qdot) -> np.ndarray:
        """Return the commanded joint torque, eq. (12) or (14)."""
        return self.evaluate(q, qdot).tau

    def tau_n(self, q, qdot) -> np.ndarray:
        """Nominal term alone, eq. (11) (zero where |w| < w_min)."""
        return self.evaluate(q, qdot).tau_n

    # ------------------------------------------------------------------ for the energy mode
    @property
    def has_storage(self) -> bool:
        """Whether the law stores energy: a potential U, or gravity its model compensates."""
        return (self.field.has_potential or self.model.gravity_enabled
                or self.barrier is not None)

    def storage(self, q) -> float:
        """
        Return Phi = U - V at q: minus the potential of the energy the continuous law exchanges.

        U of the field and the barrier's U_b, V the gravity the model compensates; zero for a
        pure curve field without either.
        """
        if not self.has_storage:
            return 0.0
        return self.potential(q) - self.model.gravity_potential(q)

    def potential(self, q) -> float:
        """Return U(q): the field's, plus the joint-limit barrier's U_b if there is one."""
        U = float(self.field.U(self.model, q))
        return U if self.barrier is None else U + self.barrier.value(q)

    def barrier_energy(self, q) -> float:
        """Return U_b(q), the barrier's part of U (0 without one)."""
        return 0.0 if self.barrier is None else self.barrier.value(q)

    def acceleration(self, q, qdot, tau) -> np.ndarray:
        """Return qddot of the controller's model under tau (eq. 8)."""
        return self.model.forward_dynamics(q, qdot, tau)

    def limit_hold(self, q) -> np.ndarray:
        """
        Return G(q) - dU_b(q) within the torque limits: the command beyond a joint limit.

        Conservative (the barrier) and the gravity the model compensates: the arm is pushed back
        inside, never further into the stop. Without a barrier, G(q) alone.
        """
        tau = self.model.gravity_torque(q)
        dU_b = None if self.barrier is None else self.barrier.gradient(q)
        if dU_b is None:
            return tau
        push = scaled(dU_b.tolist(), -1.0)
        if self.torque_limits is not None and (r := over(push, self.torque_limits)) > 1.0:
            push = scaled(push, 1.0 / r)
        return tau + np.array(push)

    def gravity_torque(self, q) -> np.ndarray:
        """Return the gravity compensation G(q) in the command (zero without gravity)."""
        return self.model.gravity_torque(q)

    def tip_speed(self, q, qdot) -> float:
        """Return |J(q) qdot|: the tip's speed."""
        return float(np.linalg.norm(self.model.tip_jacobian(q) @ qdot))

    # ------------------------------------------------------------------ analysis
    def beta0(self, q, terms: Sample | None = None) -> float:
        """
        beta_0(q), eq. (13): the largest |<nabla_v w, v>| over unit v, divided by |w|.

        <nabla_v w, v> = v' S v with S = sym(g nabla w), so the maximum over <v, v> = 1 is the
        largest |eigenvalue| of the pencil (S, g). Infinite where w = 0. ``terms``: this sample's
        evaluate(), to reuse g and w.
        """
        t = terms if terms is not None else self.sample(q, np.zeros(self.n))
        q, M, w, w_norm = t.q, t.M, t.w, t.w_norm
        if w_norm < self.w_min:
            return math.inf
        S = self.field.killing_form(self.model, q, M, w)
        return _pencil_spectral_radius(S, M) / w_norm

    def energies(self, q, qdot, terms: Sample | None = None) -> Energies:
        """Return the energies at (q, qdot); ``terms``: this sample's Sample (or evaluate())."""
        t = terms if terms is not None else self.sample(q, qdot)
        kinetic = 0.5 * t.qq
        if t.w_norm < self.w_min:
            k_w = k_p = math.nan
        else:
            alpha = t.qw / t.ww
            k_w = 0.5 * t.qw * alpha
            # 1/2 <p, p> with p = qdot - alpha w, g p = g qdot - alpha g w: directly, not kinetic -
            # k_w (keeps it >= 0 and accurate near alignment).
            k_p = 0.5 * sum(
                (x - alpha * y) * (gx - alpha * gy)
                for x, y, gx, gy in zip(
                    t.qdot.tolist(), t.w.tolist(), t.g_qdot.tolist(), t.gw.tolist()
                )
            )
        potential = self.potential(t.q)
        return Energies(kinetic, k_w, k_p, potential, kinetic + potential)

    def angle(self, q, qdot, terms: Sample | None = None) -> float:
        """Angle between qdot and w in the metric [rad] (0 or pi once tracking, Objective 1)."""
        t = terms if terms is not None else self.sample(q, qdot)
        den = math.sqrt(t.qq) * t.w_norm
        if den == 0.0:
            return math.nan
        return math.acos(max(-1.0, min(1.0, t.qw / den)))

    # ------------------------------------------------------------------ validation
    def _check_vector(self, name, v) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        if v.shape != (self.n,):
            raise ValueError(f'{name} must have shape ({self.n},), got {v.shape}')
        if not np.isfinite(v).all():
            raise ValueError(f'{name} must be finite, got {v.tolist()}')
        return v

    def _check_state(self, q, qdot):
        return self._check_vector('q', q), self._check_vector('qdot', qdot)


def tau_a_as_printed(M: np.ndarray, w, g_nabla_w_w, qdot, beta: float):
    """
    Return (tau_n, tau_a, p) of eqs. (11)-(12) as the paper prints them, symbol for symbol.

    numpy on the metric g = M(q): the reference evaluate() is tested against, not the fast path.
    """
    g = M

    def inner(x, y):
        return x @ g @ y  # <x, y>, eq. (1)

    def norm(x):
        return np.sqrt(inner(x, x))  # |x|, eq. (2)

    w, qdot = np.asarray(w, dtype=float), np.asarray(qdot, dtype=float)
    nabla_w_w = np.linalg.solve(g, g_nabla_w_w)
    p = qdot - inner(qdot, w) / inner(w, w) * w  # qdot = alpha w + p, <w, p> = 0
    tau_n = (
        g @ (inner(qdot, w) ** 2 / inner(w, w) ** 2 * nabla_w_w)
        - g @ (inner(qdot, w) * inner(nabla_w_w, qdot) / inner(w, w) ** 2 * w)
    )  # (11)
    tau_a = (
        tau_n
        + beta * (g @ (inner(p, p) * np.sign(inner(qdot, w)) / norm(w) * w))
        - beta * (g @ (abs(inner(qdot, w)) / norm(w) * p))
    )  # (12)
    return tau_n, tau_a, p


def _pencil_spectral_radius(S: np.ndarray, M: np.ndarray) -> float:
    """Max |lambda| with det(S - lambda M) = 0, S symmetric, M symmetric positive definite."""
    if S.shape == (2, 2):
        # det(S - lambda M) = a lambda^2 - b lambda + c: real roots (a symmetric-definite pencil).
        (m00, m01), (_, m11) = M.tolist()
        (s00, s01), (_, s11) = S.tolist()
        a = m00 * m11 - m01 * m01
        b = s00 * m11 + s11 * m00 - 2.0 * s01 * m01
        c = s00 * s11 - s01 * s01
        r = math.sqrt(max(b * b - 4.0 * a * c, 0.0))
        return max(abs(b + r), abs(b - r)) / (2.0 * a)
    return float(kernels.pencil_spectral_radius(S, M))  # Cholesky, then eigvalsh (LAPACK)


def _nonnegative(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {value!r}') from None
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')
    return v


def per_joint_limits(torque_limit, n: int) -> list | None:
    """Return per-joint torque limits [N m] from one number, n numbers, or None/0 (none)."""
    if torque_limit is None:
        return None
    values = np.atleast_1d(np.asarray(torque_limit, dtype=float))
    if values.size == 1:
        if values[0] == 0:
            return None
        values = np.full(n, values[0])
    if values.shape != (n,) or not np.all(np.isfinite(values)) or not np.all(values > 0):
        raise ValueError(
            f'torque_limit must be a finite number > 0 or {n} of them, got {values.tolist()}'
        )
    if np.any(values < MIN_TORQUE_LIMIT):
        raise ValueError(
            f'torque_limit must be >= {MIN_TORQUE_LIMIT:g} N m (below it no arm moves: the law '
            f"would be scaled to nothing), or 0 for the model's limits, got {values.tolist()}"
        )
    return values.tolist()
