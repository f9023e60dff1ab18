"""
The velocity the controller uses (ROS-free), from what the robot reports.

  measured     the message's velocity
  difference   (q_k - q_k-1) / h
  filter       a first-order low-pass of the difference, cutoff f_c: v += a (diff - v),
               a = h / (h + 1 / (2 pi f_c))
  observer     a Luenberger observer on the controller's model and the applied torque:
               predict over h with the model (RK4, tau held), then q_hat += k1 e,
               v_hat += k2 e with e = q_m - q_hat (predicted), both poles of the error dynamics
               at exp(-w h): the discrete form of e'' + 2 w e' + w^2 e = model error (critically
               damped, bandwidth w). Chosen over the momentum observer, which estimates the
               external torque, not the velocity; it uses the model the controller already has.
"""

from __future__ import annotations

import math

import numpy as np

from ..sim.robot import RK4Integrator
VELOCITY_SOURCES = ('measured', 'difference', 'filter', 'observer')


class VelocityEstimator:
    """The velocity the controller uses, from what the robot reports (see the module text)."""

    def __init__(self, model, source: str = 'measured', cutoff_hz: float = 50.0,
                 bandwidth: float = 200.0):
        if source not in VELOCITY_SOURCES:
            raise ValueError(
                f'velocity.source must be one of {", ".join(VELOCITY_SOURCES)}, got {source!r}'
            )
        for name, x in (('velocity.cutoff_hz', cutoff_hz), ('velocity.bandwidth', bandwidth)):
            if not (math.isfinite(x) and x > 0.0):
                raise ValueError(f'{name} must be a finite number > 0, got {x}')
        self.model, self.source = model, source
        self.cutoff_hz, self.bandwidth = float(cutoff_hz), float(bandwidth)
        self._rk4 = RK4Integrator(model, 1.0)  # its dt is set to each interval
        self.reset()

    @property
    def needs_velocity(self) -> bool:
        return self.source == 'measured'

    def reset(self):
        """Forget the past (a gap of states)."""
        self._t = self._q = self._v = None
        self._seeded = False

    def estimate(self, t: float, q: np.ndarray, qdot, applied) -> np.ndarray:
        """
        Return the velocity to use at sample t [s].

        ``qdot``: the reported velocity (None if the robot reports none); ``applied``: the torque
        applied over the interval that ended at t (None: unknown, the observer predicts with none).
        """
        if self.source == 'measured':
            return qdot
        if self._t is None or not t > self._t:
            self._t, self._q = t, q.copy()
            self._seeded = qdot is not None
            self._v = np.zeros_like(q) if qdot is None else np.array(qdot, dtype=float)
            return self._v.copy()
        h = t - self._t
        if not self._seeded:  # no velocity at the first sample: start from the first difference
            v = (q - self._q) / h
            if self.source == 'observer':  # the difference is the velocity h/2 ago: advance it
                tau = np.zeros_like(q) if applied is None else np.asarray(applied, dtype=float)
                v = v + 0.5 * h * self.model.forward_dynamics(q, v, tau)
            self._v, self._q, self._t, self._seeded = v, q.copy(), t, True
            return self._v.copy()
        if self.source == 'observer':
            self._observe(h, q, applied)
        else:
            diff = (q - self._q) / h
            if self.source == 'difference':
                self._v = diff
            else:
                a = h / (h + 1.0 / (2.0 * math.pi * self.cutoff_hz))
                self._v = self._v + a * (diff - self._v)
            self._q = q.copy()
        self._t = t
        return self._v.copy()

    def _observe(self, h: float, q: np.ndarray, applied) -> None:
        """One step of the Luenberger observer: predict with the model, correct with q."""
        w = self.bandwidth
        tau = np.zeros_like(q) if applied is None else np.asarray(applied, dtype=float)
        # Predict over the interval with the model (RK4, the torque held), then correct with the
        # new position (e: the error of the prediction).
        self._rk4.dt = h
        q_pred, v_pred = self._rk4.step(self._q, self._v, tau)
        e = q - q_pred
        # Both poles of the error dynamics at p = exp(-w h), critically damped for any w h:
        # det = 1 - k1 = p^2, trace = 2 - k1 - k2 h = 2 p (k1 ~ 2 w h, k2 ~ w^2 h for small w h).
        p = math.exp(-w * h)
        k1, k2 = 1.0 - p * p, (1.0 - p) ** 2 / h
        self._q = q_pred + k1 * e
        self._v = v_pred + k2 * e
