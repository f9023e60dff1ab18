"""
Keeping the energy promise between samples: a discrete-time power-continuous mode.

The paper's guarantee, <tau_a | qdot> = 0 (eq. 12) and hence a constant U_k (or U_k + U with eq.
14), is continuous-time. A sampled loop holds each command tau_k over [t_k, t_k+1) (zero-order
hold) while qdot keeps changing, so every step exchanges a little energy the continuous law would
not.

Under zero-order hold the energy the actuator exchanged with the robot over the interval is exactly

    E_k = tau_k . (q_k+1 - q_k)              (Stramigioli, Secchi, van der Schaft, Fantuzzi,
                                              IEEE T-RO 21(4), 2005)

whatever the dynamics did inside it, and the continuous controller would have exchanged exactly

    D_k = -(Phi(q_k+1) - Phi(q_k)),   Phi = U - V

(tau_a is workless; -dU does the work -dU; the gravity compensation G = dV/dq of the model, if on,
the work dV). So e = sum_k (E_k - D_k), the *energy error*, is the energy sampling has put into (e
> 0) or taken out of (e < 0) the robot, measured from positions alone, with the torque actually
applied.

The held torque is the law evaluated where the interval is on average (``midpoint``): zero-order
hold delays a command by h/2 on average, so the law (eqs. 12, 14) is evaluated at the state
predicted for t_k + h/2,

    q_m = q_k + 1/2 h qdot_k + 1/8 h^2 qddot_k,   qdot_m = qdot_k + 1/2 h qddot_k,

with qddot_k from the model under the torque held so far. The held command then equals the interval
average of the continuous law to O(h^2) instead of O(h): the steering is no longer late by half a
sample, which at low rates is what keeps the velocity on the field where the field turns quickly
(near
|w| -> 0). It is still tau_a(q_m, qdot_m), workless at the state it was made for; what it exchanges
with the robot is measured like any other command.

Each sample the command is then corrected along the velocity,

    tau' = tau + lambda g qdot,

which adds the acceleration lambda qdot: it changes the speed, never the direction tau_a steers.
lambda solves "e + predicted (E - D) of the coming interval = 0" with the model's prediction
Delta q = qdot h + 1/2 qddot(tau') h^2; what the prediction misses is measured at the next sample
and corrected then, so errors do not accumulate.

Safety
- |lambda| h <= max_speed_change: a sample may change |qdot| by at most that fraction, so the
  correction torque is bounded by (max_speed_change / h) |g qdot| and waits while qdot ~ 0
  (near turnarounds); what it cannot correct yet stays in e.
- The plan never ends the interval above e = 0: energy is given back only as far as the loop lost
  it (the tank, max(0, -e)); removing an excess (e > 0) is always allowed.
- Held for h, a steering torque tau_a does the work ~ 1/2 h^2 |tau_a|^2 (in g^-1) whichever way it
  steers, more than one sample can correct when h is long for the field's curvature (near |w| -> 0
  at 100 Hz). tau_a is then scaled as a whole vector (still power continuous) to keep that work
  within max_speed_change U_k.
- A torque limit of the controller also bounds the corrected command.

Real-time loops: delay, jitter, held commands
A realtime robot applies the newest command that has arrived at its tick. A late command means the
previous one is held again, with the correction planned for its own interval; a deadbeat plan
(remove all of e at once) applied twice overshoots by the whole error, and with commands held for
several ticks the loop oscillates and grows (measured: kinetic energy 0.64 -> 119 J). So:

- Which command was applied over which interval is read off the effort each state reports (the
  robot applies a command bit for bit; a match among the recent commands gives its age a, in
  samples, 0 = on time). D = the longest age seen within ``hold_memory`` seconds (``assumed_delay``
  where the efforts match nothing: a robot reporting measured torque).
- The plan removes only K = 1 / (D + 1) of e per sample. The correction energy of a command applied
  over an interval is ~ K e_j (j the sample it was made for), so the loop is
  e_k+1 = e_k - K e_k-a_k with 0 <= a_k <= D; that is asymptotically stable for any such delays if
  K (D + 1) < 3/2 + 1 / (2 (D + 1)) (the discrete form of Yorke's 3/2 condition), and K (D + 1) = 1
  leaves a margin for the prediction's errors. D = 0 is the deadbeat plan of a lockstep loop.
  |lambda| h (D + 1) <= max_speed_change too: a command held for all D + 1 intervals still changes
  |qdot| by at most that fraction.
- The law (midpoint) and the correction's prediction are made for the interval the command will
  really be held over: it starts d h after the sample, d the median age at which commands were
  first applied. With D > 0 the steering is scaled where it is strong (steering_tolerance):
  sampling errors the plan takes out at 1/(D + 1) per sample build up to ~ (D + 1) times one
  sample's.
- The account takes only intervals the states can explain: a stamp step of at least half the period
  (the period is the median of recent steps, never below MIN_PERIOD), positions that moved as the
  velocities say (within POSITION_TOLERANCE), an effort no larger than EFFORT_FACTOR times the
  recent commands. Anything else (a 2 pi wrap, a corrupt or rogue state, a lying effort) is
  reported with its numbers and left out of e.
- A supervisor falls back to plain hold when e goes non-finite (an internal fault: the account is
  reset), when |e| exceeds ``fallback_error`` of the largest energy seen and grew over the last 2 D
  + 3 samples (the mode is not keeping its promise), or when five intervals within a second were
  left out (the account cannot be trusted). It resumes, with a new account, after ``resume_after``
  seconds without a trip (doubled on each trip after the first, up to 64 times).
- Lost states: the effort a state reports covers only the interval that ends at it. Over a gap the
  intervals before held the last command or an older one, which only the lost states could tell;
  the account takes the last one and adds the most that choice can miss to ``uncertainty`` [J].
- What the account cannot see: an effort that is not what was applied (an interface that echoes
  the command while the drive applies it later). The mode is then no better than plain hold, and no
  worse (test_sampled_realtime).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

import numpy as np

from .passive import ControlTerms, PassiveController
from ..floats import all_finite, dot, over

#: Default bound on |lambda| h: the correction changes the speed by at most 5 % per sample.
DEFAULT_MAX_SPEED_CHANGE = 0.05
#: Robot loops run below 1 MHz: a stamp step shorter than this is not a sample period.
MIN_PERIOD = 1e-6
#: Positions may move this much [rad or m] beyond what the velocities explain: one count of a
#: coarse (2^16 per turn) encoder. A larger jump (a wrap, re-homing, a corrupt state) is not
#: accounted.
POSITION_TOLERANCE = 1e-4
#: An applied torque larger than this many times every recent command was not commanded.
EFFORT_FACTOR = 2.0
#: Commands remembered to identify which one the robot applied (64 samples: 64 ms at 1 kHz).
COMMAND_MEMORY = 64
#: Intervals over which the period (median) and the first-application age (median) are learned.
LEARNING_WINDOW = 31
#: How long [s] the shortest stamp step is remembered when the period is learned.
PERIOD_MEMORY = 10.0
#: Left-out intervals within a second that make the account untrustworthy (a single bad state
#: costs two: the step to it and the step back).
MAX_SKIPPED_PER_SECOND = 5

#: The supervisor trips on a large |e| only if it grew over the last 2 D + 3 samples (the plan
#: takes out ~63 % of it in D + 1): a large e being corrected is no fault. The longest window kept:
GROWTH_WINDOW = 64

DEFAULTS = {
    'correct': True,
    'midpoint': True,
    'max_speed_change': DEFAULT_MAX_SPEED_CHANGE,
    'period': None,
    'hold_memory': 10.0,
    'steering_tolerance': 1e-4,
    'assumed_delay': 2,
    'fallback_error': 0.01,
    'resume_after': 1.0,
    'position_tolerance': POSITION_TOLERANCE,
}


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
class _Sample:
    t: float
    q: np.ndarray
    qdot: list
    phi: float
    controller: PassiveController
    tau: np.ndarray


class SampledPassiveController:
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

    """

    def __init__(self, controller: PassiveController, *, max_gap: float = math.inf,
                 speed=None, **settings):
        self.controller = controller
        self.speed = speed  # a speed.SpeedRegulator, or None
        if not max_gap > 0:
            raise ValueError(f'state_timeout must be > 0, got {max_gap!r}')
        self.max_gap = float(max_gap)
        self.configure(**dict(DEFAULTS, **settings))
        self.energy_error = 0.0
        self.max_energy_error = 0.0  # the most the robot ever held beyond the continuous law [J]
        self.uncertainty = 0.0  # the most energy the account may have missed since it began [J]
        self._prev: _Sample | None = None
        self._steps = deque(maxlen=LEARNING_WINDOW)  # recent plausible stamp steps [s]
        self._min_step = _WindowMax()  # the shortest of them within PERIOD_MEMORY (negated)
        self._learned_step = None
        self._shortest = None
        self._first_ages = deque(maxlen=LEARNING_WINDOW)  # age at which each command first applied
        self._first_age_median = 0
        self._n_late_first = 0  # of the ages in _first_ages, how many are > 0
        self._max_age, self._max_held = _WindowMax(), _WindowMax()  # of late commands (age > 0)
        self._identified = deque(maxlen=100)  # recent intervals: effort matched a command?
        self._n_identified = 0  # how many of those did
        self._sent = deque(maxlen=COMMAND_MEMORY)  # (stamp of the state answered, tau as a list)
        self._speed_sent = deque(maxlen=COMMAND_MEMORY)  # (stamp, tau_s) of commands with a tau_s
        self._last_speed = None  # tau_s of the last command (None: it had none)
        self._peaks = _WindowMax()  # max |tau_i| of the last COMMAND_MEMORY commands
        self._n_sent = 0
        self._last_applied, self._first_age = None, 0
        self._skipped_at = deque(maxlen=MAX_SKIPPED_PER_SECOND)
        self._scale = 0.0  # the largest energy seen [J]
        self._e_hist = deque([0.0], maxlen=GROWTH_WINDOW)  # |e| of the recent samples
        self._fallback_until = None  # in fallback until this stamp [s]
        self._trips = 0
        self.stats = {
            'accounted': 0, 'skipped': 0, 'fallbacks': 0, 'identified': 0, 'unidentified': 0,
        }

    def configure(self, **settings) -> None:
        """
        Set the mode's settings (live parameters).

        Set the mode's settings (live parameters: from the next sample on; the energy account goes
        on). Validates all of them before changing any; a setting not given keeps its value.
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
        for k, v in new.items():
            setattr(self, k, v)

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

    @property
    def fallback(self) -> bool:
        return self._fallback_until is not None

    # ------------------------------------------------------------------ the loop
    def command(self, t: float, q, qdot, applied=None) -> SampledTerms:
        """
        Return the command for the sample at time t [s].

        ``applied``: the actuator torque the robot applied over the interval that ends at t (a
        JointState's effort); None = the command returned at the previous sample.
        """
        ctrl = self.controller
        t = float(t)
        metric = ctrl.metric_terms(q, qdot)  # validates q, qdot
        q, qdot, _, g_qdot, qq = metric
        v = qdot.tolist()
        events = []
        accounted, skipped = self._account(t, q, v, applied, events)
        phi = _phi(ctrl, q)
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
        lam_s, tau_s = self._regulate(ctrl, q, qdot, g_qdot, qq, h, D, tau)
        if tau_s is not None:
            tau = tau + tau_s
        tl = tau.tolist()
        self._sent.append((t, tl))
        if tau_s is not None:
            self._speed_sent.append((t, tau_s))
        self._last_speed = tau_s
        self._n_sent += 1
        self._peaks.add(self._n_sent, max(map(abs, tl)))
        self._prev = _Sample(t, q.copy(), v, phi, ctrl, tau)
        return SampledTerms(
            tau, terms, law, self.energy_error, lam, clipped, steer, accounted, (ctrl, metric),
            skipped=skipped, fallback=self.fallback, delay=D, hold=H, gain=K, events=events,
            speed_correction=lam_s, speed_tank=self.speed.level if self.speed else 0.0,
        )

    def _regulate(self, ctrl, q, qdot, g_qdot, qq, h, D, tau):
        """Return (lambda_s, tau_s = lambda_s g qdot) of the speed regulator (0, None: none)."""
        s = self.speed
        if s is None or not s.on:
            return 0.0, None
        tip = None
        if s.quantity == 'tip_speed':
            tip = float(np.linalg.norm(ctrl.model.tip_jacobian(q) @ qdot))
        lam = _within_limits(s.plan(qq, h, D, tip), tau, g_qdot, ctrl.torque_limits)
        return (lam, lam * g_qdot) if lam != 0.0 else (0.0, None)

    def _plan(self, ctrl, q, qdot, metric, phi, h, D, K, accounted):
        """
        Plan the law and the correction for the interval the command will be held over.

        It starts d h after the sample (d the median first-application age, at most D).
        """
        prev = self._prev
        d = min(self._first_age_median, D)
        lead = d * h
        need_qddot = self.midpoint or lead > 0.0
        if need_qddot:
            # The torque held until this command applies: the last command if the last interval ran
            # normally, else the law's own torque at the sample.
            held = prev.tau if accounted else ctrl.evaluate_at(metric).tau
            qddot = ctrl.model.forward_dynamics(q, qdot, held).tolist()
        if lead > 0.0:
            metric = ctrl.trusted_metric(*_taylor(q, qdot, qddot, lead))
            phi = _phi(ctrl, metric.q)
        q_s, qdot_s, _, g_qdot, qq = metric
        # The predicted states come from checked ones: the law's own checks need not run again.
        if self.midpoint:
            law = ctrl.evaluate_at(ctrl.trusted_metric(*_taylor(q, qdot, qddot, lead + 0.5 * h)))
        else:
            law = ctrl.evaluate_at(metric)
        tau, steer = self._limit_steering(ctrl, q_s, law, h, D)
        lam, clipped = self._correction(ctrl, q_s, qdot_s, tau, phi, h, g_qdot, qq, K, D)
        if lam != 0.0:
            tau = tau + lam * g_qdot
        if not (math.isfinite(lam) and all_finite(tau.tolist())):
            raise FloatingPointError(f'non-finite command {tau.tolist()} (lambda = {lam})')
        return law, tau, lam, clipped, steer

    # ------------------------------------------------------------------ the account
    def _account(self, t: float, q: np.ndarray, v: list, applied, events):
        """Add the interval that ended at t to e if the states explain it: (accounted, why not)."""
        prev = self._prev
        if prev is None:
            return False, None
        dt = t - prev.t
        if not (0.0 < dt <= self.max_gap):
            self._charge_unmeasured(dt, prev)
            return False, None  # a repeated state, or the loop was not running
        tau = prev.tau if applied is None else np.asarray(applied, dtype=float)
        tl = tau.tolist()
        if tau.shape != q.shape or not all_finite(tl):
            raise ValueError(f'applied torque must be {q.size} finite numbers, got {tl}')
        dq = q - prev.q
        h = self.h  # before this step is learned: a short step is judged by the period so far
        why = self._implausible(dt, dq.tolist(), v, prev, tl)
        if why is None:
            self._learn_step(t, dt)
            if dt < MIN_PERIOD or (h is not None and dt < 0.5 * h):
                why = (
                    f'stamp step {dt:.3g} s is shorter than half the period '
                    f'({h or MIN_PERIOD:.3g} s)'
                )
        if why is not None:
            self._charge_unmeasured(dt, prev)
            self.stats['skipped'] += 1
            self._skipped_at.append(t)
            events.append(
                (
                    'skipped',
                    f'interval [{prev.t:.6f}, {t:.6f}] s left out of the energy account: {why}',
                )
            )
            return False, why
        self.stats['accounted'] += 1
        dE = float(tau.dot(dq)) + (_phi(prev.controller, q) - prev.phi)
        if not math.isfinite(dE):
            # Cannot come from checked states and torques: say so as ours.
            self._trip(
                t,
                f'internal: non-finite interval energy {dE} from checked states; the account is '
                'reset',
                events,
                reset=True,
            )
            return False, None
        j_before = self._last_applied
        j = self._identify(t, tl if applied is not None else None)
        tau_s = self._speed_torque(j) if self.speed is not None else None
        if tau_s is not None:  # the regulator's work is meant: its tank's, not the error's
            work = float(tau_s.dot(dq))
            dE -= work
            self.speed.account(work)
        # E_k - D_k, with D_k from the controller that made the command (parameters may change).
        self.energy_error += dE
        self.max_energy_error = max(self.max_energy_error, self.energy_error)
        if applied is not None and j_before is not None and j != j_before and h and dt > 1.5 * h:
            self.uncertainty += self._gap_uncertainty(dt, tau, prev.qdot, v, j_before, j)
        return True, None

    def _speed_torque(self, j):
        """Return tau_s of the command applied (stamp j; None: the last one sent), or None."""
        if j is None:
            return self._last_speed
        sent = self._speed_sent
        if not sent or not sent[0][0] <= j <= sent[-1][0]:  # no regulator in that command
            return None
        return next((ts for tj, ts in reversed(sent) if tj == j), None)

    def _charge_unmeasured(self, dt: float, prev) -> None:
        """Charge the tank the most tau_s could have done over an interval not measured."""
        tau_s = self._speed_torque(None)
        if tau_s is not None and dt > 0.0:
            self.speed.account(abs(float(tau_s.dot(np.asarray(prev.qdot)))) * dt)

    def _gap_uncertainty(self, dt, tau, a, b, j_before, j) -> float:
        """
        Return the most energy the account may have missed over a gap of lost states.

        dt spans m > 1 intervals). The effort covers the last interval only; each of the m
        - 1 before it held one of the commands c from the one applied before the gap
        (j_before) to the last one's (j; any later one if the effort matched none), which
        the lost states would have told. Taking tau for them misses (c - tau) . Delta q_i,
        with Delta q_i = h qdot_i (qdot_i interpolated between the endpoint velocities a,
        b) up to |b - a| h per joint (the velocity's change over the gap bounds its
        departure from the interpolation).
        """
        h = self.h
        m = round(dt / h) if h else 1
        cands = [c for tj, c in self._sent if j_before <= tj and (j is None or tj < j)]
        if m <= 1 or not cands:
            return 0.0
        tl = tau.tolist()
        dv = [abs(y - x) for x, y in zip(a, b)]
        total = 0.0
        for i in range(m - 1):
            f = (i + 0.5) / m
            vi = [x + f * (y - x) for x, y in zip(a, b)]
            total += h * max(
                abs(sum((ci - ti) * wi for ci, ti, wi in zip(c, tl, vi)))
                + sum(abs(ci - ti) * di for ci, ti, di in zip(c, tl, dv))
                for c in cands
            )
        return total

    def _implausible(self, dt: float, dq: list, v: list, prev, tl: list) -> str | None:
        """Why the interval cannot be what the states say (positions, effort), or None."""
        tol = self.position_tolerance
        for i, (x, a, b) in enumerate(zip(dq, prev.qdot, v)):
            if abs(x - 0.5 * (a + b) * dt) > max(abs(a), abs(b)) * dt + tol:
                return (
                    f'joint {i} moved {x:.6g} but its velocities ({a:.6g}, {b:.6g}) explain '
                    f'{0.5 * (a + b) * dt:.6g} over {dt:.3g} s (a wrap, re-homing or a corrupt '
                    'state?)'
                )
        biggest = self._peaks.value(self._n_sent - COMMAND_MEMORY + 1)
        if self._n_sent and (peak := max(map(abs, tl))) > EFFORT_FACTOR * biggest + 1e-9:
            return (
                f'the reported effort {tl} (largest {peak:.6g} N m) is more than '
                f'{EFFORT_FACTOR:g} times every recent command (largest {biggest:.6g} N m)'
            )
        return None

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

    # ------------------------------------------------------------------ the supervisor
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
                'removes '
                f'1/{D + 1} of it per sample): the loop is not what the plan assumes',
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
            self.stats['fallbacks'] += 1
            events.append(
                ('warning', f'energy mode falls back to plain hold for {wait:g} s: {why}')
            )
        self._fallback_until = t + wait

    # ------------------------------------------------------------------ the plan
    def _limit_steering(self, ctrl, q, terms, h, D):
        """
        Bound the work of the held steering torque tau_a.

        Held for h, tau_a does the work W = 1/2 h^2 |tau_a|^2 (in g^-1) on top of its continuous
        zero, whichever way it steers. Scale tau_a as a whole vector (still power continuous) so
        that
        - W stays within what one sample's correction can remove (max_speed_change U_k): the held
          steering turns the velocity by at most ~ sqrt(max_speed_change) rad per sample;
        - in a loop with delay or held commands (D > 0), where the plan takes out only 1/(D + 1) of
          e per sample so that sampling errors build up to ~ (D + 1) W, (D + 1) W stays within
          steering_tolerance U_k: the loop steers more gently where the steering is strong (a field
          turning fast, near |w| -> 0; a large misalignment) and not at all elsewhere.
        """
        tau_a = terms.tau_a
        if terms.switched_off or not ctrl.enabled:
            return terms.tau, 1.0
        work = 0.5 * h * h * float(tau_a.dot(ctrl.model.inverse_mass_times(q, tau_a)))
        kinetic = 0.5 * terms.qq
        s = 1.0
        if work > self.max_speed_change * kinetic:
            s = math.sqrt(self.max_speed_change * kinetic / work)
        if D > 0 and (D + 1) * work > self.steering_tolerance * kinetic:
            s = min(s, math.sqrt(self.steering_tolerance * kinetic / ((D + 1) * work)))
        if s == 1.0:
            return terms.tau, 1.0
        tau = terms.tau - (1.0 - s) * tau_a
        if ctrl.torque_limits is not None:  # less tau_a may uncover more of -dU: limit again
            G = ctrl.model.gravity_torque(terms.q)  # the compensation in terms.tau
            r = over((tau - G).tolist(), ctrl.torque_limits)
            if r > 1.0:
                tau = G + (tau - G) * (1.0 / r)
        return tau, s

    def _correction(self, ctrl, q, qdot, tau, phi, h, g_qdot, qq, K, D):
        """
        Solve for lambda of the correction tau' = tau + lambda g qdot.

        Lambda for tau' = tau + lambda g qdot (qq = <qdot, qdot> = 2 U_k), removing K of e and all
        of the interval's own predicted error; returns (lambda, clipped).
        """
        model = ctrl.model
        lam_max = self.max_speed_change / (h * (D + 1))
        e = self.energy_error
        if not qq > 0.0:
            return 0.0, e != 0.0
        # qddot is affine in the torque and qddot(tau + lambda g qdot) = qddot(tau) + lambda qdot,
        # so Delta q(lambda) = dq0 + 1/2 h^2 lambda qdot, and the predicted interval error is
        #   f(lambda) = (tau + lambda g qdot) . Delta q(lambda) + Phi(q + Delta q(lambda)) - Phi(q)
        #             ~ c0 + b lambda + a lambda^2,
        # with dPhi/dlambda ~ 1/2 h dphi0 (dPhi along qdot is first order in h).
        hh2 = 0.5 * h * h
        v, tl = qdot.tolist(), tau.tolist()
        dq0 = [h * x + hh2 * y for x, y in zip(v, model.forward_dynamics(q, qdot, tau).tolist())]
        dphi0 = _phi(ctrl, q + np.array(dq0)) - phi if _has_phi(ctrl) else 0.0
        a = hh2 * qq
        b = dot(g_qdot.tolist(), dq0) + hh2 * dot(tl, v) + 0.5 * h * dphi0
        c = dot(tl, dq0) + dphi0 + K * e  # solve K e + f(lambda) = 0
        if not b > 0.0:
            return 0.0, True
        disc = b * b - 4.0 * a * c
        lam = -2.0 * c / (b + math.sqrt(disc)) if disc >= 0.0 else -c / b
        lo, hi = -lam_max, lam_max
        if ctrl.torque_limits is not None:
            # |tau_i + lambda (g qdot)_i| <= max(limit_i, |tau_i|): the correction never adds to
            # an excess.
            for t_i, g_i, limit in zip(tl, g_qdot.tolist(), ctrl.torque_limits):
                if g_i != 0.0:
                    bound = max(limit, abs(t_i))
                    l1, l2 = (-bound - t_i) / g_i, (bound - t_i) / g_i
                    lo, hi = max(lo, min(l1, l2)), min(hi, max(l1, l2))
        clipped = not (lo <= lam <= hi)
        return min(max(lam, lo), hi), clipped


class _WindowMax:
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


def _within_limits(lam: float, tau: np.ndarray, g_qdot: np.ndarray, limits) -> float:
    """Return lam scaled so that |tau + lam g qdot| stays within the torque limits (if any)."""
    if lam == 0.0 or limits is None:
        return lam
    for t_i, d_i, lim in zip(tau.tolist(), g_qdot.tolist(), limits):
        step = lam * d_i
        if abs(t_i + step) > lim and step != 0.0:
            room = (math.copysign(lim, step) - t_i) / d_i  # lam that reaches the limit
            lam = room if abs(room) < abs(lam) and room * lam > 0.0 else 0.0
    return lam


def _taylor(q: np.ndarray, qdot: np.ndarray, qddot: list, s: float):
    """Return the state s seconds on: q + s qdot + 1/2 s^2 qddot, qdot + s qddot."""
    v, hs = qdot.tolist(), 0.5 * s * s
    return (
        np.array([x + s * y + hs * a for x, y, a in zip(q.tolist(), v, qddot)]),
        np.array([y + s * a for y, a in zip(v, qddot)]),
    )


def _has_phi(ctrl: PassiveController) -> bool:
    return ctrl.field.has_potential or ctrl.model.gravity_enabled


def _phi(ctrl: PassiveController, q) -> float:
    """
    Return Phi = U - V.

    Phi = U - V: minus the potential of the energy the continuous law exchanges (U of the field, V
    the gravity the model compensates); zero for a pure curve field without gravity.
    """
    if not _has_phi(ctrl):
        return 0.0
    return float(ctrl.field.U(ctrl.model, q)) - ctrl.model.gravity_potential(q)


#: Phi = U - V of a controller at q: its storage, for the analyses of recorded runs.
storage = _phi


def check_max_speed_change(value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f'energy_correction.max_speed_change must be a number, got {value!r}'
        ) from None
    if not (0.0 < v <= 1.0):
        raise ValueError(f'energy_correction.max_speed_change must be in (0, 1], got {value!r}')
    return v
