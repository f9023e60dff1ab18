"""The energy mode's records: the terms of one sample, and what is kept of the last."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..passive import ControlTerms, PassiveController


class SampledTerms:
    """One sample of the discrete-time mode."""

    __slots__ = (
        'tau',
        'law',
        'energy_error',
        'tank',
        'correction',
        'clipped',
        'steering',
        'accounted',
        'skipped',
        'fallback',
        'delay',
        'hold',
        'gain',
        'events',
        'speed_correction',
        'speed_tank',
        '_terms',
        '_at',
    )

    def __init__(
        self,
        tau,
        terms,
        law,
        energy_error,
        correction,
        clipped,
        steering,
        accounted,
        at,
        *,
        skipped=None,
        fallback=False,
        delay=0,
        hold=0,
        gain=1.0,
        events=(),
        speed_correction=0.0,
        speed_tank=0.0,
    ):
        self.tau = tau  # the command: law.tau (steering-bounded) + correction * g qdot
        self.law = law  # the law (eqs. 11-15) at the state the command was made for
        self.energy_error = (
            energy_error  # e [J] after accounting for the interval that ended at this sample
        )
        self.tank = max(0.0, -energy_error)  # energy the loop lost and may get back [J]
        self.correction = correction  # lambda [1/s]
        self.clipped = clipped  # lambda was bounded: part of the correction is deferred
        self.steering = steering  # the scale of tau_a kept by the steering bound (1 = all of it)
        self.accounted = accounted  # the interval that ended at this sample was accounted for
        self.skipped = skipped  # why that interval was left out of e as implausible, else None
        self.fallback = fallback  # the supervisor holds the plain law (the mode is off for now)
        self.delay = delay  # D: the longest age of an applied command seen [samples]
        self.hold = hold  # H: the most intervals a command was held after its first
        self.gain = gain  # K = 1 / (D + 1): the part of e the plan removes per sample
        self.events = events  # (kind, text) for the log: 'skipped' (one per bad interval),
        # 'warning' (a fallback) or 'info' (resumed)
        self.speed_correction = speed_correction  # lambda_s of the speed regulator [1/s]
        self.speed_tank = speed_tank  # the energy the regulator's tank holds [J]
        self._terms, self._at = terms, at  # at = (controller, its metric_terms at the sample)

    @property
    def state(self):
        """
        Return the per-sample state for energies(), beta0() and angle().

        They come from ``terms`` if the law was evaluated there, else they are computed on first
        use, without the law.
        """
        if self._terms is not None:
            return self._terms
        ctrl, metric = self._at
        return ctrl.sample(metric.q, metric.qdot, metric)

    @property
    def terms(self) -> ControlTerms:
        """
        Return the law at the sample's own state (q, qdot).

        It is the same as ``law`` unless the law was evaluated elsewhere (the midpoint of the
        hold interval); then computed on first use (diagnostics, after the command is out).
        """
        if self._terms is None:
            ctrl, metric = self._at
            self._terms = ctrl.evaluate(metric.q, metric.qdot)
        return self._terms


@dataclass
class KeptSample:
    t: float
    q: np.ndarray
    qdot: list
    phi: float
    controller: PassiveController
    tau: np.ndarray
