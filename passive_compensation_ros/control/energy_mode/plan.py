"""The plan: the law and the correction lambda for the interval the command will be held over."""

from __future__ import annotations

import math

import numpy as np

from . import kernels
from ..damping import within_limits
from ...floats import all_finite, over


class Plan:
    """The law and the correction lambda for the interval the command will be held over."""

    def _regulate(self, ctrl, q, qdot, g_qdot, qq, h, D, tau):
        """Return (lambda_s, tau_s = lambda_s g qdot) of the speed regulator (0, None: none)."""
        s = self.speed
        if s is None or not s.on:
            return 0.0, None
        tip = None
        if s.quantity == 'tip_speed':
            tip = ctrl.tip_speed(q, qdot)
        lam = _within_limits(s.plan(qq, h, D, tip), tau, g_qdot, ctrl.torque_limits)
        return (lam, lam * g_qdot) if lam != 0.0 else (0.0, None)

    def _damp(self, ctrl, q, qdot, g_qdot, tau):
        """Return tau_d of the damping within the torque limits left by tau (None: none)."""
        d = self.damping
        if d is None or not d.on:
            return None
        return within_limits(tau, d.torque(ctrl.model, q, qdot, g_qdot), ctrl.torque_limits)

    def _plan(self, ctrl, q, qdot, metric, phi, h, D, K, accounted):
        """
        Plan the law and the correction for the interval the command will be held over.

        It starts d h after the sample (d the median first-application age, at most D).
        """
        prev = self._prev
        d = min(self._first_age_median, D)
        lead = d * h
        need_qddot = self.midpoint or lead > 0.0
        if need_qddot:
            # The torque held until this command applies: the last command if the last interval ran
            # normally, else the law's own torque at the sample.
            held = prev.tau if accounted else ctrl.evaluate_at(metric).tau
            qddot = ctrl.acceleration(q, qdot, held)
        if lead > 0.0:
            metric = ctrl.trusted_metric(*_taylor(q, qdot, qddot, lead))
            phi = ctrl.storage(metric.q)
        q_s, qdot_s, g_qdot, qq = metric.q, metric.qdot, metric.g_qdot, metric.qq
        # The predicted states come from checked ones: the law's own checks need not run again.
        if self.midpoint:
            law = ctrl.evaluate_at(ctrl.trusted_metric(*_taylor(q, qdot, qddot, lead + 0.5 * h)))
        else:
            law = ctrl.evaluate_at(metric)
        tau, steer = self._limit_steering(ctrl, q_s, law, h, D)
        lam, clipped, tau = self._correction(ctrl, q_s, qdot_s, tau, phi, h, g_qdot, qq, K, D)
        if not (math.isfinite(lam) and all_finite(tau.tolist())):
            raise FloatingPointError(f'non-finite command {tau.tolist()} (lambda = {lam})')
        return law, tau, lam, clipped, steer

    def _limit_steering(self, ctrl, q, terms, h, D):
        """
        Bound the work of the held steering torque tau_a.

        Held for h, tau_a does the work W = 1/2 h^2 |tau_a|^2 (in g^-1) on top of its continuous
        zero, whichever way it steers. Scale tau_a as a whole vector (still power continuous) so
        that
        - W stays within what one sample's correction can remove (max_speed_change U_k): the held
          steering turns the velocity by at most ~ sqrt(max_speed_change) rad per sample;
        - in a loop with delay or held commands (D > 0), where the plan takes out only 1/(D + 1) of
          e per sample so that sampling errors build up to ~ (D + 1) W, (D + 1) W stays within
          steering_tolerance U_k: the loop steers more gently where the steering is strong (a field
          turning fast, near |w| -> 0; a large misalignment) and not at all elsewhere.
        """
        tau_a = terms.tau_a
        if terms.switched_off or not ctrl.enabled:
            return terms.tau, 1.0
        work = ctrl.held_work(q, tau_a, h)
        kinetic = 0.5 * terms.qq
        s = 1.0
        if work > self.max_speed_change * kinetic:
            s = math.sqrt(self.max_speed_change * kinetic / work)
        if D > 0 and (D + 1) * work > self.steering_tolerance * kinetic:
            s = min(s, math.sqrt(self.steering_tolerance * kinetic / ((D + 1) * work)))
        if s == 1.0:
            return terms.tau, 1.0
        tau = terms.tau - (1.0 - s) * tau_a
        if ctrl.torque_limits is not None:  # less tau_a may uncover more of -dU: limit again
            G = ctrl.gravity_torque(terms.q)  # the compensation in terms.tau
            r = over((tau - G).tolist(), ctrl.torque_limits)
            if r > 1.0:
                tau = G + (tau - G) * (1.0 / r)
        return tau, s

    def _correction(self, ctrl, q, qdot, tau, phi, h, g_qdot, qq, K, D):
        """
        Solve for lambda of the correction tau' = tau + lambda g qdot.

        Lambda for tau' = tau + lambda g qdot (qq = <qdot, qdot> = 2 U_k), removing K of e and all
        of the interval's own predicted error; returns (lambda, clipped, tau').

        qddot is affine in the torque and qddot(tau + lambda g qdot) = qddot(tau) + lambda qdot,
        so Delta q(lambda) = dq0 + 1/2 h^2 lambda qdot, and the predicted interval error is
          f(lambda) = (tau + lambda g qdot) . Delta q(lambda) + Phi(q + Delta q(lambda)) - Phi(q)
                    ~ c0 + b lambda + a lambda^2,
        with dPhi/dlambda ~ 1/2 h dphi0 (dPhi along qdot is first order in h). lambda is bounded
        by |lambda| h (D + 1) <= max_speed_change and by the torque limits:
        |tau_i + lambda (g qdot)_i| <= max(limit_i, |tau_i|), the correction never adds to an
        excess (kernels.correction).
        """
        n = q.size
        dq0, q1, out = np.empty(n), np.empty(n), np.empty(n)
        kernels.advance(q, qdot, ctrl.acceleration(q, qdot, tau), h, dq0, q1)
        dphi0 = ctrl.storage(q1) - phi if ctrl.has_storage else 0.0
        lam, clipped = kernels.correction(
            h, self.max_speed_change / (h * (D + 1)), self.energy_error, K, qq, qdot, tau, g_qdot,
            dq0, dphi0, ctrl.torque_limit_vector, out,
        )
        return lam, clipped, out


def _within_limits(lam: float, tau: np.ndarray, g_qdot: np.ndarray, limits) -> float:
    """Return lam scaled so that |tau + lam g qdot| stays within the torque limits (if any)."""
    if lam == 0.0 or limits is None:
        return lam
    for t_i, d_i, lim in zip(tau.tolist(), g_qdot.tolist(), limits):
        step = lam * d_i
        if abs(t_i + step) > lim and step != 0.0:
            room = (math.copysign(lim, step) - t_i) / d_i  # lam that reaches the limit
            lam = room if abs(room) < abs(lam) and room * lam > 0.0 else 0.0
    return lam


def _taylor(q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, s: float):
    """Return the state s seconds on: q + s qdot + 1/2 s^2 qddot, qdot + s qddot."""
    q_s, qdot_s = np.empty(q.size), np.empty(q.size)
    kernels.taylor(q, qdot, qddot, s, q_s, qdot_s)
    return q_s, qdot_s
