"""
What a robot measures (ROS-free): encoders, noise, what it reports as velocity, latency.

``Sensor`` turns the plant's true state at sample k into what the robot reports:

  q_m = Q(q + n_q),   Q(x) = round(x / d) d,  d = 2 pi / encoder_counts  (no quantization at 0)
  qdot_m = qdot + n_v                  velocity: exact
         = (q_m,k - q_m,k-1) / h       velocity: differenced (many drives report this)
         = none                        velocity: none (position only; the controller estimates it)

with n_q ~ N(0, position_noise^2), n_v ~ N(0, velocity_noise^2) per joint, seeded; latency L
reports the measurement of sample k - L at sample k (the first L samples report the initial one).
Off (the defaults) it returns the true state itself: the paper's scenarios stay exact.

``VelocityEstimator`` is the controller's side: what it uses as qdot.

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

from collections import deque
import math

import numpy as np

from .integration import RK4Integrator

VELOCITY_REPORTS = ('exact', 'none', 'differenced')
VELOCITY_SOURCES = ('measured', 'difference', 'filter', 'observer')


#: The coarsest encoder robot_sim simulates [counts per turn]. Fig. 6 over 1 s, position quantized
#: (run_scenario --set robot_sim:sensor.encoder_counts=N): 1 count ends 96 deg off the field (the
#: position is meaningless); 64, 1024, 4096 and 65536 counts end 5.44-5.50 deg off, as exact
#: positions do at 1 s. The energy account's position check (one count of 2^16 at low speed) leaves
#: coarse steps out: docs/sensors.md has what that costs.
MIN_ENCODER_COUNTS = 64


class Sensor:
    """The measurement of a simulated robot (off when every setting is at its default)."""

    def __init__(
        self,
        n: int,
        rate_hz: float,
        *,
        encoder_counts: int = 0,
        position_noise: float = 0.0,
        velocity_noise: float = 0.0,
        velocity: str = 'exact',
        latency: int = 0,
        seed: int = 0,
    ):
        if velocity not in VELOCITY_REPORTS:
            raise ValueError(
                f'sensor.velocity must be one of {", ".join(VELOCITY_REPORTS)}, got {velocity!r}'
            )
        for name, x in (('sensor.position_noise', position_noise),
                        ('sensor.velocity_noise', velocity_noise)):
            if not (math.isfinite(x) and x >= 0.0):
                raise ValueError(f'{name} must be a finite number >= 0, got {x}')
        if int(encoder_counts) < 0 or int(latency) < 0:
            raise ValueError('sensor.encoder_counts and sensor.latency must be >= 0')
        if 0 < int(encoder_counts) < MIN_ENCODER_COUNTS:
            raise ValueError(
                f'sensor.encoder_counts must be 0 (exact) or >= {MIN_ENCODER_COUNTS} (a count of '
                f'{360 / MIN_ENCODER_COUNTS:g} deg or finer): coarser, the reported position is '
                "no longer the arm's (at 1 count, Fig. 6 ended 96 deg off the field after 1 s), "
                f'got {encoder_counts}'
            )
        self.n, self.h = n, 1.0 / float(rate_hz)
        self.step = 2.0 * math.pi / encoder_counts if encoder_counts else 0.0
        self.position_noise, self.velocity_noise = float(position_noise), float(velocity_noise)
        self.velocity, self.latency = velocity, int(latency)
        self.on = bool(
            encoder_counts or position_noise or velocity_noise or velocity != 'exact' or latency
        )
        self._rng = np.random.default_rng(seed)
        self._queue = deque()
        self._last_q = None

    def measure(self, q: np.ndarray, qdot: np.ndarray):
        """Return (q_m, qdot_m or None) reported for this sample (call once per sample)."""
        if not self.on:
            return q, qdot
        qm = q + self._rng.normal(0.0, self.position_noise, self.n) if self.position_noise else q
        if self.step:
            qm = np.round(qm / self.step) * self.step
        if self.velocity == 'exact':
            vm = qdot + self._rng.normal(0.0, self.velocity_noise, self.n) if (
                self.velocity_noise) else qdot.copy()
        elif self.velocity == 'differenced':
            vm = np.zeros(self.n) if self._last_q is None else (qm - self._last_q) / self.h
        else:
            vm = None
        self._last_q = qm
        self._queue.append((qm, vm))
        if len(self._queue) > self.latency + 1:
            self._queue.popleft()
        return self._queue[0]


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
