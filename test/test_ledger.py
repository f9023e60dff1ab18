"""
The energy mode's ledger (control/energy_mode/ledger.py): its windows and its identification.

The mode's behaviour with the ledger is test_sampled's and test_sampled_realtime's; here are the
rules the ledger keeps, checked against their definitions computed by brute force.
"""

import math

import numpy as np
from passive_compensation_ros.control.energy_mode import ledger
from passive_compensation_ros.control.energy_mode.ledger import Ledger


def _account(led, t, dt, tau, applied, period=1e-3):
    x, dq = np.zeros(tau.size), np.empty(tau.size)
    while (found := ledger.account(
        led.F, led.N, led.sent_t, led.sent_tau, led.sent_peak, led.steps, led.ages, led.ident,
        led.wk, led.wv, t, dt, x, x, x, x, tau, applied, 1e-3, period, 0.0, dq,
    )) == ledger.NEEDS_ROOM:
        led.grow()
    return found


def test_a_window_is_the_largest_value_added_since(rng):
    """
    _win_add / _win_value: the max over the entries added at or after ``since``, or 0.

    ``since`` never goes back (t - a memory: what is older is forgotten for good).
    """
    led = Ledger(1, capacity=8)
    added = []
    for k in range(400):
        t, v = 0.01 * k, float(rng.integers(0, 50))
        if led.N[ledger.W_SIZE + ledger.AGE] >= led.wk.shape[1] - 1:
            led.grow()  # as account() asks for it
        ledger._win_add(led.wk, led.wv, led.N, ledger.AGE, t, v)
        added.append((t, v))
        since = t - 0.3
        want = max((x for s, x in added if s >= since), default=0.0)
        assert ledger._win_value(led.wk, led.wv, led.N, ledger.AGE, since) == want


def test_growing_the_windows_keeps_the_ledger_exact():
    """Windows that had to grow 6 times (4 to 256 entries) hold what roomy ones hold, in order."""
    small, big = Ledger(2, capacity=4), Ledger(2, capacity=4096)
    for k in range(150):
        tau = np.array([1.0 + k, -2.0])
        t = 1e-3 * k + 1e-7 * k * k  # steps growing: every one stays in the shortest-step window
        for led in (small, big):
            ledger.record(led.N, led.sent_t, led.sent_tau, led.sent_peak, t, tau)
            applied = led.sent_tau[(k - 3) % ledger.COMMAND_MEMORY] if k > 3 else tau
            _account(led, t + 1e-3, 1e-3 + 2e-7 * k, applied.copy(), True)
    assert small.wk.shape[1] == 256 and big.wk.shape[1] == 4096
    assert np.array_equal(small.F, big.F, equal_nan=True) and np.array_equal(small.N[:15],
                                                                             big.N[:15])
    for w in range(3):  # the same entries, oldest first
        assert np.array_equal(_entries(small, w), _entries(big, w))


def _entries(led, w):
    head, size = led.N[ledger.W_HEAD + w], led.N[ledger.W_SIZE + w]
    return led.wv[w, (head + np.arange(size)) % led.wk.shape[1]]


def test_the_command_applied_is_the_newest_equal_one_and_its_age_is_in_samples():
    """
    The effort of a command answered 3 samples ago: identified by its stamp, age 2 (h = 1 ms).

    Age = round((t - stamp) / h) - 1: 0 for the command of the last sample (on time). D, H of
    hold() are the largest such age and how long it was held after its first interval.
    """
    h, led = 1e-3, Ledger(2)
    sent = [np.array([0.1 * k, 1.0]) for k in range(10)]
    for k, tau in enumerate(sent):
        ledger.record(led.N, led.sent_t, led.sent_tau, led.sent_peak, k * h, tau)
    t = 10 * h
    assert _account(led, t, h, sent[7].copy(), True) == ledger.ACCOUNTED_OK
    assert led.N[ledger.HAS_J] and led.F[ledger.J] == 7 * h
    D, H = ledger.hold(led.N, led.ident, led.wk, led.wv, t, 1.0, 0)
    assert led.N[ledger.FIRST_AGE] == 2 == D and H == 0
    # the same command again one sample later: age 3, held 1 interval after its first
    assert _account(led, t + h, h, sent[7].copy(), True) == ledger.ACCOUNTED_OK
    assert ledger.hold(led.N, led.ident, led.wk, led.wv, t + h, 1.0, 0) == (3, 1)
    # an effort that matches no command is unidentified; on time (None) is the newest
    assert _account(led, t + 2 * h, h, np.array([0.123, 1.0]), True) == ledger.ACCOUNTED_OK
    assert not led.N[ledger.HAS_J] and led.count(ledger.UNIDENTIFIED) == 1
    assert _account(led, t + 3 * h, h, sent[9].copy(), False) == ledger.ACCOUNTED_OK
    assert led.F[ledger.J] == 9 * h
    assert led.sent()[-1] == (9 * h, sent[9].tolist()) and len(led.sent()) == 10


def test_an_effort_beyond_every_recent_command_and_a_short_step_are_left_out():
    """EFFORT_FACTOR x the largest recent |tau_i| (+1e-9), and a step under half the period."""
    led = Ledger(2)
    ledger.record(led.N, led.sent_t, led.sent_tau, led.sent_peak, 0.0, np.array([3.0, -4.0]))
    big = np.array([0.0, 8.0 + 2e-9])
    assert _account(led, 1e-3, 1e-3, big, True) == ledger.EFFORT_TOO_LARGE
    assert led.F[ledger.PEAK] == 8.0 + 2e-9 and led.F[ledger.BIGGEST] == 4.0
    assert _account(led, 1e-3, 1e-3, np.array([0.0, 8.0]), True) == ledger.ACCOUNTED_OK
    assert _account(led, 1.4e-3, 0.4e-3, np.array([3.0, -4.0]), True) == ledger.SHORT_STEP
    assert _account(led, 1.5e-3, 1e-3, np.array([math.nan, 0.0]), True) == (
        ledger.NONFINITE_EFFORT)
