"""Sections 4 and 5: energy accuracy against the rate, and under delay and jitter."""

from __future__ import annotations

import os
import tempfile

import numpy as np

from .common import config


def bench_energy(duration: float = 5.0):
    from .. import run_scenario
    from ..reference import scenario_reference
    from ...sim.robot import simulate

    cfg = config('fig6_lines')
    tr, plant, _ = scenario_reference(cfg, duration=duration, samples_per_second=1000)
    ek = np.array([plant.kinetic_energy(q, v) for q, v in zip(tr.q, tr.qdot)])
    rows = {'continuous': float(np.ptp(ek) / ek[0])}
    with tempfile.TemporaryDirectory() as tmp:
        for rate in (100.0, 1000.0, 10000.0):
            for corr in (False, True):
                m = run_scenario.run(
                    cfg,
                    os.path.join(tmp, f'r{rate:g}{corr}'),
                    rate_hz=rate,
                    duration=duration,
                    figures=False,
                    quiet=True,
                    overrides={'passive_controller': {'energy_correction.enabled': corr}},
                )
                rows[(rate, corr)] = m['kinetic_drift']
                rows[(rate, corr, 'steps/s')] = m['steps_per_second']
    # The sim's integrator alone: free motion (tau = 0) from the Fig. 6 start, 20 s at 1 kHz.
    _, Q, V, _ = simulate(plant, None, tr.q[0], tr.qdot[0], 20.0, 1000.0)
    k = np.array([plant.kinetic_energy(q, v) for q, v in zip(Q, V)])
    rows['free_motion_rk4'] = float(np.ptp(k) / k[0])
    return rows


DELAY_CASES = (
    ('on time', {}),
    ('command_delay 1', {'command_delay': 1}),
    ('command_delay 2', {'command_delay': 2}),
    ('late 0.2, burst 1', {'late_probability': 0.2, 'late_burst': 1}),
    ('late 0.2, burst 5', {'late_probability': 0.2, 'late_burst': 5}),
    ('late 0.2, burst 20', {'late_probability': 0.2, 'late_burst': 20}),
)


def bench_delays(duration: float = 20.0):
    """
    Run the delay and jitter cases of section 5 offline.

    Rows (case, scenario, metrics of the energy mode, of plain hold): the offline lockstep loop,
    which equals robot_sim's lockstep with the same channel to rounding (test_robot_sim).
    """
    from ..reference import scenario_sampled

    rows = []
    for case, channel in DELAY_CASES:
        for name in ('fig6_lines', 'fig7_potential'):
            out = []
            for corr in (True, False):
                try:
                    out.append(
                        scenario_sampled(
                            config(name),
                            1000.0,
                            correction=corr,
                            duration=duration,
                            channel=channel,
                        )[0]
                    )
                except ValueError as exc:  # the plant's state went non-finite
                    out.append({'diverged': str(exc)})
            rows.append((case, name, out[0], out[1]))
    return rows


def _delay_cell(m: dict, keys) -> str:
    if 'diverged' in m:
        return 'diverged'
    return ' / '.join(f'{m[k]:.1e}' for k in keys) + f', {m["final_misalignment_deg"]:.2g} deg'


def section_4(a) -> None:
    """Run and print section 4: energy accuracy against the rate."""
    print(
        '\n4. energy accuracy vs rate: Fig. 6 (no push, 5 s) kinetic drift, lockstep ROS loop'
    )
    r = bench_energy()
    print(f'   continuous reference (DOP853, same law): {r["continuous"]:.1e}')
    print(f'   {"rate":>7s} {"plain hold":>11s} {"energy mode":>12s} {"steps/s":>8s}')
    for rate in (100.0, 1000.0, 10000.0):
        print(
            f'   {rate:7.0f} {r[(rate, False)]:11.1e} {r[(rate, True)]:12.1e} '
            f'{r[(rate, True, "steps/s")]:8.0f}'
        )
    print(
        "   the sim's RK4 alone (free motion, tau = 0, 20 s at 1 kHz): "
        f'{r["free_motion_rk4"]:.1e}',
        flush=True,
    )


def section_5(a) -> None:
    """Run and print section 5: energy under delay and jitter."""
    print(
        '\n5. energy under delay and jitter (robot_sim lockstep timing), Fig. 6 and Fig. 7, '
        '20 s at 1 kHz:'
    )
    print(
        '   max |E - E_0 - W_push| / E_0 (Fig. 6: before / after the push; Fig. 7: U_k + U), '
        'final angle to w'
    )
    print(f'   {"case":20s} {"scenario":15s} {"energy mode":>34s} {"plain hold":>34s}')
    for case, name, mode, plain in bench_delays():
        keys = (
            ('deviation_before_push', 'deviation_after_push')
            if name == 'fig6_lines'
            else ('deviation',)
        )
        print(
            f'   {case:20s} {name:15s} {_delay_cell(mode, keys):>34s} '
            f'{_delay_cell(plain, keys):>34s}',
            flush=True,
        )
