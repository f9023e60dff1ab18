"""Contact through the ROS loop: the two-link tip against a compliant wall (MuJoCo plant)."""

import os

from conftest import ROOT
import numpy as np
from passive_compensation_ros.analysis import metrics
from passive_compensation_ros.recording import runs
from passive_compensation_ros.studies import run_scenario
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
pytest.importorskip('mujoco', reason='contact needs the MuJoCo plant (requirements.txt)')

WALL = str(ROOT / 'config' / 'two_link_wall.yaml')
PANDA_WALL = str(ROOT / 'config' / 'panda_wall.yaml')


def test_the_arm_gains_no_energy_but_what_the_wall_and_the_tank_gave(tmp_path):
    """
    4 s at 1 kHz, energy mode: the tip hits the wall at 1.3 s, slides, leaves, and tracks again.

    At every sample: E <= E_0 + W_contact + (tank_0 - T) to 1e-9 J (measured: 1.7e-11), and the
    controller's own work exceeds what the tank paid by no more than the energy error e its
    energy topic reports (1e-12 J: the same sums in two orders).
    """
    run_scenario.run(WALL, str(tmp_path), duration=4.0,
                     domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False)
    r = runs.load(str(tmp_path / 'run.mcap'))
    c, e = r.contact(), r.energy()
    assert r.types['/robot_sim/contact'] == 'std_msgs/msg/Float64MultiArray'
    assert len(c['t']) == len(e['t']) == 4001 and np.array_equal(c['t'], e['t'])
    touching = c['contacts'] > 0
    assert touching.any() and not touching[-500:].any()  # it touched, and it left
    paid = 5.0 - e['speed_tank']
    bound = c['energy'][0] + c['contact_work'] + c['disturbance_work'] + paid - c['energy']
    assert bound.min() > -1e-9
    assert (paid - c['actuator_work'] + e['energy_error']).min() > -1e-12
    m = metrics.metrics(r)
    assert m['energy_bound_margin_min_j'] == pytest.approx(bound.min(), abs=1e-12)
    assert m['contact_force_max_n'] > 5.0 and m['contact_work_j'] < -0.1
    # after release the field takes the tip back towards its circle
    s = metrics.series(r)
    left = np.flatnonzero(touching)[-1] + 1
    d = s['curve_distance']
    assert d[-1] < 0.5 * d[left:].max()


def test_beside_an_impedance_and_a_velocity_tracking_controller_on_the_same_wall(tmp_path):
    """
    3 s of the wall offline under the six controllers at 100 Hz and 1 kHz (studies/wall.py).

    Ours with the energy mode puts in no more than its tank paid, but for its energy error
    (measured over these 3 s: 7.9e-7 J at 1 kHz, 7.0e-5 J at 100 Hz; the bounds leave a factor 3
    and more); plain hold at 100 Hz puts in more than ten times that (0.25 J), and both baselines,
    which have no tank, do net work of over 0.5 J (measured 1.7-1.8 J) pressing into the wall.
    PVFC's flywheel and passive DS's tank pay exactly the work of each held command: nothing
    beyond them but rounding (1e-9 J: the sums of 3000 intervals' works, ~1e-16 J each).
    """
    from passive_compensation_ros.studies import wall

    rows = {(r['controller'], r['rate_hz']): r for r in wall.run(WALL, duration=3.0)}
    assert len(rows) == 12 and all(r['stable'] for r in rows.values())
    for name in ('PVFC (Li-Horowitz)', 'passive DS (Kronander-Billard)'):
        for rate in wall.RATES:
            assert rows[(name, rate)]['work_beyond_tank_max_j'] < 1e-9, (name, rate)
    assert rows[('ours, energy mode', 1000.0)]['work_beyond_tank_max_j'] < 3e-6
    assert rows[('ours, energy mode', 100.0)]['work_beyond_tank_max_j'] < 1e-3
    plain = rows[('ours, plain hold', 100.0)]['work_beyond_tank_max_j']
    assert plain > 10 * rows[('ours, energy mode', 100.0)]['work_beyond_tank_max_j']
    for name in ('impedance (task space)', 'velocity tracking (computed torque)'):
        for rate in wall.RATES:
            r = rows[(name, rate)]
            assert r['work_beyond_tank_max_j'] > 0.5 and r['contact_samples'] > 0, (name, rate)
    assert wall.figure(list(rows.values()), str(tmp_path / 'f.png')).endswith('.png')


def test_a_panda_hand_against_a_wall_gains_no_energy_but_what_the_wall_and_tank_gave(tmp_path):
    """
    The Panda (gravity on, compensated) for 2 s through the ROS loop: the bounds hold.

    The hand reaches the wall at ~0.3 s and slides along it. The closed loop's energy (U_k + V +
    the controller's storage U - V) stays within E_0 + W_contact + tank paid to 1e-8 J at every
    sample (measured 1.0e-9 J over 20 s), and the controller's excess over its tank is the e its
    energy topic reports.
    """
    run_scenario.run(PANDA_WALL, str(tmp_path), duration=2.0,
                     domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False)
    r = runs.load(str(tmp_path / 'run.mcap'))
    m = metrics.metrics(r)
    assert m['contact_fraction'] > 0.01 and m['contact_force_max_n'] > 5.0
    assert m['energy_bound_margin_min_j'] > -1e-8
    e = r.energy()
    assert m['passivity_margin_min_j'] > -max(e['energy_error'].max(), 0.0) - 1e-12
