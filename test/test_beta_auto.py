"""beta: auto (control/beta_auto.py): beta from beta_0 as the arm moves, smoothed, as passive."""

import copy
import math
import os

from conftest import ROOT
import numpy as np
from passive_compensation_ros.control.beta_auto import BetaAuto, TIME_CONSTANT
from passive_compensation_ros.params import scenario
from passive_compensation_ros.recording import runs
from passive_compensation_ros.studies import reference
import pytest

FIG6 = str(ROOT / 'config' / 'fig6_lines.yaml')
CIRCLE = str(ROOT / 'config' / 'two_link_circle.yaml')


def test_beta_follows_beta0_smoothly_and_holds_where_the_law_is_off():
    a = BetaAuto(True, margin=1.0, min=1.0)
    assert a.update(0.0, 3.0) == 6.0  # the first beta_0 sets beta at once: (1 + margin) beta_0
    assert a.update(0.001, math.inf) == 6.0  # |w| < w_min: beta_0 = inf, beta holds
    assert a.update(0.002, 0.1) < 6.0  # towards max(min, 0.2) = 1, not at once
    b, t = BetaAuto(True, margin=1.0, min=1.0), 0.0
    b.update(t, 5.0)
    for _ in range(5):  # a spike: beta_0 x 100 for 5 samples at 1 kHz
        t += 1e-3
        b.update(t, 500.0)
    # log beta moves by (1 - (1 - h/T)^5) ln 100 <= 5 h / T ln 100: a factor 100^0.1 = 1.58 at most
    assert 10.0 < b.beta <= 10.0 * 100.0 ** (5e-3 / TIME_CONSTANT) + 1e-9
    c = BetaAuto(True, margin=1.0, min=1.0)
    c.update(0.0, 1.0)
    c.update(TIME_CONSTANT, 4.0)  # a step as long as the time constant: all of it (h capped at T)
    assert c.beta == pytest.approx(8.0, rel=1e-12)
    assert BetaAuto(True, margin=1.0, min=3.0).update(0.0, 0.5) == 3.0  # never below beta_min


@pytest.mark.parametrize('kwargs, why', [
    ({'margin': 0.0}, 'beta_auto.margin must be a number > 0'),
    ({'margin': float('nan')}, 'beta_auto.margin must be a number > 0'),
    ({'min': -1.0}, 'beta_auto.min must be a number > 0'),
])
def test_bad_beta_auto_settings_are_refused_with_their_name(kwargs, why):
    a = BetaAuto(True, 1.0, 1.0)
    with pytest.raises(ValueError, match=why):
        a.configure(**kwargs)
    assert (a.margin, a.min) == (1.0, 1.0)


def _run(config, auto: bool):
    p = scenario.load(config)
    p['passive_controller']['beta_auto.enabled'] = auto
    return reference.scenario_sampled(p)


@pytest.mark.slow
def test_the_energy_figures_do_not_depend_on_beta():
    """
    Fig. 6, 20 s at 1 kHz, energy mode: the kept energy drifts as little with beta_auto as by hand.

    tau_a is workless for any beta (eq. 12): measured 2.9e-9 (1.5) and 2.8e-9 (auto) before the
    push; 1e-8 holds both, a thousand times below plain hold's 1.1e-3.
    """
    hand, auto = _run(FIG6, False)[0], _run(FIG6, True)[0]
    for m in (hand, auto):
        assert m['kinetic_drift_before_push'] < 1e-8 and m['kinetic_drift_after_push'] < 1e-8


@pytest.mark.slow
def test_beta_auto_tracks_the_circle_as_well_as_the_hand_picked_beta():
    """two_link_circle (beta 15 by hand, beta_0 up to 10): the tip at least as near the circle."""
    hand, auto = _run(CIRCLE, False), _run(CIRCLE, True)
    d_hand = hand[0]['curve_distance_max_after_settle_m']
    d_auto = auto[0]['curve_distance_max_after_settle_m']
    print(f'two_link_circle: hand beta 15 {d_hand:.3g} m, beta_auto {d_auto:.3g} m')
    assert d_auto <= d_hand and auto[0]['kinetic_drift'] < 1e-7  # measured 3.75e-8 both
    assert auto[3].controller.beta != 15.0  # beta was set from beta_0


@pytest.mark.slow
def test_through_the_ros_loop_beta_auto_is_the_offline_loop(tmp_path):
    """run_scenario (lockstep, 1 s of Fig. 6) equals the offline loop: beta_0 after the command."""
    from passive_compensation_ros.studies import run_scenario

    run_scenario.run(FIG6, str(tmp_path), duration=1.0, quiet=True, figures=False,
                     domain_id=int(os.environ['ROS_DOMAIN_ID']),
                     overrides={'passive_controller': {'beta_auto.enabled': True}})
    r = runs.load(str(tmp_path / 'run.mcap'))
    _, q, _, _, _ = r.joint_states()
    p = copy.deepcopy(scenario.load(FIG6))
    p['passive_controller']['beta_auto.enabled'] = True
    _, (_, Q, _, _), _, law = reference.scenario_sampled(p, duration=1.0)
    np.testing.assert_allclose(q, Q, atol=1e-12)  # CDR carries doubles exactly
    e = r.energy()
    # the beta each energy message reports is the one its beta_0 set: (1 + margin) beta_0, smoothed
    assert np.all(e['beta'] >= 1.0) and np.ptp(e['beta']) > 0.0
