"""The speed regulator (control/speed.py): a speed that holds under friction, paid from a tank."""

import os

from conftest import ROOT
import numpy as np
from passive_compensation_ros import ConstantField, PassiveController, RobotModel
from passive_compensation_ros.control.energy_mode import SampledPassiveController
from passive_compensation_ros.control.speed import SpeedRegulator
from passive_compensation_ros.recording import runs
from passive_compensation_ros.sim.plants import JointFriction
from passive_compensation_ros.sim.robot import RK4Integrator, simulate
from passive_compensation_ros.studies import reference
import pytest

FRICTION = str(ROOT / 'config' / 'two_link_circle_friction.yaml')
TARGET = 0.2135737  # [J], the scenario's speed.target


class Recorded:
    """A sampled law whose tank level, lambda_s and command are kept at every sample."""

    def __init__(self, law):
        self.law, self.rows = law, []

    def command(self, t, q, qdot, applied=None):
        out = self.law.command(t, q, qdot, applied)
        s = self.law.speed
        self.rows.append((s.level, s.injected, s.removed, out.speed_correction))
        return out


def _fig6_with_friction(tank: float, target: float, correct=True):
    arm = RobotModel.two_link()
    law = SampledPassiveController(PassiveController(arm, ConstantField([1.0, -2.0]), beta=1.5),
                                   period=1e-3, correct=correct,
                                   speed=SpeedRegulator(target, 50.0, tank))
    rec = Recorded(law)
    q0, v0 = np.array([-0.39082085365120567, 2.636232143305636]), np.array([-0.2662, -1.994])
    out = simulate(arm, rec, q0, v0, 5.0, 1000.0,
                   integrator=RK4Integrator(arm, 1e-3, 1, JointFriction(2, [0.2])))
    return arm, rec, out


@pytest.mark.slow
def test_a_kinetic_energy_target_holds_under_joint_friction(tmp_path):
    """
    The friction scenario for 20 s: U_k within 1 % of the target all along.

    Without the regulator the paper's workless law lets the arm slow to rest along the curve
    (U_k below 5 % of its start after 20 s).
    """
    import yaml

    m, (t, q, v, _), arm, _ = reference.scenario_sampled(FRICTION)
    K = np.array([arm.kinetic_energy(a, b) for a, b in zip(q, v)])
    # measured 0.73 %: proportional regulation leaves friction's ~0.03 W / gain 50 below target
    assert np.abs(K / TARGET - 1.0).max() < 0.01
    assert m['speed_tank'] == pytest.approx(2.0 + m['speed_removed'] - m['speed_injected'],
                                            abs=1e-12)
    doc = yaml.safe_load(open(FRICTION))
    doc['passive_controller']['ros__parameters']['speed']['target'] = 0.0
    off = tmp_path / 'off.yaml'
    off.write_text(yaml.safe_dump(doc))
    _, (_, q0, v0, _), _, _ = reference.scenario_sampled(str(off))
    K0 = np.array([arm.kinetic_energy(a, b) for a, b in zip(q0, v0)])
    assert K0[-1] < 0.05 * K0[0] and np.diff(K0).max() < 1e-6  # slows, never speeds up


def test_the_tank_never_hands_out_more_than_it_holds():
    """
    A 0.05 J tank against friction that takes ~0.8 W: it runs dry and the regulator stops.

    At every sample injected <= tank + removed (the level >= 0), to rounding (1e-12 J: the level
    is a running sum of the measured works).
    """
    _, rec, _ = _fig6_with_friction(tank=0.05, target=0.64)
    level, injected, removed, lam = np.array(rec.rows).T
    assert level.min() > -1e-12
    assert np.all(injected <= 0.05 + removed + 1e-12)
    assert injected[-1] > 0.9 * 0.05  # it did use the tank: the test is not vacuous
    assert np.all(lam[-1000:] <= 1e-9 * np.abs(lam).max())  # dry: nothing more is injected


def test_an_empty_tank_leaves_the_papers_law_exactly():
    """Tank 0 and the arm below its target: the commands are the law's alone, bit for bit."""
    arm, rec, (_, _, _, tau) = _fig6_with_friction(tank=0.0, target=10.0)
    law = SampledPassiveController(PassiveController(arm, ConstantField([1.0, -2.0]), beta=1.5),
                                   period=1e-3)
    q0, v0 = np.array([-0.39082085365120567, 2.636232143305636]), np.array([-0.2662, -1.994])
    _, _, _, plain = simulate(arm, law, q0, v0, 5.0, 1000.0,
                              integrator=RK4Integrator(arm, 1e-3, 1, JointFriction(2, [0.2])))
    np.testing.assert_array_equal(tau, plain)
    assert max(abs(r[3]) for r in rec.rows) == 0.0


def test_the_regulating_torque_acts_along_the_momentum_only(rng):
    """tau_s = lambda_s g qdot changes the speed (qddot += lambda_s qdot), not the direction."""
    arm = RobotModel.two_link()
    ctrl = PassiveController(arm, ConstantField([1.0, -2.0]), beta=1.5)
    q, v = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
    plain = SampledPassiveController(ctrl, period=1e-3, correct=False).command(0.0, q, v)
    reg = SampledPassiveController(ctrl, period=1e-3, correct=False,
                                   speed=SpeedRegulator(10.0, 5.0, 1.0)).command(0.0, q, v)
    lam = reg.speed_correction
    assert lam > 0.0
    extra = np.linalg.solve(arm.mass_matrix(q), reg.tau - plain.tau)  # the added acceleration
    np.testing.assert_allclose(extra, lam * v, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('kwargs, name', [
    ({'gain': 0.0}, 'speed.gain'), ({'target': -1.0}, 'speed.target'),
    ({'quantity': 'power'}, 'speed.quantity'), ({'max_change': 2.0}, 'speed.max_change'),
    ({'tank': float('inf')}, 'speed.tank'),
])
def test_bad_speed_settings_are_refused_with_their_name(kwargs, name):
    with pytest.raises(ValueError, match=name.replace('.', r'\.')):
        SpeedRegulator(**kwargs)


@pytest.mark.ros
def test_the_recorded_tank_is_the_measured_work_of_the_regulator(tmp_path):
    """
    Through the ROS loop (2 s): the recorded tank is the tank minus the regulator's work.

    speed_tank at every sample equals speed.tank minus the work lambda_s g(q) qdot . (q_k+1 -
    q_k) of every earlier command, recomputed from the recorded states with the controller's
    model (1e-9 J; rounding of 2000 sums is ~1e-14 J).
    """
    from passive_compensation_ros.studies import run_scenario

    run_scenario.run(FRICTION, str(tmp_path), duration=2.0,
                     domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False)
    r = runs.load(str(tmp_path / 'run.mcap'))
    t, q, v, _, _ = r.joint_states()
    e = r.energy()
    assert len(e['t']) == len(t) == 2001
    arm = r.controller().model
    work = [e['speed_correction'][k] * (arm.mass_matrix(q[k]) @ v[k]) @ (q[k + 1] - q[k])
            for k in range(len(t) - 1)]
    expected = 2.0 - np.concatenate([[0.0], np.cumsum(work)])
    np.testing.assert_allclose(e['speed_tank'], expected, atol=1e-9)
    assert e['speed_tank'][-1] < 2.0 - 0.01  # it paid for something
