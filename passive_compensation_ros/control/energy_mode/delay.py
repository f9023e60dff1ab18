"""Which command the robot applied, and when: the period, the hold, the delay D."""

from __future__ import annotations

import math

from . import ledger
from .ledger import AGE_MEDIAN


class DelayIdentification:
    """
    Which command the robot applied, and when: the period, the hold, the delay D.

    The rules are here; the ledger (ledger.py) keeps what they remember and steps them compiled.

    - The period: see ``h``. The steps learned are the plausible ones of accounted intervals.
    - The command applied over an interval: the newest recent command equal to the reported
      effort (none reported: our last command, on time); none equal: unidentified. Its age
      [samples] = round((t - its stamp) / h) - 1, at least 0.
    - Where the hold interval starts: the median age at which each command first applied (0
      while most came on time), over the last LEARNING_WINDOW commands.
    - D and H: see ``hold``.
    """

    @property
    def h(self) -> float | None:
        """
        Return the sample period h [s]: as given (``period``), else learned from the stamps.

        Learned: the median of the recent steps within 1.5 times the shortest step of the last
        PERIOD_MEMORY seconds. A late burst makes steps longer, never shorter, so it cannot move h
        (a median of all steps learned 3 ms of a starved 1 kHz loop, then left out its real 1 ms
        steps). A given period yields to the stamps only if they are shorter (it was wrong). The
        median is recomputed every 8th step or on a new shortest; 3 steps in the band are needed
        to move it.
        """
        h = float(ledger.period_of(self._ledger.F, self._period_given))  # the ledger's rule
        return None if math.isnan(h) else h

    @property
    def _period_given(self) -> float:
        return math.nan if self.period is None else float(self.period)

    @property
    def _first_age_median(self) -> int:
        return int(self._ledger.N[AGE_MEDIAN])

    def hold(self, t: float) -> tuple[int, int]:
        """
        (D, H) within hold_memory before t.

        D the longest age [samples] of an applied command, H the most intervals a command
        was applied after its first (0: none was held). Where fewer than half of the last 100
        intervals' efforts matched a command, both are at least assumed_delay.
        """
        led = self._ledger
        return ledger.hold(led.N, led.ident, led.wk, led.wv, float(t), self.hold_memory,
                           self.assumed_delay)  # configure() gives them the kernel's types
