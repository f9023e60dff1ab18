"""The plan: the law and the correction lambda for the interval the command will be held over."""

from __future__ import annotations

import math

import numpy as np

from . import kernels
from ..damping import within_limits
from ...floats import all_finite

_NONE = np.empty(0)  # the kernels' "none" (no gravity compensation)


class Plan:
    """The law and the correction lambda for the interval the command will be held over."""

    _scratch = None  # the kernels' scratch: (L, V, tau, dq0, q1, qddot), made once per n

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
        d = min(self._first_age_median, D)
        scratch = self._scratch_of(q.size)
        L, qddot = scratch[0], scratch[5]
        if self.midpoint or d > 0:
            # The torque held until this command applies: the last command if the last interval ran
            # normally, else the law's own torque at the sample.
            held = self._prev.tau if accounted else ctrl.evaluate_at(metric).tau
            bias = ctrl.model.bias_torque(q, qdot)
            if d == 0:  # the common case: qddot under held and the midpoint in one call
                q_m, qdot_m = np.empty(q.size), np.empty(q.size)
                kernels.predict(metric.M, bias, held, L, qddot, q, qdot, 0.5 * h, q_m, qdot_m)
                # The predicted states come from checked ones: the law's checks need not run again.
                law = ctrl.evaluate_at(ctrl.trusted_metric(q_m, qdot_m))
                return self._steer_and_correct(ctrl, metric, law, phi, h, D, K, qddot, held, True,
                                               scratch)
            kernels.accelerate(metric.M, bias, held, L, qddot)
        if d == 0:  # not midpoint: the law at the sample
            law = ctrl.evaluate_at(metric)
            return self._steer_and_correct(ctrl, metric, law, phi, h, D, K,
                                           ctrl.acceleration(q, qdot, law.tau), law.tau, False,
                                           scratch)
        lead = d * h
        metric = ctrl.trusted_metric(*_taylor(q, qdot, qddot, lead))
        if self.midpoint:
            law = ctrl.evaluate_at(ctrl.trusted_metric(*_taylor(q, qdot, qddot, lead + 0.5 * h)))
        else:
            law = ctrl.evaluate_at(metric)
        return self._steer_and_correct(ctrl, metric, law, ctrl.storage(metric.q), h, D, K,
                                       ctrl.acceleration(metric.q, metric.qdot, law.tau), law.tau,
                                       False, scratch)

    def _steer_and_correct(self, ctrl, metric, law, phi, h, D, K, qddot, tau_ref, factored,
                           scratch):
        """
        Bound the work of the held steering torque tau_a, then correct; (law, tau, lambda, ..., s).

        Held for h, tau_a does the work W = 1/2 h^2 |tau_a|^2 (in g^-1) on top of its continuous
        zero, whichever way it steers. Scale tau_a as a whole vector (still power continuous) by s
        so that
        - W stays within what one sample's correction can remove (max_speed_change U_k): the held
          steering turns the velocity by at most ~ sqrt(max_speed_change) rad per sample;
        - in a loop with delay or held commands (D > 0), where the plan takes out only 1/(D + 1) of
          e per sample so that sampling errors build up to ~ (D + 1) W, (D + 1) W stays within
          steering_tolerance U_k: the loop steers more gently where the steering is strong (a field
          turning fast, near |w| -> 0; a large misalignment) and not at all elsewhere.
        Less tau_a may uncover more of -dU: tau - G is limited again. Also the interval's motion
        under tau from the sample (q, qdot): dq0 = h qdot + 1/2 h^2 qddot(tau), q1 = q + dq0.
        All of it is kernels.steer, from g's Cholesky factor (``factored``: the prediction made it
        already) and qddot = qddot(tau_ref) at (q, qdot), tau_ref the held torque, which the
        prediction made, or the law's own. Then the correction (``_correction``). Where the law
        stores no energy (dPhi = 0) both are one call, kernels.command.
        """
        L, V, tau_s, dq0, q1, _ = scratch
        on = not law.switched_off and ctrl.enabled
        G = _NONE if law.gravity is None else law.gravity
        lam_max = self.max_speed_change / (h * (D + 1))
        steering = (h, D, 0.5 * law.qq, self.max_speed_change, self.steering_tolerance, on,
                    metric.M, factored, metric.q, metric.qdot, qddot, tau_ref, law.tau,
                    law.tau_a, G, ctrl.torque_limit_vector, L, V, tau_s, dq0, q1)
        tau = np.empty(metric.q.size)
        if ctrl.has_storage:
            s = kernels.steer(*steering)
            dphi0 = ctrl.storage(q1) - phi
            lam, clipped = self._correction(h, lam_max, K, metric, tau_s, dq0, dphi0, ctrl, tau)
            finite = math.isfinite(lam) and all_finite(tau.tolist())
        else:
            s, lam, clipped, finite = kernels.command(
                *steering, lam_max, self.energy_error, K, metric.qq, metric.g_qdot, tau
            )
        if not finite:
            raise FloatingPointError(f'non-finite command {tau.tolist()} (lambda = {lam})')
        return law, tau, lam, clipped, s

    def _scratch_of(self, n: int):
        """Return the kernels' scratch (L, V, tau, dq0, q1, qddot) for n joints, once per n."""
        if self._scratch is None or self._scratch[0].shape[0] != n:
            self._scratch = (np.empty((n, n)), np.empty((2, n)), np.empty(n), np.empty(n),
                             np.empty(n), np.empty(n))
        return self._scratch

    def _correction(self, h, lam_max, K, metric, tau, dq0, dphi0, ctrl, out):
        """
        Solve for lambda of the correction tau' = tau + lambda g qdot, written to out.

        Lambda for tau' = tau + lambda g qdot (qq = <qdot, qdot> = 2 U_k), removing K of e and all
        of the interval's own predicted error; returns (lambda, clipped).

        qddot is affine in the torque and qddot(tau + lambda g qdot) = qddot(tau) + lambda qdot,
        so Delta q(lambda) = dq0 + 1/2 h^2 lambda qdot, and the predicted interval error is
          f(lambda) = (tau + lambda g qdot) . Delta q(lambda) + Phi(q + Delta q(lambda)) - Phi(q)
                    ~ c0 + b lambda + a lambda^2,
        with dPhi/dlambda ~ 1/2 h dphi0 (dPhi along qdot is first order in h), dphi0 = Phi(q +
        dq0) - Phi(q). lambda is bounded by |lambda| h (D + 1) <= max_speed_change (lam_max) and by
        the torque limits: |tau_i + lambda (g qdot)_i| <= max(limit_i, |tau_i|), the correction
        never adds to an excess (kernels.correction).
        """
        return kernels.correction(
            h, lam_max, self.energy_error, K, metric.qq, metric.qdot, tau, metric.g_qdot, dq0,
            dphi0, ctrl.torque_limit_vector, out,
        )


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
