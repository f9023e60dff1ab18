"""The benchmark's own parts run (`make bench` prints their figures; never asserted here)."""

import os

from passive_compensation_ros.studies.bench import law, plants
import pytest


def test_control_law_benchmark_covers_the_urdf_robots():
    rows = law.bench_control_law(repeat=1)
    robots = {r['robot']: r['dof'] for r in rows}
    if (
        'UR5 (URDF)' not in robots and 'CI' not in os.environ
    ):  # the venv pins it: CI must find them
        pytest.skip(
            'the URDF robots come from example-robot-data: pip install example-robot-data==6.0.0'
        )
    # example-robot-data is a pinned dependency: the 6- and 7-DOF URDFs must be found and loaded.
    assert robots['UR5 (URDF)'] == 6 and robots['Panda (URDF, fingers locked)'] == 7
    assert all(r['median_us'] > 0 and r['impedance_median_us'] > 0 for r in rows)


def test_plant_benchmark_steps_every_robot_on_both_plants():
    """Section 8 times both plants on every robot; MuJoCo's M(q) is Pinocchio's (1e-13)."""
    pytest.importorskip('mujoco', reason='the MuJoCo plant needs mujoco')
    rows = plants.bench_plants(steps=50)
    assert [r['dof'] for r in rows] == [2, 4, 6, 7] and not any('skipped' in r for r in rows)
    assert all(r['mass_matrix_error'] < 1e-13 and r['mujoco_us'] > 0 for r in rows)


def test_energy_mode_benchmark_times_both_configurations():
    """Section 12 replays a run's states through the mode and the law (figures not asserted)."""
    rows = law.bench_energy_mode('fig6_lines', seconds=0.05, repeat=1)
    assert set(rows) == {'energy mode', 'plain hold'}
    assert all(cmd > 0 and bare > 0 for cmd, bare in rows.values())


def test_energy_message_benchmark_times_each_part():
    """
    Section 13 times the record's parts after each command (figures not asserted).

    The message is its parts, sample by sample, so its median is at least each part's (a median
    is monotone); the medians of sums are not the sums of medians, so no more is asserted.
    """
    r = law.bench_energy_message('fig6_lines', seconds=0.05)
    parts = ('energies', 'beta0', 'distance', 'record')
    assert all(r[k] > 0 for k in ('command', *parts))
    assert r['message'] >= max(r[k] for k in parts)


def test_the_push_work_of_a_gappy_recording_comes_from_the_sim():
    """
    kept_energy_deviation after the push: the sim's exact push work, not the states' estimate.

    Fig. 6 offline (1 kHz, energy mode, the push at 10 s for 0.1 s), then the 5 states after the
    push's end dropped, as a starved realtime loop loses them. From the states alone one interval
    then spans the push's last step and 5 steps without it, and the estimate of W_push is off by
    ~tau_e . qdot h per lost step; with the exact work the deviation is the full run's.
    """
    import numpy as np
    from passive_compensation_ros.params import scenario
    from passive_compensation_ros.studies.bench.common import config, kept_energy_deviation
    from passive_compensation_ros.studies.reference import scenario_sampled

    cfg = config('fig6_lines')
    params = scenario.load(cfg)
    _, (t, Q, V, _), arm, _ = scenario_sampled(cfg, duration=11.0)
    pulses = [(10.0, 0.1, [0.0, 2.0])]
    full, _ = kept_energy_deviation(params, arm, pulses, 1000.0, t, Q, V)
    k1 = int(np.argmax(t > 10.1 - 1e-9))  # the first state after the push
    w_exact = float(np.sum(np.diff(Q[10000:k1 + 1], axis=0) @ np.array(pulses[0][2])))
    keep = np.r_[0:k1 - 1, k1 + 4:len(t)]  # the push's last state and 4 after it lost
    gappy = t[keep], Q[keep], V[keep]
    estimated, _ = kept_energy_deviation(params, arm, pulses, 1000.0, *gappy)
    exact, _ = kept_energy_deviation(params, arm, pulses, 1000.0, *gappy, push_work=w_exact)
    assert exact['deviation_after_push'] <= full['deviation_after_push'] + 1e-15
    # the estimate's error is the lost steps' tau_e . dq: orders above the mode's drift (~1e-9)
    assert estimated['deviation_after_push'] > 1e3 * full['deviation_after_push']
    assert exact['deviation_before_push'] == full['deviation_before_push']


def test_the_deadline_pins_the_sim_and_the_controller_apart_only_at_real_time_priority(
        monkeypatch):
    """
    Section 9's 'own cores' rows: robot_sim and the controller on the last two cores, apart.

    A core each (the same core for both serializes their threads), and only where the nodes get
    SCHED_FIFO: pinned at normal priority, a process cannot move away from the busy loops.
    """
    from passive_compensation_ros.studies.bench import deadline

    monkeypatch.setattr(deadline.os, 'cpu_count', lambda: 4)
    assert deadline.own_cores() == ([2], [3])
    cases = deadline._cases(('fig6_lines', 'panda_circle'), (50, 0), 2)
    assert [(c, p) for c, p, k in cases if k == 'own cores'] == [('fig6_lines', 50)] * 2 + [
        ('panda_circle', 50)] * 2
    assert {c for c, _, k in cases if k == 'echo'} == {'fig6_lines'}
    args = ('fig6_lines.yaml', 1000.0, True, 50, 'run.mcap', 'report.json', 'up', 20.0, False)
    ctl, _, sim = deadline._commands(*args, 0.0, deadline.own_cores())
    assert ctl[-2:] == ['-p', 'cpu_affinity:=[3]'] and sim[-2:] == ['-p', 'cpu_affinity:=[2]']
    ctl, observers, sim = deadline._commands(*args)
    assert not any('cpu_affinity' in a for a in ctl + sim + observers[0])  # the default: any
    monkeypatch.setattr(deadline.os, 'cpu_count', lambda: 1)
    assert deadline.own_cores() is None
    assert all(k != 'own cores' for *_, k in deadline._cases(('fig6_lines',), (50,), 1))


def test_a_failed_deadline_run_says_why_from_the_start_of_the_sims_error():
    """The row of a run robot_sim ended gives its error line's start, not a cut through numbers."""
    from passive_compensation_ros.studies.bench import deadline

    err = ('[INFO] [1.0] [robot_sim]: starting realtime\n'
           '[ERROR] [2.5] [robot_sim]: the plant diverged at t = 3.2 s: qdot = ['
           + ', '.join(['4.2e+33'] * 80) + ']; nothing more is published\n'
           'Traceback-free exit\n')
    why = deadline._reason(err)
    assert why.startswith('the plant diverged at t = 3.2 s') and why.endswith(' ...')
    assert len(why) == 240 + len(' ...')
    assert deadline._reason('[ERROR] [1] [robot_sim]: short\n') == 'short'
    assert deadline._reason('') == '(nothing on stderr)'
    assert deadline._reason('last words\n\n') == 'last words'  # no error line: the last one
