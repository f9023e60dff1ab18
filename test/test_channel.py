"""CommandChannel: the lockstep stand-in for a realtime loop's timing (delay, late, held)."""

import numpy as np
from passive_compensation_ros.sim.channel import CommandChannel
import pytest


def run(channel, steps=2000):
    """Offer the answer to each state k (torque [k, k]); record which answer each step applied."""
    applied = []
    for k in range(steps):
        channel.offer(k, [float(k), float(k)])
        tau, j = channel.take(k)
        assert j is None or tau.tolist() == [float(j), float(j)]
        applied.append(j)
    return np.array(applied)


@pytest.mark.parametrize('d', [0, 1, 2, 7])
def test_a_delay_applies_each_answer_d_samples_later(d):
    a = run(CommandChannel(2, delay=d), 100)
    # The first answer from the start (robot_sim's handshake), then answer k - d at step k.
    np.testing.assert_array_equal(a, np.maximum(np.arange(100) - d, 0))


@pytest.mark.parametrize('burst', [1, 5, 20])
def test_late_commands_are_held_for_at_most_late_burst_ticks(burst):
    ch = CommandChannel(2, late_probability=0.2, late_burst=burst, seed=3)
    a = run(ch)
    age = np.arange(a.size) - a
    # A held command keeps its index: its age grows by one per tick, for at most `burst` ticks.
    assert age.max() == burst
    held = np.diff(a) == 0
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], held, [0]]))))[::2]
    assert runs.max() <= burst
    # The tick after a hold applies the newest answer (age 0): late ones are overwritten, never
    # applied.
    assert np.all(age[1:][np.diff(a) > 1] == 0)
    assert ch.stats['overwritten'] == int(np.sum(np.diff(a)[np.diff(a) > 1] - 1))
    # Holds start with probability p at a tick that is not the one after a hold: the held fraction
    # is p E[L] / (1 + p (E[L] + 1)) with E[L] = (B + 1) / 2 (2000 ticks: +-0.04 covers 3 sigma).
    m = (burst + 1) / 2
    assert ch.stats['held'] / a.size == pytest.approx(0.2 * m / (1 + 0.2 * (m + 1)), abs=0.04)


def test_the_same_seed_gives_the_same_run():
    a = run(CommandChannel(2, 1, 0.3, 4, seed=11))
    b = run(CommandChannel(2, 1, 0.3, 4, seed=11))
    c = run(CommandChannel(2, 1, 0.3, 4, seed=12))
    np.testing.assert_array_equal(a, b)
    assert np.any(a != c)


@pytest.mark.parametrize(
    'kwargs, match',
    [
        ({'delay': -1}, 'command_delay'),
        ({'late_probability': 1.0}, 'late_probability'),
        ({'late_probability': -0.1}, 'late_probability'),
        ({'late_burst': 0}, 'late_burst'),
    ],
)
def test_bad_settings_name_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CommandChannel(2, **kwargs)
