"""Which command the robot applied, and when: the period, the hold, the delay D."""

from __future__ import annotations

from collections import deque

from .settings import LEARNING_WINDOW, PERIOD_MEMORY


class DelayIdentification:
    """Which command the robot applied, and when: the period, the hold, the delay D."""

    @property
    def h(self) -> float | None:
        """
        Return the sample period h [s]: as given (``period``), else learned from the stamps.

        Learned: the median of the recent steps within 1.5 times the shortest step of the last
        PERIOD_MEMORY seconds. A late burst makes steps longer, never shorter, so it cannot move h
        (a median of all steps learned 3 ms of a starved 1 kHz loop, then left out its real 1 ms
        steps). A given period yields to the stamps only if they are shorter (it was wrong).
        """
        learned = self._learned_step
        if self.period is not None and (learned is None or learned > 0.8 * self.period):
            return self.period
        return learned

    def _learn_step(self, t: float, dt: float) -> None:
        """Learn from a plausible stamp step (see ``h``); 3 in the band are needed to move h."""
        steps = self._steps
        steps.append(dt)
        self._min_step.add(t, -dt)
        shortest = -self._min_step.value(t - PERIOD_MEMORY)
        if self._learned_step is not None and len(steps) == LEARNING_WINDOW and (
            self.stats['accounted'] % 8 and shortest == self._shortest
        ):
            return  # nothing new to learn: recomputed every 8th step or on a new shortest
        self._shortest = shortest
        band = sorted(x for x in steps if x < 1.5 * shortest)
        if len(band) >= 3:
            self._learned_step = band[len(band) // 2]
        elif self._learned_step is None:
            self._learned_step = sorted(steps)[len(steps) // 2]

    def hold(self, t: float) -> tuple[int, int]:
        """
        (D, H) within hold_memory before t.

        D the longest age [samples] of an applied command, H the most intervals a command
        was applied after its first (0: none was held).
        """
        d, held = (
            self._max_age.value(t - self.hold_memory),
            self._max_held.value(t - self.hold_memory),
        )
        ident = self._identified
        if len(ident) >= 10 and 2 * self._n_identified < len(ident):
            d = held = max(d, self.assumed_delay)  # the efforts do not tell: assume
        return d, held

    def _identify(self, t: float, applied):
        """
        Identify the recent command the robot applied, and its age.

        Which recent command the robot applied over the interval that ended at t, and how old it
        was (applied None: our last command, on time); returns the stamp it answered, None if none
        matched.
        """
        h = self.h
        sent = self._sent
        if applied is None:
            j = sent[-1][0] if sent else None
        elif sent and sent[-1][1] == applied:  # on time: the usual case, no search
            j = sent[-1][0]
        else:
            j = next((tj for tj, s in reversed(sent) if s == applied), None)
        ident = self._identified
        if len(ident) == ident.maxlen:
            self._n_identified -= ident[0]
        ident.append(j is not None)
        self._n_identified += j is not None
        if j is None:
            self.stats['unidentified'] += 1
            return None
        self.stats['identified'] += 1
        age = max(0, round((t - j) / h) - 1) if h else 0
        if j != self._last_applied:
            ages = self._first_ages
            if len(ages) == ages.maxlen:
                self._n_late_first -= ages[0] > 0
            ages.append(age)
            self._n_late_first += age > 0
            # The median of ages >= 0 is 0 while most are: sorted only when commands come late.
            self._first_age_median = (
                0 if 2 * self._n_late_first < len(ages) else int(sorted(ages)[len(ages) // 2])
            )
            self._last_applied, self._first_age = j, age
        if age > 0:
            self._max_age.add(t, age)
            self._max_held.add(
                t, age - self._first_age
            )  # intervals it was applied before this one
        return j


class WindowMax:
    """The largest value added since a given time (a monotonic deque: O(1) per sample)."""

    def __init__(self):
        self._q = deque()  # (t, value), values decreasing

    def add(self, t: float, v: int) -> None:
        q = self._q
        while q and q[-1][1] <= v:
            q.pop()
        q.append((t, v))

    def value(self, since: float) -> int:
        q = self._q
        while q and q[0][0] < since:
            q.popleft()
        return q[0][1] if q else 0
