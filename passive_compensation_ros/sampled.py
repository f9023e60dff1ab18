"""Keeping the energy promise between samples: a discrete-time power-continuous mode (issue 6).

The paper's guarantee, <tau_a | qdot> = 0 (eq. 12) and hence a constant U_k (or U_k + U with eq. 14),
is continuous-time. A sampled loop holds each command tau_k over [t_k, t_k+1) (zero-order hold)
while qdot keeps changing, so every step exchanges a little energy the continuous law would not.

Under zero-order hold the energy the actuator exchanged with the robot over the interval is exactly

    E_k = tau_k . (q_k+1 - q_k)                      (Stramigioli, Secchi, van der Schaft, Fantuzzi,
                                                      IEEE T-RO 21(4), 2005)

whatever the dynamics did inside it, and the continuous controller would have exchanged exactly

    D_k = -(Phi(q_k+1) - Phi(q_k)),   Phi = U - V

(tau_a is workless; -dU does the work -dU; the gravity compensation G = dV/dq of the model, if on, the
work dV). So e = sum_k (E_k - D_k), the *energy error*, is the energy sampling has put into (e > 0) or
taken out of (e < 0) the robot, measured from positions alone, with the torque actually applied.

The held torque is the law evaluated where the interval is on average (``midpoint``): zero-order
hold delays a command by h/2 on average, so the law (eqs. 12, 14) is evaluated at the state predicted
for t_k + h/2,

    q_m = q_k + 1/2 h qdot_k + 1/8 h^2 qddot_k,   qdot_m = qdot_k + 1/2 h qddot_k,

with qddot_k from the model under the torque held so far. The held command then equals the interval
average of the continuous law to O(h^2) instead of O(h): the steering is no longer late by half a
sample, which at low rates is what keeps the velocity on the field where the field turns quickly (near
|w| -> 0). It is still tau_a(q_m, qdot_m), workless at the state it was made for; what it exchanges
with the robot is measured like any other command.

Each sample the command is then corrected along the velocity,

    tau' = tau + lambda g qdot,

which adds the acceleration lambda qdot: it changes the speed, never the direction tau_a steers.
lambda solves "e + predicted (E - D) of the coming interval = 0" with the model's prediction
Delta q = qdot h + 1/2 qddot(tau') h^2; what the prediction misses is measured at the next sample
and corrected then, so errors do not accumulate.

Safety
- |lambda| h <= max_speed_change: a sample may change |qdot| by at most that fraction, so the
  correction torque is bounded by (max_speed_change / h) |g qdot| and waits while qdot ~ 0
  (near turnarounds); what it cannot correct yet stays in e.
- The plan never ends the interval above e = 0: energy is given back only as far as the loop lost it
  (the tank, max(0, -e)); removing an excess (e > 0) is always allowed.
- Held for h, a steering torque tau_a does the work ~ 1/2 h^2 |tau_a|^2 (in g^-1) whichever way it
  steers, more than one sample can correct when h is long for the field's curvature (near |w| -> 0 at
  100 Hz). tau_a is then scaled as a whole vector (still power continuous) to keep that work within
  max_speed_change U_k.
- A torque limit of the controller also bounds the corrected command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .control import ControlTerms, PassiveController, _dot, all_finite

#: Default bound on |lambda| h: the correction changes the speed by at most 5 % per sample.
DEFAULT_MAX_SPEED_CHANGE = 0.05


class SampledTerms:
    """One sample of the discrete-time mode."""

    __slots__ = ("tau", "law", "energy_error", "tank", "correction", "clipped", "steering", "accounted",
                 "_terms", "_at")

    def __init__(self, tau, terms, law, energy_error, tank, correction, clipped, steering, accounted, at):
        self.tau = tau                    # the command: law.tau (steering-bounded) + correction * g qdot
        self.law = law                    # the law (eqs. 11-15) at the state the command was made for
        self.energy_error = energy_error  # e [J] after accounting for the interval that ended at this sample
        self.tank = tank                  # max(0, -e) [J]: energy the loop lost and may get back
        self.correction = correction      # lambda [1/s]
        self.clipped = clipped            # lambda was bounded: part of the correction is deferred
        self.steering = steering          # the scale of tau_a kept by the steering bound (1 = all of it)
        self.accounted = accounted        # the interval that ended at this sample was accounted for
        self._terms, self._at = terms, at    # at = (controller, its metric_terms at the sample)

    @property
    def state(self):
        """The metric quantities at the sample's state (for energies() and beta0()): from ``terms`` if
        the law was evaluated there, else computed on first use without the law."""
        if self._terms is not None:
            return self._terms
        ctrl, metric = self._at
        return ctrl.state(*metric[:2], metric)

    @property
    def terms(self) -> ControlTerms:
        """The law at the sample's own state (q, qdot): the same as ``law`` unless the law was evaluated
        at the midpoint; then computed on first use (diagnostics, after the command is out)."""
        if self._terms is None:
            ctrl, metric = self._at
            self._terms = ctrl.evaluate(*metric[:2])
        return self._terms


@dataclass
class _Sample:
    t: float
    q: np.ndarray
    phi: float
    controller: PassiveController
    tau: np.ndarray


class SampledPassiveController:
    """PassiveController for a sampled loop with zero-order hold.

    Parameters
    ----------
    controller : the continuous law; may be replaced between samples (live parameters).
    correct : False accounts e (it is still reported) but commands the plain law (plain hold).
    max_speed_change : bound on |lambda| h, in (0, 1].
    midpoint : evaluate the law at the predicted mid-interval state (with ``correct`` only: plain hold
        stays the plain law at the sample).
    max_gap : intervals longer than this [s] are not accounted (the loop was not running: e.g. the
        controller was silent and the robot applied something else).
    period : the sample period h [s] if known, so that the very first command is corrected too;
        None = learned from the stamps (the shortest interval seen), from the second sample on.
    """

    def __init__(self, controller: PassiveController, *, correct: bool = True,
                 max_speed_change: float = DEFAULT_MAX_SPEED_CHANGE, max_gap: float = math.inf,
                 period: float | None = None, midpoint: bool = True):
        self.controller = controller
        if not max_gap > 0:
            raise ValueError(f"max_gap must be > 0, got {max_gap!r}")
        self.max_gap = float(max_gap)
        self.configure(correct=correct, midpoint=midpoint, max_speed_change=max_speed_change, period=period)
        self.energy_error = 0.0
        self.max_energy_error = 0.0   # the most the robot ever held beyond the continuous law [J]
        self._measured = None         # the shortest interval accounted so far [s]
        self._prev: _Sample | None = None

    def configure(self, *, correct: bool, midpoint: bool, max_speed_change: float, period: float | None) -> None:
        """Set the mode's settings (live parameters: from the next sample on; the energy account goes on).
        Validates all of them before changing any."""
        max_speed_change = check_max_speed_change(max_speed_change)
        if period is not None and not (period > 0 and math.isfinite(period)):
            raise ValueError(f"energy_correction.period must be a finite number > 0, got {period!r}")
        self.correct, self.midpoint = bool(correct), bool(midpoint)
        self.max_speed_change, self.period = max_speed_change, period

    @property
    def h(self) -> float | None:
        """The sample period used for the prediction: measured once an interval is seen, else given."""
        return self._measured if self._measured is not None else self.period

    # ------------------------------------------------------------------ the loop
    def command(self, t: float, q, qdot, applied=None) -> SampledTerms:
        """The command for the sample at time t [s].

        ``applied``: the actuator torque the robot applied over the interval that ends at t (a
        JointState's effort); None = the command returned at the previous sample.
        """
        ctrl = self.controller
        h = self.h
        midpoint = self.correct and self.midpoint and h is not None
        if midpoint:
            # The law is evaluated at the midpoint; here only what the correction needs.
            metric = ctrl.metric_terms(q, qdot)                  # validates q, qdot
            q, qdot, _, g_qdot, qq = metric
            terms = None
        else:
            terms = ctrl.evaluate(q, qdot)                       # validates q, qdot
            q, qdot, g_qdot, qq = terms.q, terms.qdot, terms.g_qdot, terms.qq
            metric = (q, qdot, terms.M, g_qdot, qq)
        accounted = self._account(t, q, applied)
        law = terms
        phi = _phi(ctrl, q)
        lam, clipped, steer = 0.0, False, 1.0
        if self.correct and h is not None:
            if midpoint:
                law = self._at_midpoint(ctrl, q, qdot, h, accounted)
            tau, steer = self._limit_steering(ctrl, q, law, h)
            lam, clipped = self._correction(ctrl, q, qdot, tau, phi, h, g_qdot, qq)
            if lam != 0.0:
                tau = tau + lam * g_qdot
        else:
            tau = terms.tau
        self._prev = _Sample(float(t), q.copy(), phi, ctrl, tau)
        e = self.energy_error
        return SampledTerms(tau, terms, law, e, max(0.0, -e), lam, clipped, steer, accounted, (ctrl, metric))

    def _at_midpoint(self, ctrl, q, qdot, h, accounted):
        """The law at the state predicted for t + h/2, qddot from the torque held so far (the last
        command if the last interval ran normally, else the law's own torque at the sample)."""
        held = self._prev.tau if accounted else ctrl.evaluate(q, qdot).tau
        qddot = ctrl.model.forward_dynamics(q, qdot, held).tolist()
        hh, h8 = 0.5 * h, 0.125 * h * h
        v = qdot.tolist()
        q_m = [x + hh * y + h8 * a for x, y, a in zip(q.tolist(), v, qddot)]
        qdot_m = [y + hh * a for y, a in zip(v, qddot)]
        return ctrl.evaluate(np.array(q_m), np.array(qdot_m))

    def _account(self, t: float, q: np.ndarray, applied) -> bool:
        prev = self._prev
        if prev is None:
            return False
        dt = t - prev.t
        if not (0.0 < dt <= self.max_gap):
            return False
        tau = prev.tau if applied is None else np.asarray(applied, dtype=float)
        if tau.shape != q.shape or not all_finite(tau.tolist()):
            raise ValueError(f"applied torque must be {q.size} finite numbers, got {tau.tolist()}")
        # E_k - D_k, with D_k from the controller that made the command (parameters may change).
        self.energy_error += float(tau.dot(q - prev.q)) + (_phi(prev.controller, q) - prev.phi)
        self.max_energy_error = max(self.max_energy_error, self.energy_error)
        self._measured = dt if self._measured is None else min(self._measured, dt)
        return True

    def _limit_steering(self, ctrl, q, terms, h):
        """Held for h, tau_a does the work ~ 1/2 h^2 |tau_a|^2 (in g^-1) on top of its continuous zero,
        whichever way it steers. Keep that within what one sample's correction can remove
        (max_speed_change U_k) by scaling tau_a as a whole vector (still power continuous): the held
        steering turns the velocity by at most ~ sqrt(max_speed_change) rad per sample."""
        tau_a = terms.tau_a
        if terms.switched_off or not ctrl.enabled:
            return terms.tau, 1.0
        work = 0.5 * h * h * float(tau_a.dot(ctrl.model.inverse_mass_times(q, tau_a)))
        allowed = self.max_speed_change * 0.5 * terms.qq
        if work <= allowed:
            return terms.tau, 1.0
        s = math.sqrt(allowed / work)
        tau = terms.tau - (1.0 - s) * tau_a
        if ctrl.torque_limit is not None:      # less tau_a may uncover more of -dU: limit again
            G = ctrl.model.gravity_torque(terms.q)     # the compensation in terms.tau (the law's state)
            peak = float(np.max(np.abs(tau - G)))
            if peak > ctrl.torque_limit:
                tau = G + (tau - G) * (ctrl.torque_limit / peak)
        return tau, s

    def _correction(self, ctrl, q, qdot, tau, phi, h, g_qdot, qq):
        """lambda for tau' = tau + lambda g qdot (qq = <qdot, qdot> = 2 U_k); returns (lambda, clipped)."""
        model = ctrl.model
        lam_max = self.max_speed_change / h
        e = self.energy_error
        if not qq > 0.0:
            return 0.0, e != 0.0
        # qddot is affine in the torque and qddot(tau + lambda g qdot) = qddot(tau) + lambda qdot, so
        # Delta q(lambda) = dq0 + 1/2 h^2 lambda qdot, and the predicted interval error is
        #   f(lambda) = (tau + lambda g qdot) . Delta q(lambda) + Phi(q + Delta q(lambda)) - Phi(q)
        #             ~ c0 + b lambda + a lambda^2,
        # with dPhi/dlambda ~ 1/2 h dphi0 (dPhi along qdot is first order in h).
        hh2 = 0.5 * h * h
        v, tl = qdot.tolist(), tau.tolist()
        dq0 = [h * x + hh2 * y for x, y in zip(v, model.forward_dynamics(q, qdot, tau).tolist())]
        dphi0 = _phi(ctrl, q + np.array(dq0)) - phi if _has_phi(ctrl) else 0.0
        a = hh2 * qq
        b = _dot(g_qdot.tolist(), dq0) + hh2 * _dot(tl, v) + 0.5 * h * dphi0
        c = _dot(tl, dq0) + dphi0 + e                                 # solve e + f(lambda) = 0
        if not b > 0.0:
            return 0.0, True
        disc = b * b - 4.0 * a * c
        lam = -2.0 * c / (b + math.sqrt(disc)) if disc >= 0.0 else -c / b
        lo, hi = -lam_max, lam_max
        if ctrl.torque_limit is not None:
            # |tau_i + lambda (g qdot)_i| <= max(limit, |tau_i|): the correction never adds to an excess.
            bound = np.maximum(ctrl.torque_limit, np.abs(tau))
            nz = g_qdot != 0.0
            with np.errstate(divide="ignore", invalid="ignore"):
                l1 = (-bound[nz] - tau[nz]) / g_qdot[nz]
                l2 = (bound[nz] - tau[nz]) / g_qdot[nz]
            if l1.size:
                lo = max(lo, float(np.max(np.minimum(l1, l2))))
                hi = min(hi, float(np.min(np.maximum(l1, l2))))
        clipped = not (lo <= lam <= hi)
        return min(max(lam, lo), hi), clipped


def _has_phi(ctrl: PassiveController) -> bool:
    return ctrl.field.has_potential or ctrl.model.gravity_enabled


def _phi(ctrl: PassiveController, q) -> float:
    """Phi = U - V: minus the potential of the energy the continuous law exchanges (U of the field,
    V the gravity the model compensates); zero for a pure curve field without gravity."""
    if not _has_phi(ctrl):
        return 0.0
    return float(ctrl.field.U(ctrl.model, q)) - ctrl.model.gravity_potential(q)


def check_max_speed_change(value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"energy_correction.max_speed_change must be a number, got {value!r}") from None
    if not (0.0 < v <= 1.0):
        raise ValueError(f"energy_correction.max_speed_change must be in (0, 1], got {value!r}")
    return v
