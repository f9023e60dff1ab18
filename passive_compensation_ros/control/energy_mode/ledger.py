"""
The energy mode's ledger: what it remembers between samples, in arrays, stepped compiled.

It is the bookkeeping of account.py and delay.py (their docstrings hold the why): the commands
sent, to identify which one the robot applied and how late; the stamp steps, for the period h;
the first-application ages, for where the hold interval starts; the ages of late commands within
hold_memory, for D and H. In deques of Python objects this cost more per sample than the law it
wraps; here they are ring buffers and monotonic windows (the largest value added since a time,
O(1) per sample) in numpy arrays, and one call of ``account`` does the interval's common path.
The rules and their order are the deques' own, so the numbers are the same to the last bit
(test_sampled runs the mode uncompiled against compiled). What needs words (the reasons an
interval is left out, the events) stays in Python and reads the slots below.
"""

from __future__ import annotations

import math

import numpy as np

from .kernels import interval
from .settings import COMMAND_MEMORY, EFFORT_FACTOR, LEARNING_WINDOW, MIN_PERIOD, PERIOD_MEMORY
from ...fields.kernels import njit

# Float slots. LEARNED is nan until a period is learned; J (the stamp of the command identified)
# and LAST_APPLIED (the stamp of the command applied before) mean something only if their flags
# (HAS_J, HAS_LAST) in the int slots N are set.
LEARNED, SHORTEST, LAST_APPLIED, J, J_BEFORE, H_BEFORE, ENERGY, PEAK, BIGGEST = range(9)
# Int slots: counters, flags, and each window's head and size (at W_HEAD + w, W_SIZE + w)
(N_SENT, N_STEPS, N_AGES, N_LATE_FIRST, AGE_MEDIAN, FIRST_AGE, N_SEEN, N_IDENTIFIED, ACCOUNTED,
 IDENTIFIED, UNIDENTIFIED, BAD, HAS_LAST, HAS_J, HAD_BEFORE) = range(15)
W_HEAD, W_SIZE = 15, 18  # + the window's number (3 windows)
N_INT = W_SIZE + 3
# The windows: the shortest stamp step (negated) within PERIOD_MEMORY; the age of late commands
# and how many intervals each was held after its first, within hold_memory
STEP, AGE, HELD = range(3)
# What account() found: the interval was accounted, or why not
(ACCOUNTED_OK, NEEDS_ROOM, NONFINITE_EFFORT, UNEXPLAINED, EFFORT_TOO_LARGE, SHORT_STEP,
 NONFINITE_ENERGY) = range(7)
IDENTIFY_WINDOW = 100  # recent intervals kept to tell whether the efforts identify commands


@njit(cache=True, error_model='numpy')
def _win_add(wk, wv, N, w, t, v):
    """Add (t, v) to window w, dropping the entries it outlasts (<= v): their max is v."""
    cap = wk.shape[1]
    head, size = N[W_HEAD + w], N[W_SIZE + w]
    while size > 0 and wv[w, (head + size - 1) % cap] <= v:
        size -= 1
    k = (head + size) % cap
    wk[w, k], wv[w, k] = t, v
    N[W_SIZE + w] = size + 1


@njit(cache=True, error_model='numpy')
def _win_value(wk, wv, N, w, since):
    """Return the largest value added to window w at or after ``since`` (0 if none)."""
    cap = wk.shape[1]
    head, size = N[W_HEAD + w], N[W_SIZE + w]
    while size > 0 and wk[w, head] < since:
        head, size = (head + 1) % cap, size - 1
    N[W_HEAD + w], N[W_SIZE + w] = head, size
    return wv[w, head] if size > 0 else 0.0


@njit(cache=True, error_model='numpy')
def period_of(F, period):
    """Return h: the given period (nan: none) unless shorter stamps were learned; nan: unknown."""
    learned = F[LEARNED]
    if period == period and (learned != learned or learned > 0.8 * period):
        return period
    return learned


@njit(cache=True, error_model='numpy')
def _learn_step(F, N, steps, wk, wv, t, dt):
    """DelayIdentification.h's rule: the median of the recent steps within 1.5 x the shortest."""
    W = steps.size
    n = N[N_STEPS]
    steps[n % W] = dt
    N[N_STEPS] = n + 1
    _win_add(wk, wv, N, STEP, t, -dt)
    shortest = -_win_value(wk, wv, N, STEP, t - PERIOD_MEMORY)
    if F[LEARNED] == F[LEARNED] and n + 1 >= W and (
        N[ACCOUNTED] % 8 != 0 and shortest == F[SHORTEST]
    ):
        return  # nothing new to learn: recomputed every 8th step or on a new shortest
    F[SHORTEST] = shortest
    kept = steps[:min(n + 1, W)]
    band = np.sort(kept[kept < 1.5 * shortest])
    if band.size >= 3:
        F[LEARNED] = band[band.size // 2]
    elif F[LEARNED] != F[LEARNED]:
        F[LEARNED] = np.sort(kept)[kept.size // 2]


@njit(cache=True, error_model='numpy')
def _identify(F, N, sent_t, sent_tau, ident, ages, wk, wv, t, tau, has_applied, h):
    """DelayIdentification._identify: the command applied (J, HAS_J) and its age."""
    C, ns = sent_t.size, N[N_SENT]
    found, j = False, 0.0
    for back in range(min(ns, C)):  # newest first: on time is the first one compared
        k = (ns - 1 - back) % C
        same = True
        if has_applied:
            for i in range(tau.size):
                if sent_tau[k, i] != tau[i]:
                    same = False
                    break
        if same:
            found, j = True, sent_t[k]
            break
    seen, Wi = N[N_SEEN], ident.size
    if seen >= Wi:
        N[N_IDENTIFIED] -= ident[seen % Wi]
    ident[seen % Wi] = found
    N[N_SEEN], N[N_IDENTIFIED] = seen + 1, N[N_IDENTIFIED] + found
    N[HAS_J], F[J] = found, j
    if not found:
        N[UNIDENTIFIED] += 1
        return
    N[IDENTIFIED] += 1
    age = max(0, int(np.rint((t - j) / h)) - 1) if h > 0.0 else 0  # rint: Python's round
    if not (N[HAS_LAST] and j == F[LAST_APPLIED]):
        W, na = ages.size, N[N_AGES]
        if na >= W:
            N[N_LATE_FIRST] -= ages[na % W] > 0
        ages[na % W] = age
        N[N_AGES], N[N_LATE_FIRST] = na + 1, N[N_LATE_FIRST] + (age > 0)
        m = min(na + 1, W)
        # The median of ages >= 0 is 0 while most are: sorted only when commands come late.
        N[AGE_MEDIAN] = 0 if 2 * N[N_LATE_FIRST] < m else np.sort(ages[:m])[m // 2]
        F[LAST_APPLIED], N[HAS_LAST], N[FIRST_AGE] = j, 1, age
    if age > 0:
        _win_add(wk, wv, N, AGE, t, age)
        _win_add(wk, wv, N, HELD, t, age - N[FIRST_AGE])  # intervals it was applied before this


@njit(cache=True, error_model='numpy')
def account(F, N, sent_t, sent_tau, sent_peak, steps, ages, ident, wk, wv, t, dt, q, prev_q,
            prev_qdot, qdot, tau, has_applied, tolerance, period, dphi, dq):
    """
    Step the ledger over the interval that ended at t; return ACCOUNTED_OK or why not.

    Account._account from the interval's check on (dt is within (0, max_gap]; tau the torque
    applied, dphi = Phi(q) - Phi(prev q)). Accounted: ENERGY = tau . dq + dphi, the command
    applied identified (HAS_J, J; J_BEFORE, HAD_BEFORE the one before). NEEDS_ROOM changes nothing:
    a window is full (Ledger grows them).
    """
    for w in range(3):  # each window gains at most one entry here
        if N[W_SIZE + w] >= wk.shape[1] - 1:
            return NEEDS_ROOM
    for i in range(tau.size):
        if not math.isfinite(tau[i]):
            return NONFINITE_EFFORT
    bad, work = interval(q, prev_q, prev_qdot, qdot, dt, tolerance, tau, dq)
    h = period_of(F, period)  # before this step is learned: a short step is judged by the period
    F[H_BEFORE] = h
    if bad >= 0:
        N[BAD] = bad
        return UNEXPLAINED
    ns = N[N_SENT]
    biggest = 0.0
    for k in range(min(ns, sent_peak.size)):  # the last COMMAND_MEMORY commands
        biggest = max(biggest, sent_peak[k])
    F[BIGGEST] = biggest
    if ns:
        peak = abs(tau[0])
        for i in range(1, tau.size):
            peak = max(peak, abs(tau[i]))
        if peak > EFFORT_FACTOR * biggest + 1e-9:
            F[PEAK] = peak
            return EFFORT_TOO_LARGE
    _learn_step(F, N, steps, wk, wv, t, dt)
    if dt < MIN_PERIOD or (h == h and dt < 0.5 * h):
        return SHORT_STEP
    N[ACCOUNTED] += 1
    F[ENERGY] = work + dphi
    if not math.isfinite(F[ENERGY]):
        return NONFINITE_ENERGY
    F[J_BEFORE], N[HAD_BEFORE] = F[LAST_APPLIED], N[HAS_LAST]
    _identify(F, N, sent_t, sent_tau, ident, ages, wk, wv, t, tau, has_applied,
              period_of(F, period))
    return ACCOUNTED_OK


@njit(cache=True, error_model='numpy')
def record(N, sent_t, sent_tau, sent_peak, t, tau):
    """Remember the command tau sent at the sample of stamp t (the oldest of them forgotten)."""
    C, ns = sent_t.size, N[N_SENT]
    k = ns % C
    sent_t[k] = t
    peak = abs(tau[0])
    for i in range(tau.size):
        sent_tau[k, i] = tau[i]
        peak = max(peak, abs(tau[i]))
    sent_peak[k] = peak
    N[N_SENT] = ns + 1


@njit(cache=True, error_model='numpy')
def hold(N, ident, wk, wv, t, hold_memory, assumed_delay):
    """Return (D, H) within hold_memory before t: see DelayIdentification.hold."""
    d = int(_win_value(wk, wv, N, AGE, t - hold_memory))
    held = int(_win_value(wk, wv, N, HELD, t - hold_memory))
    seen = min(N[N_SEEN], ident.size)
    if seen >= 10 and 2 * N[N_IDENTIFIED] < seen:
        d = held = max(d, assumed_delay)  # the efforts do not tell: assume
    return d, held


class Ledger:
    """The arrays the kernels above step, for a robot of n joints."""

    def __init__(self, n: int, capacity: int = 256):
        self.F = np.full(BIGGEST + 1, math.nan)
        self.N = np.zeros(N_INT, dtype=np.int64)
        self.sent_t = np.zeros(COMMAND_MEMORY)
        self.sent_tau = np.zeros((COMMAND_MEMORY, n))
        self.sent_peak = np.zeros(COMMAND_MEMORY)
        self.steps = np.zeros(LEARNING_WINDOW)
        self.ages = np.zeros(LEARNING_WINDOW, dtype=np.int64)
        self.ident = np.zeros(IDENTIFY_WINDOW, dtype=np.int64)
        self.wk, self.wv = np.zeros((3, capacity)), np.zeros((3, capacity))

    def grow(self) -> None:
        """Double the windows' room, their entries kept in order."""
        cap = self.wk.shape[1]
        wk, wv = np.zeros((3, 2 * cap)), np.zeros((3, 2 * cap))
        for w in range(3):
            head, size = self.N[W_HEAD + w], self.N[W_SIZE + w]
            idx = (head + np.arange(size)) % cap
            wk[w, :size], wv[w, :size] = self.wk[w, idx], self.wv[w, idx]
            self.N[W_HEAD + w] = 0
        self.wk, self.wv = wk, wv

    def sent(self) -> list:
        """Return the commands remembered, oldest first: [(stamp, tau as a list)]."""
        ns, C = int(self.N[N_SENT]), self.sent_t.size
        return [(float(self.sent_t[k % C]), self.sent_tau[k % C].tolist())
                for k in range(max(0, ns - C), ns)]

    def count(self, slot: int) -> int:
        return int(self.N[slot])


def warm_up() -> None:
    """Compile (or load from numba's cache) the ledger's kernels, outside any sample."""
    led, x = Ledger(2), np.ones(2)
    for k in range(3):
        record(led.N, led.sent_t, led.sent_tau, led.sent_peak, 1e-3 * k, x)
        account(led.F, led.N, led.sent_t, led.sent_tau, led.sent_peak, led.steps, led.ages,
                led.ident, led.wk, led.wv, 1e-3 * (k + 1), 1e-3, x, x, x, x, x, k % 2 == 1,
                1e-3, 1e-3 if k else math.nan, 0.0, np.empty(2))
        hold(led.N, led.ident, led.wk, led.wv, 1e-3 * k, 2.0, 0)
        period_of(led.F, 1e-3 if k else math.nan)
