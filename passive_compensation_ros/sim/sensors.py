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

The controller's side, what it uses as qdot, is ``control.velocity``.
"""

from __future__ import annotations

from collections import deque
import math

import numpy as np

VELOCITY_REPORTS = ('exact', 'none', 'differenced')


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
