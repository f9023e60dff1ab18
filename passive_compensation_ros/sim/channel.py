"""
What a real-time loop does to commands on their way to the actuator, reproducibly (ROS-free).

A realtime robot steps at every tick with the newest command that has arrived. On a busy machine a
command can be late: the previous one is then held for another tick (or several), and a late
command is often overwritten by the next one before it is ever applied. ``CommandChannel``
reproduces that in a lockstep loop, seeded, so that every realtime effect has a deterministic test:

- ``delay`` d: the answer to the state of t_k is first applied over [t_k+d, t_k+d+1) (a fixed
  transport delay of d samples); the answer to the first state is applied from the start, as a
  realtime robot_sim starts its clock only once the first state is answered;
- ``late_probability`` p: at a tick, with probability p the newest command is not there in time:
  the torque applied at the previous tick is held;
- ``late_burst`` B: such a hold lasts L ticks, L uniform in 1..B (what a starved process does); the
  commands that arrive meanwhile are overwritten by newer ones, and the tick after the hold applies
  the newest (the answer to the state of t_k-d), so no command is held more than B ticks in a row.

``robot_sim`` in lockstep and the offline loop (integration.simulate) use the same class, so the
two stay equal to rounding with delays too.
"""

from __future__ import annotations

import numpy as np


class CommandChannel:
    """
    The commands a robot applies, given the commands its controller sent.

    offer(j, tau): the controller's answer to the state of t_j. take(k) -> (tau, j): the torque
    applied over [t_k, t_k+1) and the index j of the state it answered (None: nothing has been
    offered yet, zero torque).
    """

    def __init__(
        self,
        n: int,
        delay: int = 0,
        late_probability: float = 0.0,
        late_burst: int = 1,
        seed: int = 0,
    ):
        delay, late_burst = int(delay), int(late_burst)
        late_probability = float(late_probability)
        if delay < 0:
            raise ValueError(f'command_delay must be >= 0 samples, got {delay}')
        if not 0.0 <= late_probability < 1.0:
            raise ValueError(f'late_probability must be in [0, 1), got {late_probability}')
        if late_burst < 1:
            raise ValueError(f'late_burst must be >= 1 tick, got {late_burst}')
        self.n, self.delay, self.late_probability, self.late_burst = (
            n,
            delay,
            late_probability,
            late_burst,
        )
        self._rng = np.random.default_rng(seed)
        self._sent: dict[int, np.ndarray] = {}
        self._held = np.zeros(n)
        self._held_index = None
        self._hold_until = -1  # ticks k < this hold the last applied torque
        self.stats = {'held': 0, 'overwritten': 0}

    @property
    def active(self) -> bool:
        """Tell whether the channel changes anything (else each answer applies at once)."""
        return self.delay > 0 or self.late_probability > 0.0

    def offer(self, j: int, tau) -> None:
        self._sent[int(j)] = np.asarray(tau, dtype=float)

    def take(self, k: int):
        # A hold lasts at most late_burst ticks: the tick after one applies the newest command.
        if k < self._hold_until or (
            k > self._hold_until
            and self._held_index is not None
            and self.late_probability > 0.0
            and self._rng.random() < self.late_probability
        ):
            if k > self._hold_until:
                self._hold_until = k + int(self._rng.integers(1, self.late_burst + 1))
            self.stats['held'] += 1
            return self._held, self._held_index
        newest = max(k - self.delay, 0)
        if newest in self._sent:
            # What was sent after the last applied command and before the newest is never applied.
            older = [j for j in self._sent if j < newest]
            skipped = [j for j in older if self._held_index is None or j > self._held_index]
            self.stats['overwritten'] += len(skipped)
            for j in older:
                del self._sent[j]
            self._held, self._held_index = self._sent.pop(newest), newest
        return self._held, self._held_index
