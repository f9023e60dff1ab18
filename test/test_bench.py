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
