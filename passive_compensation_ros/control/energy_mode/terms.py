"""The energy mode's records: the terms of one sample, and what is kept of the last."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..passive import ControlTerms, PassiveController


@dataclass(slots=True, kw_only=True)
class SampledTerms:
    """One sample of the discrete-time mode."""

    tau: np.ndarray  # the command: law.tau (steering-bounded) + correction * g qdot
    law: ControlTerms  # the law (eqs. 11-15) at the state the command was made for
    energy_error: float  # e [J] after accounting for the interval that ended at this sample
    correction: float  # lambda [1/s]
    clipped: bool  # lambda was bounded: part of the correction is deferred
    steering: float  # the scale of tau_a kept by the steering bound (1 = all of it)
    accounted: bool  # the interval that ended at this sample was accounted for
    evaluated: ControlTerms | None  # the law at the sample's own state, if it was evaluated there
    at: tuple  # (controller, its metric_terms at the sample)
    skipped: str | None = None  # why that interval was left out of e as implausible
    fallback: bool = False  # the supervisor holds the plain law (the mode is off for now)
    delay: int = 0  # D: the longest age of an applied command seen [samples]
    hold: int = 0  # H: the most intervals a command was held after its first
    gain: float = 1.0  # K = 1 / (D + 1): the part of e the plan removes per sample
    # (kind, text) for the log: 'skipped' (one per bad interval), 'warning' (a fallback) or 'info'
    # (resumed)
    events: tuple = ()
    speed_correction: float = 0.0  # lambda_s of the speed regulator [1/s]
    speed_tank: float = 0.0  # the energy the regulator's tank holds [J]
    damping_power: float = 0.0  # <tau_d | qdot> of the damping in the command [W] (<= 0)
    _state: object = field(default=None, init=False, repr=False, compare=False)  # state's, once

    @property
    def tank(self) -> float:
        """Return max(0, -e): energy the loop lost and may get back [J]."""
        return max(0.0, -self.energy_error)

    @property
    def state(self):
        """
        Return the per-sample state for energies(), beta0() and angle().

        The law's terms if it was evaluated at the sample, else the state alone, computed on first
        use without the law.
        """
        if self.evaluated is not None:
            return self.evaluated
        if self._state is None:
            ctrl, metric = self.at
            self._state = ctrl.sample(metric.q, metric.qdot, metric)
        return self._state

    @property
    def terms(self) -> ControlTerms:
        """
        Return the law at the sample's own state (q, qdot).

        It is the same as ``law`` unless the law was evaluated elsewhere (the midpoint of the
        hold interval); then computed on first use (diagnostics, after the command is out).
        """
        if self.evaluated is None:
            ctrl, metric = self.at
            self.evaluated = ctrl.evaluate(metric.q, metric.qdot)
        return self.evaluated


@dataclass
class KeptSample:
    t: float
    q: np.ndarray
    qdot: np.ndarray
    phi: float
    controller: PassiveController
    tau: np.ndarray
