"""
mcap_replay.

mcap_replay: a recording's joint_states replayed into a fresh controller give the recorded commands
again (regression check); timing, clock, and damaged files.
"""

import time

import numpy as np
from passive_compensation_ros.nodes.mcap_replay import McapReplay
from passive_compensation_ros.nodes.parameters import ConfigError
from passive_compensation_ros.nodes.passive_controller import PassiveControllerNode
from passive_compensation_ros.recording import runs
import pytest
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from rosutil import add, Collector, ros_context, scenario_parameters, spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

pytestmark = pytest.mark.ros


def test_replayed_states_reproduce_the_recorded_commands(fig6_recording):
    path, _ = fig6_recording
    run = runs.load(str(path))
    recorded = run.commands()
    with ros_context() as (ctx, ex, nodes):
        # The parameters the recorded controller ran with (run_scenario told it the period).
        period = run.parameters['passive_controller']['energy_correction.period']
        assert period == pytest.approx(1e-3)
        ctl = PassiveControllerNode(
            context=ctx,
            parameter_overrides=scenario_parameters('fig6_lines', 'passive_controller')
            + [Parameter('energy_correction.period', value=period)],
        )
        col = Collector(ctx, {'effort_controller/commands': Float64MultiArray})
        add(ex, nodes, ctl, col)
        rep = McapReplay(
            context=ctx,
            parameter_overrides=[
                Parameter('path', value=str(path)),
                Parameter('topics', value=['joint_states']),
                Parameter('rate', value=2.0),
            ],
        )
        add(ex, nodes, rep)
        assert spin_until(ex, lambda: rep.finished.done(), 30)
        assert spin_until(
            ex, lambda: len(col.msgs['effort_controller/commands']) >= len(recorded), 10
        )
    replayed = np.array([m.data for m in col.msgs['effort_controller/commands']])
    assert replayed.shape == recorded.shape == (501, 2)
    # Same parameters, same states (CDR carries doubles exactly), same code: equal to rounding.
    np.testing.assert_allclose(replayed, recorded, rtol=0, atol=1e-12)


def test_replay_timing_clock_and_remap(fig6_recording):
    path, _ = fig6_recording
    with ros_context() as (ctx, ex, nodes):
        col = Collector(ctx, {'replayed/joint_states': JointState, '/clock': Clock})
        add(ex, nodes, col)
        rep = McapReplay(
            context=ctx,
            parameter_overrides=[
                Parameter('path', value=str(path)),
                Parameter('topics', value=['joint_states']),
                Parameter('remap', value=['joint_states:=replayed/joint_states']),
                Parameter('rate', value=2.0),
                Parameter('publish_clock', value=True),
                Parameter('start_delay', value=0.3),
            ],
        )
        add(ex, nodes, rep)
        assert spin_until(ex, lambda: len(col.msgs['replayed/joint_states']) > 0, 10)
        t0 = time.monotonic()
        assert spin_until(ex, lambda: rep.finished.done(), 30)
        elapsed = time.monotonic() - t0
        spin_until(ex, lambda: len(col.msgs['replayed/joint_states']) >= 501, 5)
    # 0.5 s of recording at rate 2: ~0.25 s of wall time (timer granularity 1 ms, scheduling
    # jitter).
    assert 0.15 < elapsed < 1.0
    assert len(col.msgs['replayed/joint_states']) == 501
    clock = [c.clock.sec + 1e-9 * c.clock.nanosec for c in col.msgs['/clock']]
    assert clock == sorted(clock) and clock[-1] - clock[0] == pytest.approx(0.5, abs=0.01)


def test_damaged_recordings(fig6_recording, tmp_path):
    path, _ = fig6_recording
    data = path.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[: len(data) * 2 // 3])
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'\x89MCAP0\r\n' + bytes(range(256)) * 10)
    with ros_context() as (ctx, ex, nodes):
        rep = McapReplay(
            context=ctx,
            parameter_overrides=[Parameter('path', value=str(cut)), Parameter('rate', value=50.0)],
        )
        add(ex, nodes, rep)
        assert 0 < len(rep.messages) < 4 * 501  # what the completed chunks hold
        assert spin_until(ex, lambda: rep.finished.done(), 30)
        for bad, msg in [
            (junk, 'nothing to replay'),
            (tmp_path / 'missing.mcap', 'recording not found'),
        ]:
            with pytest.raises(ConfigError, match=msg):
                McapReplay(context=ctx, parameter_overrides=[Parameter('path', value=str(bad))])
    with pytest.warns(runs.TruncatedRecording):
        r = runs.load(str(cut))
    assert not r.complete and 0 < len(r.messages['/joint_states']) < 501


def test_a_gap_no_one_would_wait_for_is_replayed_without_the_wait(fig6_recording, tmp_path):
    """A recording whose second half is 1e18 ns later: replayed at once, /clock as recorded."""
    from mcap.writer import Writer
    from passive_compensation_ros.recording.mcap import Recording

    src = Recording(str(fig6_recording[0]))
    path = tmp_path / 'gap.mcap'
    states = [m for m in src.messages if src.topic(m.channel_id) == '/joint_states']
    half = len(states) // 2
    with open(path, 'wb') as f:
        w = Writer(f)
        w.start(profile='ros2')
        ch = src.channels[states[0].channel_id]
        sc = src.schemas[ch.schema_id]
        cid = w.register_channel(ch.topic, ch.message_encoding,
                                 w.register_schema(sc.name, sc.encoding, sc.data), ch.metadata)
        for i, m in enumerate(states):
            t = m.log_time + (10**18 if i >= half else 0)  # 31.7 years: int32 seconds still
            w.add_message(cid, t, m.data, t)
        w.finish()
    with ros_context() as (ctx, ex, nodes):
        col = Collector(ctx, {'joint_states': JointState, '/clock': Clock})
        add(ex, nodes, col)
        rep = McapReplay(context=ctx, parameter_overrides=[
            Parameter('path', value=str(path)), Parameter('publish_clock', value=True),
            Parameter('start_delay', value=0.3)])
        add(ex, nodes, rep)
        assert spin_until(ex, lambda: rep.finished.done(), 20)  # it used to wait for ever
        spin_until(ex, lambda: len(col.msgs['joint_states']) >= len(states), 5)
    assert len(col.msgs['joint_states']) == len(states)
    clock = [c.clock.sec * 10**9 + c.clock.nanosec for c in col.msgs['/clock']]
    assert clock[-1] - clock[0] > 10**18  # the stamps as recorded
