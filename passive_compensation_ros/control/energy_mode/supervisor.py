"""The supervisor: when the account cannot be trusted, hold the plain law until it can."""

from __future__ import annotations

import math

from .settings import MAX_SKIPPED_PER_SECOND


class Supervisor:
    """The supervisor: when the account cannot be trusted, hold the plain law until it can."""

    @property
    def fallback(self) -> bool:
        return self._fallback_until is not None

    def _supervise(self, t: float, energy: float, D: int, events) -> None:
        self._scale = max(self._scale, energy)
        e = self.energy_error
        if not math.isfinite(e):
            self._trip(
                t, f'internal: the energy error is {e}; the account is reset', events, reset=True
            )
        elif (
            not self.fallback
            and self.correct
            and abs(e) > self.fallback_error * self._scale + 1e-9
            and abs(e) > self._e_hist[-min(len(self._e_hist), 2 * D + 3)]
        ):
            self._trip(
                t,
                f'|e| = {abs(e):.3g} J, more than fallback_error = {self.fallback_error:g} of the '
                f'energy ({self._scale:.3g} J), grew over the last {2 * D + 3} samples (the plan '
                f'removes 1/{D + 1} of it per sample): the loop is not what the plan assumes',
                events,
            )
        elif (
            self.correct
            and len(self._skipped_at) == MAX_SKIPPED_PER_SECOND
            and t - self._skipped_at[0] <= 1.0
            and self._skipped_at[-1] == t
        ):
            self._trip(
                t,
                f'{MAX_SKIPPED_PER_SECOND} intervals left out within 1 s: the states cannot be '
                'trusted',
                events,
            )
        elif self.fallback and t >= self._fallback_until:
            self._fallback_until = None
            self.energy_error = self.uncertainty = 0.0
            if self.correct:
                events.append(
                    (
                        'info',
                        "energy mode resumed with a new account (plain hold's energy is not "
                        'given back or taken out)',
                    )
                )

    def _trip(self, t: float, why: str, events, reset: bool = False) -> None:
        if reset:
            self.energy_error = self.uncertainty = 0.0
        wait = self.resume_after * 2.0 ** min(self._trips, 6)
        if not self.fallback:
            self._trips += 1
            self._n_fallbacks += 1
            events.append(
                ('warning', f'energy mode falls back to plain hold for {wait:g} s: {why}')
            )
        self._fallback_until = t + wait
