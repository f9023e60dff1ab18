"""
beta: auto (ROS-free): beta set from the beta_0 the law already computes.

Theorem 2 needs beta > beta_0(q) (eq. 13) along the motion; beta_0 is known only as the arm moves.
With beta_auto the steering gain follows

    beta_target = max(beta_min, (1 + margin) beta_0),

smoothed in log space with the time constant TIME_CONSTANT, so that a spike of beta_0 (it grows as
1/|w| where |w| -> 0, for a few samples) moves beta by a fraction of the spike only:
log beta += (h / T) (log beta_target - log beta) per sample of step h (h capped at T). Where
beta_0 is infinite (|w| < w_min: the law is off) beta holds. The first beta_0 sets beta at once.

Passivity does not depend on beta: tau_a is workless for any beta (eq. 12), and the energy mode
accounts what sampling does whatever beta was. Only the steering's strength changes.

In a loop, beta_0 of a sample is computed after its command is out (it costs a generalized
eigenvalue problem and, on a curve field, dw/dq), and sets beta from the next sample on.
"""

from __future__ import annotations

import math

#: [s] the smoothing of beta in log space
TIME_CONSTANT = 0.05
#: the largest beta (the schema's upper bound of ``beta``)
BETA_MAX = 1e4


class BetaAuto:
    """beta = max(beta_min, (1 + margin) beta_0), smoothed (module text)."""

    def __init__(self, enabled: bool = False, margin: float = 2.0, min: float = 1.0):  # noqa: A002
        self.enabled, self.margin, self.min = False, 2.0, 1.0
        self.configure(enabled=enabled, margin=margin, min=min)
        self.beta = None  # the last beta set (None: no beta_0 seen yet)
        self._t = None

    def configure(self, enabled=None, margin=None, min=None) -> None:  # noqa: A002
        """Set the settings; all are checked before any changes."""
        enabled = self.enabled if enabled is None else enabled
        margin = self.margin if margin is None else margin
        lo = self.min if min is None else min
        for name, v, bound in (('beta_auto.margin', margin, 100.0),
                               ('beta_auto.min', lo, BETA_MAX)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0.0 < v <= bound):
                raise ValueError(f'{name} must be a number > 0, <= {bound:g}, got {v!r}')
        self.enabled, self.margin, self.min = bool(enabled), float(margin), float(lo)

    def target(self, beta0: float) -> float:
        """Return max(beta_min, (1 + margin) beta_0), at most BETA_MAX."""
        return min(max(self.min, (1.0 + self.margin) * beta0), BETA_MAX)

    def update(self, t: float, beta0: float) -> float | None:
        """Return beta after the sample at t [s] with beta_0 (None: nothing seen yet)."""
        if not math.isfinite(beta0) or beta0 < 0.0:  # the law is off here: hold
            return self.beta
        target = self.target(beta0)
        if self.beta is None or self._t is None:
            self.beta = target
        else:
            h = min(max(t - self._t, 0.0), TIME_CONSTANT)
            self.beta *= (target / self.beta) ** (h / TIME_CONSTANT)
        self._t = t
        return self.beta

    def __repr__(self):
        return f'BetaAuto(enabled={self.enabled}, margin={self.margin:g}, min={self.min:g})'
