"""Sensing through the nodes: robot_sim reports what its sensor measures, the controller copes."""

import math
import os

from conftest import ROOT
import numpy as np
from passive_compensation_ros.recording import runs
from passive_compensation_ros.studies import run_scenario
import pytest

pytestmark = pytest.mark.ros


def test_position_only_encoder_with_the_observer_through_the_ros_loop(tmp_path):
    """
    2^16 counts, no velocity in joint_states; velocity.source observer; Fig. 6 for 1 s at 1 kHz.

    joint_states carries whole counts and no velocities, robot_sim/true_state the plant's state,
    and the controller answers every state (one command per state: nothing refused).
    """
    counts = 2**16
    m = run_scenario.run(
        str(ROOT / 'config' / 'fig6_lines.yaml'), str(tmp_path), duration=1.0,
        domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False,
        overrides={
            'robot_sim': {'sensor.encoder_counts': counts, 'sensor.velocity': 'none'},
            'passive_controller': {'velocity.source': 'observer',
                                   'energy_correction.position_tolerance': 2e-4},
        },
    )
    r = runs.load(str(tmp_path / 'run.mcap'))
    t, q, qdot, _, _ = r.joint_states()
    d = 2 * math.pi / counts
    assert qdot.size == 0 and np.allclose(q / d, np.round(q / d), atol=1e-6)
    tt, qt, vt, _, _ = r.true_states()
    assert len(tt) == len(t) == 1001 and np.abs(qt - q).max() <= d / 2 + 1e-12
    assert np.linalg.norm(vt, axis=1).min() > 0.1  # the true velocities are there (it moves)
    assert len(r.commands()) == 1001
    # Measured over 3 s: true kinetic drift 1e-3 (the quantization enters the velocity estimate and
    # the account: sensors.md); the bound says only that the loop stayed sane.
    assert m['kinetic_drift'] < 1e-2


def test_velocity_source_is_live_and_checked():
    from passive_compensation_ros.nodes.passive_controller import PassiveControllerNode
    from rclpy.parameter import Parameter
    from rosutil import add, ros_context

    with ros_context() as (ctx, ex, nodes):
        ctl = PassiveControllerNode(context=ctx)
        add(ex, nodes, ctl)
        assert ctl.reader.need_velocity and ctl.velocity.source == 'measured'
        ok, = ctl.set_parameters([Parameter('velocity.source', value='observer')])
        assert ok.successful and ctl.velocity.source == 'observer'
        assert not ctl.reader.need_velocity  # states without velocities are read now
        bad, = ctl.set_parameters([Parameter('velocity.source', value='kalman')])
        assert not bad.successful and 'velocity.source' in bad.reason
        bad, = ctl.set_parameters([Parameter('velocity.bandwidth', value=-1.0)])
        assert not bad.successful and ctl.velocity.source == 'observer'
