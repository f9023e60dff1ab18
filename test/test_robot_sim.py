"""robot_sim node: lockstep equals the offline sampled loop, pulses, timeouts, bad commands."""

import numpy as np
from passive_compensation_ros import (
    ConstantField,
    PassiveController,
    RobotModel,
    SampledPassiveController,
    simulate,
)
from passive_compensation_ros.nodes.parameters import ConfigError
from passive_compensation_ros.nodes.passive_controller import PassiveControllerNode
from passive_compensation_ros.nodes.robot_sim import RobotSim
from passive_compensation_ros.nodes.wire import command_label, COMMAND_QOS, STATE_QOS
from passive_compensation_ros.sim.channel import CommandChannel
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosutil import (
    add,
    Collector,
    fig6_nodes,
    realtime_fig6,
    ros_context,
    scenario_parameters,
    spin_until,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

pytestmark = pytest.mark.ros

TIMING = {'command_delay': 2, 'late_probability': 0.2, 'late_burst': 5, 'late_seed': 7}


@pytest.mark.parametrize(
    'correction, timing',
    [(True, False), (False, False), (True, True)],
    ids=['energy_mode', 'plain_hold', 'energy_mode_late_commands'],
)
def test_lockstep_is_the_offline_sampled_loop(correction, timing):
    """
    The lockstep nodes equal the offline zero-order-hold loop to rounding.

    Through the nodes, 1 s of Fig. 6 with a push at 0.5 s must be the offline zero-order-hold run
    (same RK4, same held torques, the same energy correction or plain hold, the same delayed and
    held commands) to rounding: CDR carries doubles exactly.
    """
    push = [
        Parameter('disturbance.start', value=[0.5]),
        Parameter('disturbance.duration', value=[0.1]),
        Parameter('disturbance.torque', value=[0.0, 2.0]),
    ]
    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(
            context=ctx,
            parameter_overrides=scenario_parameters(
                'fig6_lines', 'robot_sim', duration=1.0, **(TIMING if timing else {})
            )
            + push,
        )
        ctl = PassiveControllerNode(
            context=ctx,
            parameter_overrides=scenario_parameters('fig6_lines', 'passive_controller')
            + [Parameter('energy_correction.enabled', value=correction)],
        )
        col = Collector(ctx, {'joint_states': JointState})
        decode, whole = ctl._decode_state, []  # the states decoded into a message object

        def counted(data):
            whole.append(data)
            return decode(data)

        counted.numbers = decode.numbers
        ctl._decode_state = counted
        add(ex, nodes, sim, ctl, col)
        assert spin_until(ex, lambda: sim.finished.done(), 60)
        spin_until(ex, lambda: len(col.msgs['joint_states']) >= 1001, 5)
    states = col.msgs['joint_states']
    assert len(states) == 1001 and sim.stats['timeouts'] == 0
    # The loop took the compiled path (reader.read_known on the bytes) for all but the first
    # state of each layout: robot_sim's first state has no effort, the ones after it do.
    assert 1 <= len(whole) <= 2, len(whole)
    arm = RobotModel.two_link()
    ctrl = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    if correction:
        ctrl = SampledPassiveController(ctrl)  # the period learned from the stamps, like the node

    def pulse(t):
        return np.array([0.0, 2.0]) if 0.5 - 1e-9 <= t < 0.6 - 1e-9 else np.zeros(2)

    channel = (
        CommandChannel(
            2,
            *(TIMING[k] for k in ('command_delay', 'late_probability', 'late_burst', 'late_seed')),
        )
        if timing
        else None
    )
    t, Q, V, T = simulate(
        arm,
        ctrl,
        states[0].position,
        states[0].velocity,
        1.0,
        1000.0,
        disturbance=pulse,
        channel=channel,
    )
    Qr = np.array([m.position for m in states])
    Vr = np.array([m.velocity for m in states])
    Er = np.array([m.effort for m in states])
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in states])
    np.testing.assert_allclose(stamps, t, atol=1e-9)
    np.testing.assert_allclose(Qr, Q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Vr, V, rtol=0, atol=1e-12)
    # effort at t_k is the actuator torque of the step that ended at t_k (disturbance excluded).
    np.testing.assert_allclose(Er[1:], T[:-1], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(Er[0], 0.0)
    # The push did act: the velocity jumps by about M^-1 tau_e * 0.1 s over the pulse.
    assert np.abs(Vr[600] - Vr[500]).max() > 0.2
    if timing:
        assert sim.report()['held'] == channel.stats['held'] > 100


class FakeController(Node):
    """Answers each state with a command of our choosing."""

    def __init__(self, ctx, command):
        super().__init__('fake_controller', context=ctx)
        self.command = command
        self.pub = self.create_publisher(
            Float64MultiArray, 'effort_controller/commands', COMMAND_QOS
        )
        self.create_subscription(JointState, 'joint_states', self._on, STATE_QOS)
        self.answers = 0

    def _on(self, msg):
        self.answers += 1
        out = Float64MultiArray(data=list(self.command(self.answers)))
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        # The answers label, as passive_controller's (robot_sim applies only labelled answers).
        out.layout.dim = [MultiArrayDimension(label=command_label(msg.name) + str(stamp))]
        self.pub.publish(out)


@pytest.mark.parametrize(
    'bad', [[1.0], [1.0, 2.0, 3.0], [float('nan'), 0.0], [0.0, float('inf')], [1e6, 0.0]]
)
def test_bad_commands_are_refused_and_never_integrated(bad):
    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(
            context=ctx,
            parameter_overrides=[
                Parameter('duration', value=0.05),
                Parameter('initial.qdot', value=[0.5, -0.3]),
                Parameter('lockstep_timeout', value=0.05),
            ],
        )
        # Every other command is bad; the good ones are a small constant torque.
        fake = FakeController(ctx, lambda k: bad if k % 2 else [0.1, -0.1])
        col = Collector(ctx, {'joint_states': JointState})
        add(ex, nodes, sim, fake, col)
        assert spin_until(ex, lambda: sim.finished.done(), 30)
        spin_until(ex, lambda: len(col.msgs['joint_states']) >= 51, 5)
    # A refused command does not step the sim: the state waits for a good answer, here none comes,
    # so lockstep_timeout steps it with zero torque. Valid ones are applied as sent.
    assert sim.stats['rejected'] == 25 and sim.stats['timeouts'] == 25 and sim.stats['steps'] == 50
    eff = np.array([m.effort for m in col.msgs['joint_states'][1:]])
    assert np.all(np.isfinite([m.position + m.velocity for m in col.msgs['joint_states']]))
    np.testing.assert_array_equal(eff[0::2], 0.0)
    np.testing.assert_array_equal(eff[1::2], np.tile([0.1, -0.1], (25, 1)))


class Rogue(Node):
    """Another commander on the sim's topic: a plausible torque, or a malformed one, fast."""

    def __init__(self, ctx, data):
        super().__init__('rogue', context=ctx)
        self.pub = self.create_publisher(
            Float64MultiArray, 'effort_controller/commands', COMMAND_QOS
        )
        self.msg = Float64MultiArray(data=data)
        self.sent = 0
        self.create_timer(0.0004, self._send)

    def _send(self):
        self.pub.publish(self.msg)
        self.sent += 1


@pytest.mark.parametrize(
    'data', [[0.9, -0.9], [float('nan'), 0.0], [1.0]], ids=['plausible', 'nan', 'short']
)
def test_a_second_commander_never_reaches_the_plant(data):
    """
    A second commander never reaches the plant.

    Before: in lockstep every rogue message stepped the sim (a plausible torque applied on 1 567 of
    8 000 steps, silently); a malformed one was a zero-torque step. passive_controller's commands
    name the state they answer, so the sim applies only those: the run is the offline loop to
    rounding, as without the rogue, and the rogue's messages are counted and reported.
    """
    with ros_context() as (ctx, ex, nodes):
        sim, ctl = fig6_nodes(ctx, duration=0.5)
        col = Collector(ctx, {'joint_states': JointState})
        add(ex, nodes, ctl, col)
        assert spin_until(ex, lambda: ctl.cmd_pub.get_subscription_count() >= 0, 1)
        add(ex, nodes, sim)
        assert spin_until(ex, lambda: sim.k >= 10, 30)  # the controller's answers came first
        rogue = Rogue(ctx, data)
        add(ex, nodes, rogue)
        assert spin_until(ex, lambda: sim.finished.done(), 60)
        spin_until(ex, lambda: len(col.msgs['joint_states']) >= 501, 5)
    assert rogue.sent > 100 and sim.stats['foreign'] + sim.stats['rejected'] > 50, (
        rogue.sent,
        sim.stats,
    )
    assert sim.stats['commanders'] == 2 and sim.stats['timeouts'] == 0
    states = col.msgs['joint_states']
    arm = RobotModel.two_link()
    law = SampledPassiveController(PassiveController(arm, ConstantField([1.0, -2.0]), 1.5))
    t, Q, V, T = simulate(arm, law, states[0].position, states[0].velocity, 0.5, 1000.0)
    np.testing.assert_allclose(np.array([m.position for m in states]), Q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        np.array([m.effort for m in states])[1:], T[:-1], rtol=0, atol=1e-12
    )


def test_lockstep_timeout_steps_with_zero_torque():
    """A controller that answers only the first 3 states: the sim carries on with zero torque."""
    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(
            context=ctx,
            parameter_overrides=[
                Parameter('duration', value=0.006),
                Parameter('lockstep_timeout', value=0.05),
                Parameter('initial.qdot', value=[0.5, -0.3]),
            ],
        )

        class Quits(FakeController):

            def _on(self, msg):
                if self.answers < 3:
                    super()._on(msg)

        fake = Quits(ctx, lambda k: [0.2, 0.2])
        add(ex, nodes, sim, fake)
        assert spin_until(ex, lambda: sim.finished.done(), 30)
    assert sim.stats['timeouts'] == 3 and sim.stats['steps'] == 6
    np.testing.assert_array_equal(sim.applied, 0.0)


@pytest.mark.realtime
def test_realtime_mode_runs_on_the_wall_clock_and_zeroes_stale_commands():
    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(
            context=ctx,
            parameter_overrides=[
                Parameter('mode', value='realtime'),
                Parameter('rate_hz', value=200.0),
                Parameter('duration', value=0.5),
                Parameter('initial.qdot', value=[0.5, -0.3]),
                Parameter('wait_for_subscribers', value=0),
            ],
        )
        add(ex, nodes, sim)
        import time

        t0 = time.monotonic()
        assert spin_until(ex, lambda: sim.finished.done(), 10)
        elapsed = time.monotonic() - t0
    assert sim.stats['steps'] == 100
    assert 0.4 < elapsed < 2.0  # paced by the wall clock, not as fast as possible
    np.testing.assert_array_equal(sim.applied, 0.0)  # no controller: zero torque


def _pushed(torque, duration=0.1, **params):
    """
    Run robot_sim in lockstep with one disturbance message at t = 10 ms.

    robot_sim in lockstep (zero-torque controller) that gets one 'disturbance' message at t = 10
    ms.
    """
    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(
            context=ctx,
            parameter_overrides=[Parameter('duration', value=duration)]
            + [Parameter(k, value=v) for k, v in params.items()],
        )
        fake = FakeController(ctx, lambda k: [0.0, 0.0])
        pub_node = Node('pusher', context=ctx)
        pub = pub_node.create_publisher(Float64MultiArray, 'disturbance', 10)
        col = Collector(ctx, {'joint_states': JointState})
        add(ex, nodes, sim, fake, pub_node, col)
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0 and sim.k >= 10, 30)
        pub.publish(Float64MultiArray(data=torque))
        assert spin_until(ex, lambda: sim.finished.done(), 30)
        spin_until(ex, lambda: len(col.msgs['joint_states']) > round(duration * 1000), 5)
    return sim, col.msgs['joint_states']


def test_disturbance_topic_acts_for_a_bounded_time():
    sim, states = _pushed([1.0, 0.0], duration=0.3, **{'disturbance_topic.hold': 0.05})
    arm = RobotModel.two_link()
    ek = np.array([arm.kinetic_energy(np.array(m.position), np.array(m.velocity)) for m in states])
    start = sim.robot.push_until - 50
    # At rest until the message, then tau_e = [1, 0] for exactly 50 steps (0.05 s), then free
    # motion: kinetic energy constant again (RK4: ~1e-12), supplied by the environment alone.
    assert np.all(ek[: start + 1] == 0.0)
    assert np.all(np.diff(ek[start:][:51]) > 0)
    after = ek[start:][50:]
    assert after[0] > 1e-4 and np.ptp(after) < 1e-10 * after[0]
    # effort excludes the external torque (contract): the actuator applied zero throughout.
    assert all(max(abs(x) for x in m.effort) == 0.0 for m in states)


@pytest.mark.parametrize('torque', [[1e9, 0.0], [0.0, -1e300], [1001.0, 0.0]])
def test_a_disturbance_beyond_max_disturbance_is_refused(torque):
    """
    A disturbance beyond max_disturbance is refused.

    Before: one 1e9 N m message made the state NaN for good. max_disturbance defaults to
    max_command (1000 N m): refused, counted, and the run goes on at rest.
    """
    sim, states = _pushed(torque)
    assert sim.failed is None and sim.stats['disturbances_refused'] == 1 and sim.k == 100
    assert all(m.velocity.tolist() == [0.0, 0.0] for m in states)


def test_a_state_that_goes_non_finite_stops_the_sim_and_says_why():
    """
    A state that goes non-finite stops the sim, and it says why.

    If the sim's own state is not finite after a step (here: a 1e300 N m push the user allowed), it
    stops stepping, publishes nothing more, and the run ends as failed (the console script exits
    1).
    """
    sim, states = _pushed([1e300, 1e300], max_disturbance=1e301)
    assert sim.failed and 'non-finite' in sim.failed and sim.finished.result() is False
    assert sim.k < 100 and all(
        np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.velocity)) for m in states
    )
    assert sim.report()['failed'] == sim.failed


def test_bad_start_parameters_name_the_parameter():
    with ros_context() as (ctx, ex, nodes):
        for overrides, msg in [
            ([Parameter('mode', value='fast')], "'mode' must be 'lockstep' or 'realtime'"),
            ([Parameter('initial.q', value=[0.0, 0.0, 0.0])], 'initial.q must have 2 entries'),
            ([Parameter('disturbance.start', value=[1.0])], 'disturbance pulses'),
            ([Parameter('rate_hz', value='x')], "'rate_hz' must be of type double"),
            ([Parameter('rate_hz', value=0.0)], "'rate_hz' must be > 0"),
            ([Parameter('model.urdf', value='/nope.urdf')], 'URDF not found'),
            ([Parameter('typo', value=1.0)], 'unknown parameter.*typo'),
            ([Parameter('command_delay', value=-1)], "'command_delay' must be >= 0"),
            ([Parameter('late_probability', value=1.5)], "'late_probability' must be >= 0, < 1"),
            ([Parameter('late_burst', value=0)], "'late_burst' must be >= 1"),
            (
                [Parameter('mode', value='realtime'), Parameter('command_delay', value=1)],
                "in realtime the machine's own timing applies",
            ),
            ([Parameter('max_command', value=-1.0)], "'max_command' must be > 0, got -1"),
            (
                [Parameter('command_timeout', value=float('nan'))],
                "'command_timeout' must be finite",
            ),
            ([Parameter('duration', value=-5.0)], "'duration' must be >= 0"),
            (
                [Parameter('disturbance_topic.hold', value=-1.0)],
                "'disturbance_topic.hold' must be > 0",
            ),
            (
                [
                    Parameter('disturbance.start', value=[1.0]),
                    Parameter('disturbance.duration', value=[0.1]),
                    Parameter('disturbance.torque', value=[0.0, 5000.0]),
                ],
                'exceeds max_disturbance = 1000',
            ),
        ]:
            with pytest.raises(ConfigError, match=msg):
                RobotSim(context=ctx, parameter_overrides=overrides)


@pytest.mark.realtime
def test_a_second_commander_is_ignored_in_realtime():
    """Before: in realtime a plausible rogue torque was applied on 1 061 steps, silently."""
    with ros_context() as (ctx, ex, nodes):
        sim, ctl, col = realtime_fig6(ctx)
        add(ex, nodes, sim, ctl, col)
        assert spin_until(ex, lambda: sim.k >= 10, 30)
        rogue = Rogue(ctx, [0.9, -0.9])
        add(ex, nodes, rogue)
        assert spin_until(ex, lambda: sim.finished.done(), 30)
        spin_until(ex, lambda: len(col.msgs['joint_states']) >= 201, 5)
    assert rogue.sent > 100 and sim.stats['foreign'] > 50, (rogue.sent, sim.stats)
    assert not any(list(m.effort) == [0.9, -0.9] for m in col.msgs['joint_states'])


def test_a_late_tick_steps_every_missed_period_and_never_drifts():
    """
    The realtime loop keeps absolute deadlines: a late tick costs no time.

    Every 50th plant step is made 3.5 ms slow (a stall of the sim's own thread, at 1 kHz), and the
    one from 1.234 s 8 ms slow. The ticks after it step the arm through the periods it missed
    with the held command and publish the state reached: the run still takes its duration in wall
    time (within 25 %: thread start and the last ticks; a loop that drifted would take ~2 ms more
    per stall, +14 % here, and one that waited a period after each late tick +20 %), every period
    is stepped, the states that come out are on the grid, and the report counts the overruns and
    the missed periods and says when the latest tick was.
    """
    import time

    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(context=ctx, parameter_overrides=[
            Parameter('mode', value='realtime'), Parameter('rate_hz', value=1000.0),
            Parameter('duration', value=2.0), Parameter('initial.qdot', value=[0.5, -0.3]),
            Parameter('wait_for_subscribers', value=2),  # the collector and the commander
        ])
        step = sim.robot.step

        def slow_every_50th(tau):
            if sim.robot.k % 50 == 49 or sim.robot.k == 1234:
                end = time.perf_counter() + (8e-3 if sim.robot.k == 1234 else 3.5e-3)
                while time.perf_counter() < end:  # the thread itself is late
                    pass
            return step(tau)

        sim.robot.step = slow_every_50th
        col = Collector(ctx, {'joint_states': JointState})
        add(ex, nodes, sim, col, FakeController(ctx, lambda k: [0.0, 0.0]))
        assert spin_until(ex, lambda: sim.k > 0, 20)
        t0, k0 = time.monotonic(), sim.k
        assert spin_until(ex, lambda: sim.finished.done(), 20)
        elapsed = time.monotonic() - t0 + k0 / 1000.0  # the wall time since t = 0
        spin_until(ex, lambda: False, 0.3)
    report = sim.report()
    assert sim.stats['steps'] == 2000
    assert 1.9 < elapsed < 2.5, elapsed
    assert report['overruns'] >= 30 and report['missed_periods'] >= 2 * 30, report
    assert report['tick_late_ms_max'] > 2.0
    # The latest wake-up is the one after the 8 ms step (~7 ms late, at 1.235 s or a tick or two
    # on where the machine delayed the catch-up), unless the machine itself stalled the thread
    # longer. (The 3.5 ms steps alone left it to chance: the machine made a tick 3.2 ms late.)
    at = report['tick_late_max_at_s']
    assert 1.234 < at <= 1.238 or report['tick_late_ms_max'] > 7.5, (at, report)
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                       for m in col.msgs['joint_states']])
    stamps = stamps[int(np.argmax(stamps > 0)) - 1:]  # the handshake offers t = 0 until answered
    k = np.round(stamps * 1000.0)
    np.testing.assert_allclose(stamps * 1000.0, k, atol=1e-6)
    assert np.all(np.diff(k) >= 1) and k[-1] == 2000
    assert len(k) == 2001 - report['missed_periods']  # t = 0 and every state published


_ROGUE = """
import rclpy, sys, time
from std_msgs.msg import Float64MultiArray
rclpy.init()
n = rclpy.create_node('rogue')
pub = n.create_publisher(Float64MultiArray, 'effort_controller/commands', 10)
junk = Float64MultiArray(data=[float(x) for x in sys.argv[2].split(',')])
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end:
    pub.publish(junk)
    time.sleep(0.001)
"""


def _rogue_process(seconds: float, data: str):
    """Start a commander in a process of its own, publishing ``data`` at ~1 kHz for ``seconds``."""
    import os
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, '-c', _ROGUE, str(seconds), data],
                            env=dict(os.environ))


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_a_flood_of_junk_commands_costs_the_sim_no_state(mode):
    """
    A rogue publishing junk commands at ~1 kHz: every one refused, counted, and the states go on.

    Each refusal used to go through rclpy's throttled logger (0.5-0.7 ms a call even when the
    line was suppressed): in realtime no state came for 2.5-3.3 s. Now the longest gap between
    states stays within 1 s (tens of ms measured; the flood lasts the run).
    """
    rogue = _rogue_process(10, '1,2,3')  # the wrong length: refused by the sim
    try:
        with ros_context() as (ctx, ex, nodes):
            sim = RobotSim(context=ctx, parameter_overrides=[
                Parameter('mode', value=mode), Parameter('rate_hz', value=500.0),
                Parameter('duration', value=3.0), Parameter('initial.qdot', value=[0.5, -0.3]),
                Parameter('wait_for_subscribers', value=2),
            ])
            col = Collector(ctx, {'joint_states': JointState})
            add(ex, nodes, sim, col)
            # The flood is on before the run starts (the commander comes after it).
            assert spin_until(ex, lambda: sim.stats['foreign'] + sim.stats['rejected'] > 20, 20)
            add(ex, nodes, FakeController(ctx, lambda k: [0.0, 0.0]))
            assert spin_until(ex, lambda: sim.finished.done(), 30)
            spin_until(ex, lambda: False, 0.3)
    finally:
        rogue.kill()
        rogue.wait(10)
    # the rogue was heard (~1 kHz through the run), and ignored: it names no state
    assert sim.stats['foreign'] + sim.stats['rejected'] > (500 if mode == 'realtime' else 50), (
        sim.stats)
    if mode == 'lockstep':  # no answer waited for in vain (realtime: the states go on, below)
        assert sim.stats['timeouts'] == 0
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                       for m in col.msgs['joint_states']])
    assert stamps[-1] == pytest.approx(3.0)
    # Within 1 s: a loaded 2-core host stalls a Python process for a few hundred ms now and then
    # (0.3 s seen once in a clean-clone CI run); the flaw this guards against stalled 2.5-3.3 s.
    assert np.max(np.diff(stamps)) < 1.0, np.max(np.diff(stamps))


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_a_rogue_commander_that_comes_first_never_reaches_the_plant(mode):
    """
    An unlabelled commander on the graph before the controller: its torques are never applied.

    The first good command used to decide whether commands must carry the answers label, so a
    rogue that came first switched the protection off (lockstep: applied on 3 117 of 8 000 steps,
    kinetic energy 0.635 -> 65.6 J). Labels are required now (commands_labelled, default true).
    """
    rogue = _rogue_process(10, '0.9,-0.9')  # a process of its own, on the graph first
    with ros_context() as (ctx, ex, nodes):
        if mode == 'lockstep':
            sim, ctl = fig6_nodes(ctx, duration=0.3, wait_for_subscribers=2)
            col = Collector(ctx, {'joint_states': JointState})
        else:
            sim, ctl, col = realtime_fig6(ctx)
        add(ex, nodes, sim, col)
        # The rogue's commands reach the sim before the controller exists.
        assert spin_until(ex, lambda: sim.stats['foreign'] + sim.stats['rejected'] > 20, 20)
        add(ex, nodes, ctl)
        assert spin_until(ex, lambda: sim.finished.done(), 60)
        spin_until(ex, lambda: False, 0.3)
    rogue.kill()
    rogue.wait(10)
    assert sim.stats['foreign'] > 50, sim.stats
    efforts = [list(m.effort) for m in col.msgs['joint_states']]
    assert [0.9, -0.9] not in efforts
    assert sim.stats['blocked'] == 0


_COPIER = """
import rclpy, sys
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from passive_compensation_ros.nodes.wire import command_label, COMMAND_QOS, STATE_QOS
import time
rclpy.init()
n = rclpy.create_node('label_copier')
pub = n.create_publisher(Float64MultiArray, 'effort_controller/commands', COMMAND_QOS)
# Heard by the sim before it hears us: our joint_states subscription, which the sim waits for,
# comes only once our commands reach it (on a busy machine the publisher matched after the run).
deadline = time.monotonic() + 60.0
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    rclpy.spin_once(n, timeout_sec=0.05)

def answer(m):  # each state answered with the controller's label and a torque of its own
    out = Float64MultiArray(data=[0.9, -0.9])
    stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
    out.layout.dim = [MultiArrayDimension(label=command_label(m.name) + str(stamp))]
    pub.publish(out)

n.create_subscription(JointState, 'joint_states', answer, STATE_QOS)
try:
    rclpy.spin(n)
except BaseException:
    pass
"""


def test_a_rogue_that_copies_the_label_stops_every_command_and_is_reported():
    """
    A rogue process answering each state with the right label: two answers to one state stop all.

    Without a publisher identity per message (rclpy on Jazzy gives none) the sim cannot tell which
    answer is the controller's; it used to apply whichever came first (+37 % kinetic energy in
    lockstep). Now the second answer to a state is a fault: from then on zero torque, the run goes
    on, the report says why. At most two applied commands can be the rogue's: the one applied
    before the duplicate came, and an answer to the t = 0 state, not checked for a second answer
    (the sim offers that state until it is answered, so a controller may answer it more than
    once). The copier is there from the start, so it can answer t = 0 first.
    """
    import os
    import subprocess
    import sys

    copier = subprocess.Popen([sys.executable, '-c', _COPIER], env=dict(os.environ))
    try:
        with ros_context() as (ctx, ex, nodes):
            # The sim starts once the collector, the controller and the copier all hear it (the
            # copier subscribes once its commands reach the sim).
            sim, ctl = fig6_nodes(ctx, duration=0.5, wait_for_subscribers=3)
            col = Collector(ctx, {'joint_states': JointState})
            add(ex, nodes, ctl, col, sim)
            assert spin_until(ex, lambda: sim.finished.done(), 60)
            spin_until(ex, lambda: False, 0.3)
    finally:
        copier.kill()
        copier.wait(10)
    report = sim.report()
    assert sim.stats['blocked'] >= 1 and 'two commands answered the state' in report['blocked_why']
    efforts = np.array([list(m.effort) for m in col.msgs['joint_states']])
    rogue = np.all(efforts == [0.9, -0.9], axis=1)
    assert rogue.sum() <= 2, rogue.sum()
    # Blocked at the copier's first duplicate answer (it hears every state from the start), then
    # zero torque to the end.
    blocked_at = int(np.flatnonzero(np.any(efforts != 0.0, axis=1))[-1]) + 1  # the last command
    assert blocked_at < 300 and np.all(efforts[blocked_at:] == 0.0), blocked_at
    assert len(efforts) == 501  # the run went on to its end


def test_command_bytes_no_decoder_takes_are_refused_and_cost_no_step():
    """The commands come as CDR bytes (recording/cdr.py decodes them); bad bytes never crash it."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray

    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(context=ctx, parameter_overrides=[Parameter('commands_labelled',
                                                                   value=False)])
        nodes.append(sim)
        for data in (b'', b'\x00\x01\x00\x00\xff', b'\x00\x01\x00\x00' + b'\xff' * 64):
            sim._on_command_bytes(data)
        assert sim.stats['rejected'] == 3 and sim.stats['steps'] == 0
        sim._on_command_bytes(serialize_message(Float64MultiArray(data=[1e9, 0.0])))
        assert sim.stats['rejected'] == 4  # decoded, then refused as beyond max_command
