"""pvfc_controller node and compare: the PVFC baseline through the ROS loop, beside ours."""

import json
import os

from conftest import ROOT
from passive_compensation_ros.nodes.pvfc_controller import PVFCControllerNode
from passive_compensation_ros.recording import runs
from passive_compensation_ros.studies import compare, run_scenario
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosutil import add, ros_context, spin_until

pytestmark = pytest.mark.ros

FIG6 = str(ROOT / 'config' / 'fig6_lines.yaml')


def test_pvfc_keeps_the_augmented_energy_through_the_ros_loop(tmp_path):
    """
    Fig. 6 under pvfc_controller, 1 kHz lockstep, 3 s: K_bar exact, the robot's energy not.

    K_bar (robot + flywheel) drifts 3.6e-12 over 20 s as measured; 1e-8 is the issue's bound. One
    energy message per state, its labels naming kinetic, flywheel and augmented.
    """
    m = run_scenario.run(
        FIG6, str(tmp_path), duration=3.0, domain_id=int(os.environ['ROS_DOMAIN_ID']),
        quiet=True, figures=False, controller='pvfc_controller',
    )
    assert m['augmented_drift'] < 1e-8 and m['deficit_max'] < 1e-9
    assert m['max_abs_power_augmented'] < 1e-12  # qdot_bar' tau_bar at the samples: rounding
    r = runs.load(str(tmp_path / 'run.mcap'))
    et = r.energy()
    assert {'kinetic', 'flywheel', 'augmented'} <= set(et)
    assert len(et['t']) == m['samples'] == 3001
    assert r.controller_node == 'pvfc_controller'
    assert r.parameters['pvfc_controller']['E_bar'] == 2.0
    # The flywheel takes energy from the robot and gives it back (K_bar constant, U_k not).
    assert et['flywheel'].max() > 0.1
    assert (et['kinetic'] + et['flywheel'] == et['augmented']).all()


class ParamSetter(Node):

    def __init__(self, ctx):
        super().__init__('param_setter', context=ctx)
        self.client = AsyncParameterClient(self, 'pvfc_controller')


def test_E_bar_set_live_is_refused_with_the_number_and_gamma_is_taken():
    with ros_context() as (ctx, ex, nodes):
        ctl = PVFCControllerNode(context=ctx)
        setter = ParamSetter(ctx)
        add(ex, nodes, ctl, setter)
        assert spin_until(ex, lambda: setter.client.wait_for_services(0.0), 20)
        fut = setter.client.set_parameters(
            [Parameter('E_bar', value=1.0), Parameter('gamma', value=3.0)]
        )
        assert spin_until(ex, fut.done, 10)
        bad, good = fut.result().results
        assert not bad.successful and "max 1/2 V'M(q)V = 1.33333 J" in bad.reason
        assert good.successful and ctl.sampled.law.gamma == 3.0 and ctl.sampled.law.E_bar == 2.0


def test_compare_writes_one_table_for_every_controller(tmp_path, capfd):
    """At 100 Hz for 1.5 s: three runs, one table; the kept energies rank as measured."""
    out = tmp_path / 'cmp'
    assert compare.main([FIG6, '--rates', '100', '--duration', '1.5', '--out', str(out)]) == 0
    rows = json.loads((out / 'compare.json').read_text())
    assert [r['label'] for r in rows] == [c[0] for c in compare.CONTROLLERS[:3]]
    # passive DS needs a task-space field: not Fig. 6's constant one, Fig. 7's target
    assert compare.controllers(FIG6) == compare.CONTROLLERS[:3]
    assert compare.controllers(str(ROOT / 'config' / 'fig7_potential.yaml')) == compare.CONTROLLERS
    hold, mode, pvfc = (r['kept_drift'] for r in rows)
    # Measured at 100 Hz over 20 s: plain hold 1.1e-2, energy mode 2.9e-6, PVFC's K_bar 1.3e-8.
    assert pvfc < 1e-6 and mode < 1e-4 < hold
    assert rows[2]['kinetic_drift'] > 0.1  # the robot's own energy goes to the flywheel
    table = (out / 'compare.md').read_text()
    assert table.count('| 100 Hz |') == 3 and table in capfd.readouterr().out
    assert (out / 'compare.png').stat().st_size > 10_000
    assert all(os.path.isfile(r['path']) for r in rows)  # the recordings are kept
    # a study: the same command again finds every run done and writes the same table
    assert compare.main([FIG6, '--rates', '100', '--duration', '1.5', '--out', str(out)]) == 0
    assert '3 runs: 3 already in' in capfd.readouterr().out
    assert (out / 'compare.md').read_text() == table
