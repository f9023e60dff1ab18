"""SampledPassiveController: the energy mode's facade, one command per sample (see the package)."""


from __future__ import annotations

from collections import deque
import math

from . import kernels, ledger
from .account import Account
from .delay import DelayIdentification
from .ledger import ACCOUNTED, IDENTIFIED, Ledger, UNIDENTIFIED
from .plan import Plan
from .settings import (
    check_max_speed_change,
    COMMAND_MEMORY,
    DEFAULTS,
    GROWTH_WINDOW,
    MAX_SKIPPED_PER_SECOND,
    MIN_PERIOD,
)
from .supervisor import Supervisor
from .terms import KeptSample, SampledTerms
from ..passive import PassiveController


class SampledPassiveController(Account, DelayIdentification, Supervisor, Plan):
    """
    PassiveController for a sampled loop with zero-order hold.

    Parameters
    ----------
    controller : the continuous law; may be replaced between samples (live parameters).
    correct : False accounts e (it is still reported) but commands the plain law (plain hold).
    max_speed_change : bound on |lambda| h (D + 1), in (0, 1].
    midpoint : evaluate the law at the predicted middle of the hold interval (with ``correct``
        only: plain hold stays the plain law at the sample).
    max_gap : intervals longer than this [s] are not accounted (the loop was not running: e.g.
        the controller was silent and the robot applied something else).
    period : the sample period h [s] if known, so that the very first command is corrected too;
        None = learned from the stamps (the median of recent steps), from the second sample on.
    hold_memory : how long [s] the longest command age seen is remembered (D).
    steering_tolerance : with delay or held commands (D > 0), the steering is scaled so that
        (D + 1) times its one-interval sampling work stays within this fraction of the kinetic
        energy.
    assumed_delay : D where the reported efforts identify none of the commands [samples].
    fallback_error : the supervisor falls back to plain hold when |e| exceeds this fraction of
        the largest energy seen.
    resume_after : seconds without a trip before the mode resumes, with a new account.
    position_tolerance : how far [rad or m] positions may move beyond what the velocities explain
        before an interval is left out as implausible (default POSITION_TOLERANCE; raise it to two
        counts of a coarse encoder).
    speed : a speed.SpeedRegulator: its tau_s is added to the command, and the work it does is
        charged to its tank, not to e (it is meant).
    damping : a damping.Damping: its tau_d is added last, within the torque limits; the work it
        does is kept out of e where it is negative (meant), in e where positive (see damping).
    beta_auto : a beta_auto.BetaAuto: if enabled, beta_0 of each sample sets the law's beta from
        the next sample on (computed by after_command(), or at the next command at the latest).

    """

    def __init__(self, controller: PassiveController, *, max_gap: float = math.inf,
                 speed=None, damping=None, beta_auto=None, **settings):
        self.controller = controller
        self.beta_auto = beta_auto  # a beta_auto.BetaAuto, or None
        self.beta0_last = math.nan  # beta_0 of the last sample, where beta_auto computed it
        self._beta_pending = None  # (t, terms) of a sample whose beta_0 is still to be taken
        self.speed = speed  # a speed.SpeedRegulator, or None
        self.damping = damping  # a damping.Damping, or None
        self.damped = 0.0  # the energy the damping took out of the robot, as accounted [J]
        if not max_gap > 0:
            raise ValueError(f'state_timeout must be > 0, got {max_gap!r}')
        self.max_gap = float(max_gap)
        self.configure(**dict(DEFAULTS, **settings))
        kernels.warm_up()  # compiled (or loaded from the cache) here, never inside a sample
        ledger.warm_up()
        self.energy_error = 0.0
        self.max_energy_error = 0.0  # the most the robot ever held beyond the continuous law [J]
        self.uncertainty = 0.0  # the most energy the account may have missed since it began [J]
        self._prev: KeptSample | None = None
        self._ledger = Ledger(controller.n)  # commands sent, steps, ages (delay.py's rules)
        self._speed_sent = deque(maxlen=COMMAND_MEMORY)  # (stamp, tau_s) of commands with a tau_s
        self._last_speed = None  # tau_s of the last command (None: it had none)
        self._damping_sent = deque(maxlen=COMMAND_MEMORY)  # (stamp, tau_d) of commands with one
        self._last_damping = None  # tau_d of the last command (None: it had none)
        self._skipped_at = deque(maxlen=MAX_SKIPPED_PER_SECOND)
        self._scale = 0.0  # the largest energy seen [J]
        self._e_hist = deque([0.0], maxlen=GROWTH_WINDOW)  # |e| of the recent samples
        self._fallback_until = None  # in fallback until this stamp [s]
        self._trips = 0
        self._n_skipped = self._n_fallbacks = 0

    @property
    def stats(self) -> dict:
        """Return the intervals accounted and skipped, the fallbacks, the efforts identified."""
        led = self._ledger
        return {
            'accounted': led.count(ACCOUNTED), 'skipped': self._n_skipped,
            'fallbacks': self._n_fallbacks, 'identified': led.count(IDENTIFIED),
            'unidentified': led.count(UNIDENTIFIED),
        }

    def configure(self, **settings) -> None:
        """
        Set the mode's settings (live parameters).

        They apply from the next sample on; the energy account goes on. All of them are validated
        before any changes; a setting not given keeps its value.
        """
        cur = {k: getattr(self, k, DEFAULTS[k]) for k in DEFAULTS}
        unknown = set(settings) - set(DEFAULTS)
        if unknown:
            raise TypeError(f'unknown setting(s) {sorted(unknown)}')
        new = dict(cur, **settings)
        new['max_speed_change'] = check_max_speed_change(new['max_speed_change'])
        period = new['period']
        if period is not None and not (MIN_PERIOD <= period < math.inf):
            raise ValueError(
                f'energy_correction.period must be a finite number >= {MIN_PERIOD:g} s, got '
                f'{period!r}'
            )
        tol = new['position_tolerance']
        if not (isinstance(tol, (int, float)) and 0.0 <= tol < math.inf):
            raise ValueError(
                f'energy_correction.position_tolerance must be a finite number >= 0, got {tol!r}'
            )
        for name, lo in (
            ('hold_memory', 0.0),
            ('steering_tolerance', 0.0),
            ('fallback_error', 0.0),
            ('resume_after', 0.0),
        ):
            v = new[name]
            if not (isinstance(v, (int, float)) and lo < v < math.inf):
                raise ValueError(
                    f'energy_correction.{name} must be a finite number > {lo:g}, got {v!r}'
                )
        d = new['assumed_delay']
        if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= 1000:
            raise ValueError(
                f'energy_correction.assumed_delay must be a whole number of samples in [0, 1000], '
                f'got {d!r}'
            )
        new['correct'], new['midpoint'] = bool(new['correct']), bool(new['midpoint'])
        new['hold_memory'] = float(new['hold_memory'])  # as the ledger's kernels take it
        for k, v in new.items():
            setattr(self, k, v)

    # ------------------------------------------------------------------ the loop
    def command(self, t: float, q, qdot, applied=None) -> SampledTerms:
        """
        Return the command for the sample at time t [s].

        ``applied``: the actuator torque the robot applied over the interval that ends at t (a
        JointState's effort); None = the command returned at the previous sample.
        """
        if self._beta_pending is not None:
            self.after_command()  # the last sample's beta_0, if nobody took it after its command
        ctrl = self.controller
        t = float(t)
        metric = ctrl.metric_terms(q, qdot)  # validates q, qdot
        q, qdot, _, g_qdot, qq = metric
        events = []
        phi = ctrl.storage(q)
        accounted, skipped = self._account(t, q, qdot, applied, events, phi)
        D, H = self.hold(t)
        self._supervise(t, 0.5 * qq + abs(phi), D, events)
        self._e_hist.append(abs(self.energy_error))
        h = self.h
        K = 1.0 / (D + 1)
        law = None
        if self.correct and not self.fallback and h is not None:
            try:
                law, tau, lam, clipped, steer = self._plan(
                    ctrl, q, qdot, metric, phi, h, D, K, accounted
                )
            except (FloatingPointError, ValueError) as exc:  # internal: the state was checked
                msg = f'internal: the plan failed ({exc}); the account is reset'
                self._trip(t, msg, events, reset=True)
                law = None
        terms = None
        if law is None:  # plain hold: the law at the sample
            terms = law = ctrl.evaluate_at(metric)
            tau, lam, clipped, steer = law.tau, 0.0, False, 1.0
        tau, lam_s, tau_d = self._meant(ctrl, t, metric, h, D, tau)
        led = self._ledger
        ledger.record(led.N, led.sent_t, led.sent_tau, led.sent_peak, t, tau)
        self._prev = KeptSample(t, q.copy(), qdot.copy(), phi, ctrl, tau)
        out = SampledTerms(
            tau=tau, law=law, energy_error=self.energy_error, correction=lam, clipped=clipped,
            steering=steer, accounted=accounted, evaluated=terms, at=(ctrl, metric),
            skipped=skipped, fallback=self.fallback, delay=D, hold=H, gain=K, events=events,
            speed_correction=lam_s, speed_tank=self.speed.level if self.speed else 0.0,
            damping_power=0.0 if tau_d is None else float(tau_d.dot(qdot)),
        )
        if self.beta_auto is not None and self.beta_auto.enabled:
            self._beta_pending = (t, out)
        return out

    def _meant(self, ctrl, t, metric, h, D, tau):
        """Add the speed regulator's tau_s and the damping's tau_d: (tau, lambda_s, tau_d)."""
        if (self.speed is None or not self.speed.on) and (self.damping is None
                                                          or not self.damping.on):
            self._last_speed = self._last_damping = None  # neither: the common case, at once
            return tau, 0.0, None
        q, qdot, _, g_qdot, qq = metric
        lam_s, tau_s = self._regulate(ctrl, q, qdot, g_qdot, qq, h, D, tau)
        if tau_s is not None:
            tau = tau + tau_s
            self._speed_sent.append((t, tau_s))
        self._last_speed = tau_s
        tau_d = self._damp(ctrl, q, qdot, g_qdot, tau)
        if tau_d is not None:
            tau = tau + tau_d
            self._damping_sent.append((t, tau_d))
        self._last_damping = tau_d
        return tau, lam_s, tau_d

    def restart(self) -> None:
        """
        Forget the last sample: the next interval is not accounted (something else commanded it).

        e and everything learned (period, delays) stay; the account goes on from the next sample.
        """
        self._prev = None
        self._beta_pending = None

    def limit_hold(self, q):
        """
        Return the command for a state beyond the joint limits, the law's limit hold (restart()).

        G(q) - dU_b(q): the gravity the model compensates and the barrier's push back inside,
        if there is a barrier; nothing else, so never a push further into the stop.
        """
        self.restart()
        return self.controller.limit_hold(q)

    def after_command(self) -> None:
        """
        Do what may wait until the command is out: beta_auto's beta_0 of the last sample.

        A node calls it after publishing; an offline loop need not (the next command does).
        """
        if self._beta_pending is None:
            return
        t, out = self._beta_pending
        self._beta_pending = None
        ctrl, metric = out.at
        self.beta0_last = ctrl.beta0(metric.q, out.state)
        beta = self.beta_auto.update(t, self.beta0_last)
        if beta is not None:
            self.controller.beta = beta

    # ------------------------------------------------------------------ the plan
