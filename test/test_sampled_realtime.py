"""
The energy mode in a real-time loop.

The energy mode in a real-time loop (control.energy_mode, 'Real-time loops'): commands
applied late or held, a supervisor that falls back to plain hold, and an account no single message
can poison. The loops run offline with robot_sim's own CommandChannel (test_robot_sim checks that
the lockstep node equals them).
"""

import functools
import math

from conftest import FIG6_Q0, FIG6_QDOT0, ROOT
import numpy as np
from passive_compensation_ros import (
    ConstantField,
    PassiveController,
    RK4Integrator,
    RobotModel,
    SampledPassiveController,
)
from passive_compensation_ros.sim.channel import CommandChannel
from passive_compensation_ros.studies.reference import scenario_sampled
import pytest

CASES = {
    'on time': {},
    'delay 1': {'command_delay': 1},
    'delay 2': {'command_delay': 2},
    'late 0.2, burst 1': {'late_probability': 0.2, 'late_burst': 1},
    'late 0.2, burst 5': {'late_probability': 0.2, 'late_burst': 5},
    'late 0.2, burst 20': {'late_probability': 0.2, 'late_burst': 20},
}


@functools.lru_cache(maxsize=None)
def fig(name, case, correction):
    """
    Run 4 s of a scenario at 1 kHz under one of robot_sim's lockstep timings.

    4 s of the scenario at 1 kHz (Fig. 6: the push moved to t = 2 s), as robot_sim's lockstep with
    the case's timing runs it.
    """
    return scenario_sampled(
        str(ROOT / 'config' / f'{name}.yaml'),
        1000.0,
        correction=correction,
        duration=4.0,
        push_at=2.0,
        channel=CASES[case],
    )[0]


# ---------------------------------------------------------------------- the theory
@pytest.mark.parametrize('D', [1, 2, 5, 20])
def test_removing_one_over_d_plus_one_of_e_is_stable_for_any_hold_up_to_d(D):
    """
    Removing 1/(D + 1) of e per sample is stable for any hold up to D.

    e_k+1 = e_k - K e_k-a_k: the error each command corrects reaches the robot a_k <= D samples
    late (held commands: a_k grows by one per tick). With K (D + 1) = 1 < 3/2 + 1/(2(D + 1)) it
    decays for any such delay sequence; the deadbeat K = 1 does not (a fixed delay of 2: a root of
    z^3 - z^2 + 1 = 0 has |z| = 1.15).
    """
    rng = np.random.default_rng(D)

    def final(K, delays):
        e = [1.0] * (D + 1)
        for a in delays:
            e.append(e[-1] - K * e[-1 - a])
        return abs(e[-1])

    for _ in range(20):
        delays, a = [], 0
        while len(delays) < 4000:  # holds of random length up to D, then on time
            burst = int(rng.integers(0, D + 1)) if rng.random() < 0.3 else 0
            delays += list(range(a, a + burst + 1)) if burst else [0]
        # K = 1 / (D + 1) at 4000 samples: the slowest mode decays like (1 - 1/(e (D+1)))^k -> <
        # 1e-6.
        assert final(1.0 / (D + 1), delays[:4000]) < 1e-6
    if D >= 2:
        assert final(1.0, [2] * 4000) > 1e6


# ---------------------------------------------------------------------- the loop it sees
def test_the_effort_tells_which_command_was_applied(arm):
    ctrl = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    # A delay of 2: robot_sim holds the first answer over the first 3 intervals (its handshake),
    # then every command is applied once, 2 samples late: D = 2, and H back to 0 once hold_memory
    # has passed.
    for channel, delay, hold in (
        (CommandChannel(2, delay=2), 2, 0),
        (CommandChannel(2, late_probability=0.2, late_burst=5, seed=1), 5, 5),
    ):
        s = SampledPassiveController(ctrl, period=1e-3, hold_memory=0.2)
        integ = RK4Integrator(arm, 1e-3)
        q, v, applied = FIG6_Q0.copy(), FIG6_QDOT0.copy(), None
        for k in range(500):
            out = s.command(k * 1e-3, q, v, applied)
            channel.offer(k, out.tau)
            applied = channel.take(k)[0]
            q, v = integ.step(q, v, applied)
        assert (out.delay, out.hold) == (delay, hold)
        assert out.gain == pytest.approx(1.0 / (delay + 1))
        assert s.stats['identified'] == 499 and s.stats['unidentified'] == 0


# ---------------------------------------------------------------------- delay and jitter
#: Where the 1e-4 target is not met, the bound and why (measured, 4 s runs: mode / plain hold).
NOT_MET = {
    # The first hold comes at t = 2 ms, before any was seen: 17 ticks of Fig. 6's start steering
    # (|tau_a| = 1.7 N m) held put 8.3e-4 e0 in (plain hold: the same, then 1.2e-2); taken out in
    # 0.5 s, but the 4 s run's push comes before the slow plan (K = 1/21) has removed all: 2.9e-4
    # after it.
    ('late 0.2, burst 20', 'fig6_lines'): 2e-3,
    # 45 % and 68 % of ticks held: Fig. 7's spring -dU is held too (6.6e-4 and 3.2e-3; plain hold
    # 4.2e-2 and a 10-fold energy gain).
    ('late 0.2, burst 5', 'fig7_potential'): 1e-3,
    ('late 0.2, burst 20', 'fig7_potential'): 5e-3,
}


@pytest.mark.parametrize('case', list(CASES))
def test_delay_and_held_commands_keep_the_energy(case):
    """
    Keep the energy under each of robot_sim's lockstep timings.

    Fig. 6 and Fig. 7 (4 s at 1 kHz) under each of robot_sim's lockstep timings: the energy the
    paper keeps constant stays within 1e-4 of its start value plus the push's work, before and
    after the push, except where NOT_MET says; and it never strays more than under plain hold in
    the same loop (by 20x to 3000x less, measured). The 20 s figures are `python -m
    passive_compensation_ros.studies.bench --only 5`.
    """
    for name, keys in (
        ('fig6_lines', ('deviation_before_push', 'deviation_after_push')),
        ('fig7_potential', ('deviation',)),
    ):
        mode, plain = fig(name, case, True), fig(name, case, False)
        limit = NOT_MET.get((case, name), 1e-4)
        for key in keys:
            assert mode[key] <= plain[key] / 10, (name, key, mode[key], plain[key])
            assert mode[key] <= limit, (name, key, mode[key])


# ---------------------------------------------------------------------- what one message can do
K0 = 300  # the attack's sample


def _loop(correct, steps=1500, attack=None, hidden_delay=0, sign=1.0):
    """
    Run Fig. 6 at 1 kHz in lockstep under an attack on the messages.

    Fig. 6 at 1 kHz in lockstep; ``attack(k, t, q, v, effort)`` returns the messages the controller
    gets instead of the true state (the last answer is what the robot applies; none: it holds the
    last one). ``hidden_delay``: the robot applies each command that many samples late but reports
    it as applied at once (an effort interface that echoes the command); ``sign``: the robot
    applies (and reports) sign * the command. Returns (kinetic energy per sample, the mode, the
    commands it published, its log events).
    """
    arm = RobotModel.two_link()
    s = SampledPassiveController(
        PassiveController(arm, ConstantField([1.0, -2.0]), 1.5), period=1e-3, correct=correct
    )
    integ = RK4Integrator(arm, 1e-3)
    q, v = FIG6_Q0.copy(), FIG6_QDOT0.copy()
    effort, held, queue, ek, sent, events = None, np.zeros(2), [], [], [], []
    for k in range(steps):
        t = k * 1e-3
        msgs = [(t, q, v, effort)] if attack is None else attack(k, t, q.copy(), v.copy(), effort)
        for m in msgs:
            try:
                out = s.command(*m)
            except ValueError:  # refused (the node logs it): no command
                continue
            assert np.all(np.isfinite(out.tau)) and np.isfinite(out.energy_error)
            held = sign * out.tau
            sent.append(out.tau)
            events += out.events
        queue.append(held)
        q, v = integ.step(q, v, queue[max(0, len(queue) - 1 - hidden_delay)])
        effort = held
        ek.append(arm.kinetic_energy(q, v))
    return np.array(ek), s, np.array(sent), events


def _once(k0, f):
    return lambda k, t, q, v, e: [f(t, q, v, e)] if k == k0 else [(t, q, v, e)]


def _shift(dq):
    return lambda t, q, v, e: (t, q + np.array([dq, 0.0]), v, e)


ATTACKS = {
    'q1 = 1e10 once': _once(K0, lambda t, q, v, e: (t, np.array([1e10, q[1]]), v, e)),
    'q1 = -1e10 once': _once(K0, lambda t, q, v, e: (t, np.array([-1e10, q[1]]), v, e)),
    'q1 + 2 pi once': _once(K0, _shift(2 * math.pi)),
    'q1 + 2 pi from then on': lambda k, t, q, v, e: [
        _shift(2 * math.pi)(t, q, v, e) if k >= K0 else (t, q, v, e)
    ],
    'q1 - 2 pi from then on': lambda k, t, q, v, e: [
        _shift(-2 * math.pi)(t, q, v, e) if k >= K0 else (t, q, v, e)
    ],
    'effort +1e3 once': _once(K0, lambda t, q, v, e: (t, q, v, np.array([1e3, 1e3]))),
    'effort -1e3 once': _once(K0, lambda t, q, v, e: (t, q, v, np.array([-1e3, -1e3]))),
    'effort 1e308 twice': lambda k, t, q, v, e: [
        (t, q, v, np.array([1e308, 1e308]) if k in (K0, K0 + 1) else e)
    ],
    'a state 1 ns after': lambda k, t, q, v, e: (
        [(t, q, v, e)] + ([(t + 1e-9, q, v, e)] if k == K0 else [])
    ),
}


@functools.lru_cache(maxsize=None)
def _clean(correct):
    return _loop(correct)[0]


@pytest.mark.parametrize('attack', list(ATTACKS))
def test_no_single_message_poisons_the_account(attack):
    """
    No single message poisons the account.

    Each message, sent once (or a persistent offset from then on) at t = 0.3 s: the true kinetic
    energy moves from the unattacked run's by no more than plain hold's does under the same
    message, plus 1e-7 e0 (a left-out interval's own sampling error stays uncorrected: ~1e-9 e0
    measured), and no command is non-finite. Before: e = +1e10 J (braked to rest), 770 J, 7.2 J, a
    NaN command.
    """
    ek_mode, s, _, _ = _loop(True, attack=ATTACKS[attack])
    ek_plain = _loop(False, attack=ATTACKS[attack])[0]
    e0 = _clean(True)[0]
    dev_mode = np.max(np.abs(ek_mode - _clean(True))) / e0
    dev_plain = np.max(np.abs(ek_plain - _clean(False))) / e0
    assert dev_mode <= dev_plain + 1e-7, (dev_mode, dev_plain)
    assert s.stats['skipped'] >= 1 and not s.fallback
    assert s.h == pytest.approx(1e-3)  # the period is not learned from the attack


def test_a_non_finite_account_is_reported_as_internal_and_falls_back(arm):
    s = SampledPassiveController(
        PassiveController(arm, ConstantField([1.0, -2.0]), 1.5), period=1e-3
    )
    s.command(0.0, FIG6_Q0, FIG6_QDOT0)
    s.energy_error = math.nan  # as if the account itself had gone wrong
    out = s.command(1e-3, FIG6_Q0 + 1e-3 * FIG6_QDOT0, FIG6_QDOT0)
    assert out.fallback and np.all(np.isfinite(out.tau)) and out.energy_error == 0.0
    assert any(level == 'warning' and 'internal' in text for level, text in out.events)
    np.testing.assert_array_equal(out.tau, out.terms.tau)  # plain hold: the law at the sample


def test_a_miswired_actuator_trips_the_supervisor():
    """
    A miswired actuator trips the supervisor.

    A robot that applies (and reports) every torque with the wrong sign: each correction adds to e
    instead of removing it. The supervisor falls back to plain hold once |e| passes fallback_error
    (1 %) of the energy and grew, says so, resumes after resume_after and trips again, each wait
    twice the last: what the mode puts in beyond plain hold is about fallback_error per trip
    (measured 1.1 %: the trip comes one sample after |e| crosses it).
    """
    ek, s, _, events = _loop(True, steps=8000, sign=-1.0)
    ek_plain = _loop(False, steps=8000, sign=-1.0)[0]
    assert s.stats['fallbacks'] >= 2
    trips = [text for level, text in events if 'falls back' in text]
    assert len(trips) == s.stats['fallbacks'] and 'grew over the last' in trips[0]
    assert 'for 1 s' in trips[0] and 'for 2 s' in trips[1]
    assert any('resumed' in text for _, text in events)
    assert np.max(ek - ek_plain) <= 1.5 * 0.01 * ek.max() * s.stats['fallbacks']


def test_an_effort_that_echoes_the_command_blinds_the_account_but_is_no_worse_than_plain_hold():
    """
    An effort that echoes the command blinds the account, no worse than plain hold.

    A robot that applies each command 3 samples late but reports it as applied at once (an effort
    interface that echoes the command): the account sees no error and the true energy drifts as
    under plain hold, never more (measured 6.4e-3 against 7.5e-3 over 4 s). The effort must be what
    was applied: the README says so.
    """
    ek_mode, s, sent, _ = _loop(True, steps=4000, hidden_delay=3)
    ek_plain = _loop(False, steps=4000, hidden_delay=3)[0]
    e0 = ek_plain[0]
    assert np.max(np.abs(ek_mode - e0)) <= np.max(np.abs(ek_plain - e0))
    assert np.all(np.abs(sent) < 2)  # 1.3 N m nominal: the correction never ran away


@pytest.mark.parametrize('late', [False, True], ids=['on time', 'late before each gap'])
def test_what_a_gap_of_lost_states_may_hide_is_within_the_reported_uncertainty(late):
    """
    What a gap of lost states may hide stays within the reported uncertainty.

    Fig. 6 at 1 kHz for 2 s in lockstep, every fifth state lost (the controller never sees it). The
    effort after the gap covers its last interval only; the first one held the gap's command (on
    time) or, late, the one before it. The true energy error, summed from what was applied (a
    constant field, no gravity: Phi = 0), equals the account to rounding when on time; late, the
    account misses (c_old - c) . Delta q per gap, and that stays within ``uncertainty``, which is
    also not wildly loose (measured: 0.97 of it missed, 4.0e-4 e0 over 400 gaps; on time 1e-18 e0).
    """
    arm = RobotModel.two_link()
    s = SampledPassiveController(
        PassiveController(arm, ConstantField([1.0, -2.0]), 1.5), period=1e-3
    )
    integ = RK4Integrator(arm, 1e-3)
    q, v = FIG6_Q0.copy(), FIG6_QDOT0.copy()
    cmd, old, effort, e_true = np.zeros(2), np.zeros(2), None, 0.0
    for k in range(2000):  # the account ends at state 1999 (received)
        if k % 5 != 1:  # state k reaches the controller
            old, cmd = cmd, s.command(k * 1e-3, q, v, effort).tau
        applied = old if (late and k % 5 == 0 and k > 0) else cmd
        q1, v = integ.step(q, v, applied)
        e_true += float(applied @ (q1 - q)) if k < 1999 else 0.0
        q, effort = q1, applied
    missed = abs(e_true - s.energy_error)
    e0 = arm.kinetic_energy(FIG6_Q0, FIG6_QDOT0)
    assert s.uncertainty > 0.0
    if not late:
        assert missed < 1e-12 * e0  # float rounding of 2000 sums (1e-18 measured)
    else:
        assert 0.1 * s.uncertainty < missed <= s.uncertainty, (missed, s.uncertainty)
