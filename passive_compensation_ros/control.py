"""The passive curve-tracking controller of Duindam, Stramigioli, Scherpen (2004), eqs. (11)-(15).

With <a, b> = a' g b (eq. 1), |a| = sqrt(<a, a>) (eq. 2), and the decomposition
qdot = alpha w + p with <w, p> = 0 (Theorem 2):

  tau_n = g <qdot,w>^2/<w,w>^2 nabla_w w - g <qdot,w> <nabla_w w, qdot>/<w,w>^2 w        (11)
  tau_a = tau_n + beta g <p,p> sign<qdot,w>/|w| w - beta g |<qdot,w>|/|w| p              (12)
  beta_0(q) = max_{|v|=1} |<nabla_v w, v>| / |w|                                        (13)
  tau = tau_a - dU,   w = g^-1 dU                                                        (14), (15)

<tau_a | qdot> = 0 for every qdot and for any model g (Remark 2): the controller is power continuous.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .fields import CurveField, _positive
from .model import RobotModel

#: Default |w| (metric norm) below which tau_a is switched off (paper footnote 1): the robot then
#: flows through the point along a geodesic (plus -dU). At |w| = 1e-6 the rounding error of the
#: cancelling 1/|w| terms of eq. (11) near a potential minimum is ~1e-16/|w| = 1e-10 N m.
DEFAULT_W_MIN = 1e-6


@dataclass
class ControlTerms:
    """One evaluation of the control law, every term of eqs. (11)-(15)."""

    tau: np.ndarray          # what is commanded: scale * (tau_a - dU) + gravity compensation
    tau_n: np.ndarray        # eq. (11) (reported also while enabled is False)
    tau_a: np.ndarray        # eq. (12), after the torque limit (still power continuous)
    dU: np.ndarray           # potential force (zeros for a pure curve field)
    w: np.ndarray
    alpha: float             # qdot = alpha w + p
    p: np.ndarray
    w_norm: float            # |w|
    switched_off: bool       # |w| < w_min: tau_a = 0 (footnote 1)
    limited: bool            # the torque limit acted


@dataclass
class Energies:
    """The quantities of the paper's energy plots (Fig. 6-8, lower panels)."""

    kinetic: float           # U_k = 1/2 <qdot, qdot>, eq. (7)
    kinetic_w: float         # 1/2 alpha^2 <w, w>: kinetic energy along w (NaN where |w| < w_min)
    kinetic_p: float         # 1/2 <p, p>: kinetic energy across w (NaN where |w| < w_min)
    potential: float         # U
    total: float             # U_k + U


class PassiveController:
    """tau = tau_a - dU for a curve field w (ConstantField: dU = 0, eq. 12; PotentialField: eq. 14).

    Parameters
    ----------
    model : the controller's own model (may differ from the plant: Remark 2, Fig. 8).
    field : a CurveField.
    beta : > 0; Theorem 2 needs beta > beta_0(q) along the motion for monotone 1/2 <p, p>.
    w_min : |w| below which tau_a switches off (footnote 1).
    torque_limit : max |tau_i| [N m], or None. tau_a is first scaled as a whole vector (power
        continuity kept); if tau_a - dU still exceeds the limit the whole command is scaled.
    enabled : False switches tau_a off; -dU and gravity compensation stay.
    If the model has gravity on, its G(q) is added (eq. 8 assumes gravity compensated).
    """

    def __init__(self, model: RobotModel, field: CurveField, beta: float, *, w_min: float = DEFAULT_W_MIN,
                 torque_limit: float | None = None, enabled: bool = True):
        field.check(model)
        self.model = model
        self.field = field
        self.beta = _positive("beta", beta)
        self.w_min = _nonnegative("w_min", w_min)
        if torque_limit is not None and torque_limit != 0:
            torque_limit = _positive("torque_limit", torque_limit)
        else:
            torque_limit = None
        self.torque_limit = torque_limit
        self.enabled = bool(enabled)
        self.n = model.n

    # ------------------------------------------------------------------ the control law
    def evaluate(self, q, qdot) -> ControlTerms:
        q, qdot = self._check_state(q, qdot)
        model = self.model
        M = model.mass_matrix(q)
        w, gw, dU, g_nww = self.field.evaluate(model, q, M)   # g w, and g nabla_w w
        ww = float(w @ gw)                                    # <w, w>
        w_norm = math.sqrt(ww) if ww > 0.0 else 0.0
        qw = float(qdot @ gw)                                 # <qdot, w>
        alpha = qw / ww if ww > 0.0 else 0.0
        p = qdot - alpha * w
        switched_off = w_norm < self.w_min
        zero = np.zeros(self.n)
        if switched_off:
            tau_n = tau_a = zero
        else:
            gp = M @ p
            pp = float(p @ gp)                                # <p, p>
            nww_qdot = float(g_nww @ qdot)                    # <nabla_w w, qdot>
            tau_n = (qw * qw / (ww * ww)) * g_nww - (qw * nww_qdot / (ww * ww)) * gw       # (11)
            sign_qw = (qw > 0.0) - (qw < 0.0)
            tau_a = (tau_n + (self.beta * pp * sign_qw / w_norm) * gw
                     - (self.beta * abs(qw) / w_norm) * gp)                               # (12)
            if not self.enabled:
                tau_a = zero
        limited = False
        if self.torque_limit is not None:
            peak = float(np.max(np.abs(tau_a)))
            if peak > self.torque_limit:
                tau_a = tau_a * (self.torque_limit / peak)
                limited = True
        tau = tau_a if dU is None else tau_a - dU                                          # (14)
        if self.torque_limit is not None:
            peak = float(np.max(np.abs(tau)))
            if peak > self.torque_limit:
                tau = tau * (self.torque_limit / peak)
                limited = True
        if model.gravity_enabled:
            tau = tau + model.gravity_torque(q)
        if not np.all(np.isfinite(tau)):
            raise FloatingPointError(f"non-finite torque at q={q.tolist()}, qdot={qdot.tolist()}")
        return ControlTerms(tau, tau_n, tau_a, zero if dU is None else dU, w, alpha, p, w_norm,
                            switched_off, limited)

    def torque(self, q, qdot) -> np.ndarray:
        """The commanded joint torque, eq. (12) or (14)."""
        return self.evaluate(q, qdot).tau

    def tau_n(self, q, qdot) -> np.ndarray:
        """Nominal term alone, eq. (11) (zero where |w| < w_min)."""
        return self.evaluate(q, qdot).tau_n

    # ------------------------------------------------------------------ analysis
    def beta0(self, q) -> float:
        """beta_0(q), eq. (13): the largest |<nabla_v w, v>| over unit v, divided by |w|.

        <nabla_v w, v> = v' S v with S = sym(g nabla w), so the maximum over <v, v> = 1 is the largest
        |eigenvalue| of the pencil (S, g). Infinite where w = 0.
        """
        q = self._check_vector("q", q)
        M = self.model.mass_matrix(q)
        w = self.field.w(self.model, q)
        w_norm = math.sqrt(max(float(w @ M @ w), 0.0))
        if w_norm < self.w_min:
            return math.inf
        S = self.field.killing_form(self.model, q)
        L = np.linalg.cholesky(M)
        Linv = np.linalg.inv(L)
        lam = np.linalg.eigvalsh(Linv @ S @ Linv.T)
        return float(np.max(np.abs(lam))) / w_norm

    def energies(self, q, qdot) -> Energies:
        q, qdot = self._check_state(q, qdot)
        model = self.model
        M = model.mass_matrix(q)
        kinetic = 0.5 * float(qdot @ M @ qdot)
        w = self.field.w(model, q)
        gw = M @ w
        ww = float(w @ gw)
        if math.sqrt(max(ww, 0.0)) < self.w_min:
            k_w = k_p = math.nan
        else:
            qw = float(qdot @ gw)
            k_w = 0.5 * qw * qw / ww
            p = qdot - (qw / ww) * w
            k_p = 0.5 * float(p @ M @ p)   # directly, not kinetic - k_w (keeps it >= 0 near alignment)
        potential = float(self.field.U(model, q))
        return Energies(kinetic, k_w, k_p, potential, kinetic + potential)

    def angle(self, q, qdot) -> float:
        """Angle between qdot and w in the metric [rad] (0 or pi once tracking, Objective 1)."""
        q, qdot = self._check_state(q, qdot)
        M = self.model.mass_matrix(q)
        w = self.field.w(self.model, q)
        num = float(qdot @ M @ w)
        den = math.sqrt(float(qdot @ M @ qdot) * float(w @ M @ w))
        if den == 0.0:
            return math.nan
        return math.acos(max(-1.0, min(1.0, num / den)))

    # ------------------------------------------------------------------ validation
    def _check_vector(self, name, v) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        if v.shape != (self.n,):
            raise ValueError(f"{name} must have shape ({self.n},), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be finite, got {v.tolist()}")
        return v

    def _check_state(self, q, qdot):
        return self._check_vector("q", q), self._check_vector("qdot", qdot)


def _nonnegative(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return v
