"""
Section VI through the continuous-time reference and the sampled ROS loop.

Section VI through the continuous-time reference (what the theory predicts) and through the sampled
ROS loop at two rates (what the implementation does, converging to the reference).
"""

import math

from conftest import ROOT
import numpy as np
from passive_compensation_ros.analysis.metrics import tip_direction_deg
from passive_compensation_ros.studies import run_scenario
from passive_compensation_ros.studies.reference import scenario_reference
import pytest


def cfg(name):
    return str(ROOT / 'config' / f'{name}.yaml')


def true_energies(tr, plant, ctrl):
    """Energies in the true metric (the plant's): what Remark 2 is about."""
    true = type(ctrl)(plant, ctrl.field, ctrl.beta, w_min=ctrl.w_min)
    e = [true.energies(q, v) for q, v in zip(tr.q, tr.qdot)]
    return (
        np.array([x.kinetic for x in e]),
        np.array([x.kinetic_p for x in e]),
        np.array([x.total for x in e]),
    )


def spread(tr, plant, a, b):
    tip = np.array([plant.tip_position(q)[:2] for q in tr.q])
    d = tip_direction_deg(tip)
    m = (tr.t >= a) & (tr.t <= b)
    return float(np.ptp(d[m])), float(np.median(d[m]))


# DOP853 at rtol 1e-10 over 20 s: energy conserved to ~1e-9 (measured 1.7e-9 .. 2.9e-9), so 1e-8.
ENERGY_TOL = 1e-8


def test_fig6_reference():
    tr, plant, ctrl = scenario_reference(cfg('fig6_lines'), samples_per_second=200)
    ek, kp, _ = true_energies(tr, plant, ctrl)
    t = tr.t
    before, after = t < 10.0, t > 10.1
    assert np.ptp(ek[before]) / ek[0] < ENERGY_TOL
    assert np.ptp(ek[after]) / ek[after][0] < ENERGY_TOL
    assert abs(ek[after][0] - ek[before][-1]) > 0.1 * ek[0]  # the push did work on the arm
    outside = ~((t[1:] >= 10.0) & (t[1:] <= 10.1 + 1e-9))
    assert np.max(np.diff(kp)[outside]) <= 1e-12 * kp[0]  # 1/2<p,p> non-increasing (Theorem 2)
    assert ctrl.angle(tr.q[-1], tr.qdot[-1]) < 1e-5  # -> 0
    s_end, d_end = spread(tr, plant, 18, 20)
    _, d_before = spread(tr, plant, 5, 10)
    assert s_end < 0.01  # a straight line through the origin
    assert abs(d_end - d_before) > 1.0  # ... a different one after the push


def test_fig7_reference():
    tr, plant, ctrl = scenario_reference(cfg('fig7_potential'), samples_per_second=200)
    _, _, total = true_energies(tr, plant, ctrl)
    assert np.ptp(total) / total[0] < ENERGY_TOL  # Theorem 3: U_k + U constant
    terms = [ctrl.evaluate(q, v) for q, v in zip(tr.q, tr.qdot)]
    w_norm = np.array([x.w_norm for x in terms])
    tau = np.array([np.abs(x.tau).max() for x in terms])
    # It passes the minimum several times (|w| -> ~0, w reverses) with bounded torques (Section V):
    # no 1/|w| growth, the torques near the minimum (8.9 N m at most, measured) stay below those of
    # the transient far from it (12.0 N m at |w| = 0.29).
    near, far = w_norm < 1e-2, w_norm > 0.1
    assert w_norm.min() < 1e-3 and np.all(np.isfinite(tau))
    assert near.sum() >= 10 and tau[near].max() <= tau[far].max()


def test_fig8_reference():
    tr, plant, ctrl = scenario_reference(cfg('fig8_mismatch'), samples_per_second=200)
    ek, _, _ = true_energies(tr, plant, ctrl)
    assert np.ptp(ek) / ek[0] < ENERGY_TOL  # Remark 2: power continuous anyway
    assert spread(tr, plant, 18, 20)[0] > 1.0  # but the tip leaves the line


@pytest.mark.parametrize(
    'name, duration', [('fig6_lines', 9.9), ('fig7_potential', 5.0), ('fig8_mismatch', 5.0)]
)
@pytest.mark.ros
@pytest.mark.slow
def test_sampled_ros_loop_converges_to_the_reference(name, duration, tmp_path):
    """
    Plain zero-order hold breaks power continuity at first order in the period.

    Plain zero-order hold (the energy correction off) breaks power continuity at first order in the
    period: 10x the rate, ~10x less drift; tracking approaches the continuous reference.
    """
    ref, plant, ctrl = scenario_reference(cfg(name), duration=duration, samples_per_second=1000)
    ek_ref, _, total_ref = true_energies(ref, plant, ctrl)
    energy = total_ref if name == 'fig7_potential' else ek_ref
    drift_ref = np.ptp(energy) / energy[0]
    plain = {'passive_controller': {'energy_correction.enabled': False}}
    m = {
        rate: run_scenario.run(
            cfg(name),
            str(tmp_path / f'r{int(rate)}'),
            rate_hz=rate,
            duration=duration,
            figures=False,
            quiet=True,
            overrides=plain,
        )
        for rate in (100.0, 1000.0)
    }
    key = 'total_energy_drift' if name == 'fig7_potential' else 'kinetic_drift'
    d100, d1000 = m[100.0][key], m[1000.0][key]
    assert drift_ref < 1e-8 < d1000 < d100
    assert 5 < d100 / d1000 < 20, (d100, d1000)
    if name != 'fig7_potential':
        # The final misalignment of the 1 kHz loop is nearer the reference's than the 100 Hz
        # loop's.
        a_ref = math.degrees(ctrl.angle(ref.q[-1], ref.qdot[-1]))
        assert abs(m[1000.0]['final_angle_deg'] - a_ref) < abs(m[100.0]['final_angle_deg'] - a_ref)
