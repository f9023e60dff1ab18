"""
passive_controller node.

passive_controller node: the Fig. 6 closed loop, live parameter changes through the parameter
service (what `ros2 param set` calls), bad input, and the two nodes as separate processes.
"""

import contextlib
import math
import os
import shutil
import subprocess
import sys

from conftest import FIG6_Q0, FIG6_QDOT0, ROOT
import numpy as np
from passive_compensation_ros import ConstantField, PassiveController, RobotModel
from passive_compensation_ros.nodes.parameters import ConfigError
from passive_compensation_ros.nodes.passive_controller import ENERGY_FIELDS, PassiveControllerNode
from passive_compensation_ros.nodes.robot_sim import RobotSim
from passive_compensation_ros.nodes.wire import STATE_QOS
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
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
from std_msgs.msg import Float64MultiArray

pytestmark = pytest.mark.ros

F = {name: i for i, name in enumerate(ENERGY_FIELDS)}


def run_loop(scenario, sim_overrides=None, ctl_overrides=None, timeout=120):
    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(
            context=ctx,
            parameter_overrides=scenario_parameters(
                scenario, 'robot_sim', **(sim_overrides or {})
            ),
        )
        ctl = PassiveControllerNode(
            context=ctx,
            parameter_overrides=scenario_parameters(
                scenario, 'passive_controller', **(ctl_overrides or {})
            ),
        )
        col = Collector(
            ctx,
            {
                'joint_states': JointState,
                'passive_controller/energy': Float64MultiArray,
                'effort_controller/commands': Float64MultiArray,
            },
        )
        add(ex, nodes, sim, ctl, col)
        assert spin_until(ex, lambda: sim.finished.done(), timeout)
        spin_until(ex, lambda: len(col.msgs['passive_controller/energy']) >= sim.k, 5)
    return sim, ctl, col


@pytest.mark.slow
def test_fig6_closed_loop_lockstep():
    sim, ctl, col = run_loop('fig6_lines')
    assert sim.k == 20000 and sim.stats['timeouts'] == 0
    E = np.array([m.data for m in col.msgs['passive_controller/energy']])
    assert E.shape == (20000, len(ENERGY_FIELDS))
    assert col.msgs['passive_controller/energy'][0].layout.dim[0].label == ','.join(ENERGY_FIELDS)
    t, ek, kp = E[:, F['t']], E[:, F['kinetic']], E[:, F['kinetic_p']]
    before, after = (t < 10.0), (t > 10.1)
    # Kinetic energy constant on each side of the push. The sampled loop (zero-order hold at 1 kHz)
    # breaks power continuity at first order in the period: ~1e-3 measured; 5e-3 bounds
    # it.
    assert np.ptp(ek[before]) / ek[0] < 5e-3
    assert np.ptp(ek[after]) / ek[after][0] < 5e-3
    assert abs(ek[after][0] - ek[before][-1]) > 0.05 * ek[0]  # the push changed the energy
    # The p-energy decays (Theorem 2, beta = 1.5 > beta_0 <= 1.21), before and after the push.
    assert kp[before][-1] < 1e-6 * kp[0]
    i_push = np.argmax(after)
    assert kp[-1] < 1e-6 * kp[after].max()
    assert np.all(E[:, F['beta0']] < 1.5) and np.all(E[:, F['switched_off']] == 0)
    # Power continuity of tau_a: zero to rounding at every sample.
    assert np.abs(E[:, F['power_a']]).max() < 1e-12
    # Straight tip lines through the origin (direction mod pi), and a different line after the
    # push.
    arm = RobotModel.two_link()
    Q = np.array([m.position for m in col.msgs['joint_states']])
    ts = np.array(
        [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in col.msgs['joint_states']]
    )
    tip = np.array([arm.tip_position(q)[:2] for q in Q])
    direction = np.degrees(np.mod(np.arctan2(tip[:, 1], tip[:, 0]), math.pi))
    spread_before = np.ptp(direction[(ts >= 5) & (ts <= 10)])
    spread_after = np.ptp(direction[ts >= 18])
    assert spread_before < 0.05 and spread_after < 0.05
    assert abs(np.median(direction[ts >= 18]) - np.median(direction[(ts >= 5) & (ts <= 10)])) > 1.0
    # The angle between qdot and w converges (to 0 here: the start is 45 deg off, nearer 0 than
    # pi).
    ctrl = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    last = col.msgs['joint_states'][-1]
    assert ctrl.angle(np.array(last.position), np.array(last.velocity)) < 1e-3
    del i_push


def test_torque_limit_in_the_loop_keeps_power_continuity():
    """
    Limit the torque: the whole vector is scaled, so tau_a stays workless.

    Fig. 6 with torque_limit 0.5 N m (the law asks up to 1.3 N m at the start): the limit scales
    the whole vector, so tau_a stays workless and the kinetic energy constant while the limit acts.
    """
    sim, ctl, col = run_loop('fig6_lines', {'duration': 2.0}, {'torque_limit': 0.5})
    E = np.array([m.data for m in col.msgs['passive_controller/energy']])
    tau = np.array([m.data for m in col.msgs['effort_controller/commands']])
    limited = E[:, F['limited']] == 1.0
    assert limited[:100].all() and limited.sum() > 300  # it acts for the first ~0.4 s
    assert np.abs(tau).max() <= 0.5 + 1e-12
    assert np.abs(E[:, F['power_a']]).max() < 1e-12  # <tau_a|qdot> = 0 to rounding
    ek = E[:, F['kinetic']]
    e = E[:, F['energy_error']]
    # While the command sits at the limit the energy correction has no room in one direction (it
    # never adds to an excess), so the sampling error builds up there (6e-6 e0 measured; plain hold
    # without a limit: 1e-3 over 2 s). Bound 1e-5 e0. Once the limit lets go it is corrected: back
    # to ~1e-13.
    assert e.max() < 1e-5 * ek[0] and np.max(ek) - ek[0] < 1e-5 * ek[0]
    assert abs(e[-1]) < 1e-9 * ek[0] and abs(ek[-1] - ek[0]) < 1e-9 * ek[0]
    # Slower, but it still steers: the misalignment falls (45 deg at the start).
    law = PassiveController(RobotModel.two_link(), ConstantField([1.0, -2.0]), 1.5)
    last = col.msgs['joint_states'][-1]
    assert math.degrees(law.angle(np.array(last.position), np.array(last.velocity))) < 20.0


class ParamSetter(Node):

    def __init__(self, ctx):
        super().__init__('param_setter', context=ctx)
        self.client = AsyncParameterClient(self, 'passive_controller')


def set_params(ex, setter, params):
    fut = setter.client.set_parameters(params)
    assert spin_until(ex, fut.done, 10)
    return fut.result().results


@contextlib.contextmanager
def fig6_live():
    """Fig. 6 running (robot_sim, passive_controller), a parameter client, the energy messages."""
    with ros_context() as (ctx, ex, nodes):
        sim, ctl = fig6_nodes(ctx, duration=0.0)
        setter = ParamSetter(ctx)
        col = Collector(ctx, {'passive_controller/energy': Float64MultiArray})
        add(ex, nodes, sim, ctl, setter, col)
        assert spin_until(ex, lambda: setter.client.wait_for_services(0.0) and sim.k > 100, 20)
        yield ex, sim, ctl, setter, col.msgs['passive_controller/energy']


def test_live_parameter_changes_through_the_service():
    with fig6_live() as (ex, sim, ctl, setter, energy):

        # Accepted: acts at the next sample.
        (r,) = set_params(ex, setter, [Parameter('beta', value=0.8)])
        assert r.successful
        k = len(energy)
        assert spin_until(ex, lambda: len(energy) > k + 5, 10)
        assert energy[-1].data[F['beta']] == 0.8
        # 0.8 < sup beta_0 = 1.21 for this field: once the motion shows a beta_0 above it, Theorem
        # 2 no longer applies, said once.
        assert spin_until(ex, lambda: ctl.beta_warned, 10) and ctl.beta0_seen > 0.8
        (r,) = set_params(ex, setter, [Parameter('field.w', value=[2.0, -1.0])])
        assert r.successful and ctl.controller.field.vector.tolist() == [2.0, -1.0]
        (r,) = set_params(ex, setter, [Parameter('field.type', value='potential')])
        assert r.successful and ctl.controller.field.has_potential

        # Refused, with a reason a person understands; the node keeps running on its last good
        # values.
        refused = {
            # an inclusive range: rclpy's own check refuses it first, naming the range
            'beta': (Parameter('beta', value=0.0), 'beta out of range Min: 0.001, Max: 10000.0'),
            'beta_nan': (Parameter('beta', value=float('nan')), 'beta out of range'),
            # Huge finite values used to be accepted and quietly switch the law off or refuse every
            # state.
            'beta_huge': (Parameter('beta', value=1e308), 'beta out of range Min: 0.001'),
            # Inclusive bounds are rclpy's FloatingPointRange too: it refuses first, in its words.
            'w_min_huge': (
                Parameter('w_min', value=1e308),
                'Parameter w_min out of range Min: 0.0, Max: 1000.0',
            ),
            'w_huge': (
                Parameter('field.w', value=[1e154, 1e154]),
                "'field.w' must be >= -1e3, <= 1e3",
            ),
            'mu_huge': (
                Parameter('potential.mu', value=1e308),
                "'potential.mu' must be > 0, <= 1e6",
            ),
            'w_zero': (Parameter('field.w', value=[0.0, 0.0]), 'field.w must have a length >='),
            'w_tiny': (Parameter('field.w', value=[1e-300, 0.0]), 'field.w must have a length >='),
            'beta_tiny': (Parameter('beta', value=1e-300), 'beta out of range Min: 0.001'),
            'torque_limit_tiny': (Parameter('torque_limit', value=1e-300),
                                  'torque_limit must be >= 0.001 N m'),
            'type': (
                Parameter('field.type', value='spline'),
                "'field.type' must be 'constant' or 'potential'",
            ),
            'target': (Parameter('potential.target', value=[5.0, 0.0]), "out of the arm's reach"),
            'mu': (Parameter('potential.mu', value=-1.0), "'potential.mu' must be > 0"),
            'model': (Parameter('model.link_masses', value=[2.0, 2.0]), 'read-only'),
            'barrier': (Parameter('limits.margin', value=0.2),
                        'the model has no joint position limits'),
            'wrongtype': (Parameter('beta', value='fast'), 'type'),
        }
        for key, (param, reason) in refused.items():
            (r,) = set_params(ex, setter, [param])
            assert not r.successful, key
            assert reason in r.reason, (key, r.reason)
        (r,) = set_params(ex, setter, [Parameter('field.type', value='constant')])
        (r2,) = set_params(ex, setter, [Parameter('field.w', value=[1.0, 2.0, 3.0])])
        assert r.successful and not r2.successful and '3 entries but the model has 2' in r2.reason
        assert ctl.controller.beta == 0.8 and ctl.controller.field.vector.tolist() == [2.0, -1.0]
        k = sim.k
        assert spin_until(ex, lambda: sim.k > k + 100, 10)  # still running

        (r,) = set_params(ex, setter, [Parameter('enabled', value=False)])
        assert r.successful
        k = len(energy)
        assert spin_until(ex, lambda: len(energy) > k + 5, 10)
        assert energy[-1].data[F['enabled']] == 0.0
        # Constant field, tau_a off: nothing but the energy correction of the sampling error left
        # from before, which is tiny (e ~ 1e-9 J at 1 kHz) and along qdot.
        assert np.abs(sim.applied).max() < 1e-6

        refused = {
            'speed': (
                Parameter('energy_correction.max_speed_change', value=0.0),
                'must be > 0, <= 1',
            ),
            'speed2': (
                Parameter('energy_correction.max_speed_change', value=1.5),
                'must be > 0, <= 1',
            ),
            'delay': (  # an inclusive range: rclpy's IntegerRange refuses it, in its words
                Parameter('energy_correction.assumed_delay', value=-1),
                'out of range. Min: 0, Max: 1000',
            ),
            'fallback': (Parameter('energy_correction.fallback_error', value=0.0), 'must be > 0'),
            'period': (Parameter('energy_correction.period', value=-1.0), '>= 0'),
        }
        for key, (param, reason) in refused.items():
            (r,) = set_params(ex, setter, [param])
            assert not r.successful and reason in r.reason, (key, r.reason)
        (r,) = set_params(ex, setter, [Parameter('energy_correction.midpoint', value=False)])
        assert r.successful and not ctl.sampled.midpoint
        (r,) = set_params(ex, setter, [Parameter('energy_correction.midpoint', value='yes')])
        assert not r.successful and ctl.sampled.midpoint is False
        (r,) = set_params(ex, setter, [Parameter('energy_correction.enabled', value=False)])
        assert r.successful and not ctl.sampled.correct
        k = len(energy)
        assert spin_until(ex, lambda: len(energy) > k + 5, 10)
        assert energy[-1].data[F['correcting']] == 0.0
        assert sim.applied.tolist() == [0.0, 0.0]  # plain hold, tau_a off: nothing


class StatePublisher(Node):

    def __init__(self, ctx):
        super().__init__('state_source', context=ctx)
        self.pub = self.create_publisher(JointState, 'joint_states', STATE_QOS)
        self.commands = []
        self.create_subscription(
            Float64MultiArray,
            'effort_controller/commands',
            lambda m: self.commands.append(list(m.data)),
            STATE_QOS,
        )
        self.sec = 0

    def send(self, names, position, velocity):
        m = JointState(name=names, position=position, velocity=velocity)
        self.sec += 1
        m.header.stamp.sec = self.sec
        self.pub.publish(m)


def test_bad_joint_states_are_refused_and_reordered_ones_handled_by_name():
    arm = RobotModel.two_link()
    core = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5)
    q, v = FIG6_Q0, FIG6_QDOT0
    expected = core.torque(q, v)
    with ros_context() as (ctx, ex, nodes):
        ctl = PassiveControllerNode(
            context=ctx, parameter_overrides=[Parameter('joints', value=['joint2', 'joint1'])]
        )
        src = StatePublisher(ctx)
        add(ex, nodes, ctl, src)
        assert spin_until(
            ex,
            lambda: (
                src.pub.get_subscription_count() > 0 and ctl.cmd_pub.get_subscription_count() > 0
            ),
            10,
        )
        nan = float('nan')
        bad = [
            (['joint1', 'joint2'], [nan, 0.0], [0.0, 0.0]),
            (['joint1', 'joint2'], [0.0, 0.0], [0.0, float('inf')]),
            (['joint1', 'joint2'], [0.0, 0.0], []),  # no velocity
            (['joint1', 'joint2'], [0.0], [0.0, 0.0]),  # lengths disagree
            (['joint1', 'elbow'], [0.0, 0.0], [0.0, 0.0]),  # unknown / missing joint
            (['joint1'], [0.0], [0.0]),
            # More names than any robot has: refused at once, nothing cached (MAX_JOINT_NAMES = 10
            # 000).
            (
                ['joint1', 'joint2'] + [f'j{i}' for i in range(20_000)],
                [0.0] * 20_002,
                [0.0] * 20_002,
            ),
        ]
        for names, pos, vel in bad:
            src.send(names, pos, vel)
        # Reordered names and an extra joint: handled by name; command in the 'joints' order.
        src.send(['gripper', 'joint2', 'joint1'], [9.0, q[1], q[0]], [9.0, v[1], v[0]])
        assert spin_until(
            ex, lambda: len(src.commands) >= 1 and ctl.stats['refused'] >= len(bad), 10
        )
        spin_until(ex, lambda: False, 0.2)
        # An older stamp than the last one: refused (out-of-order delivery).
        src.sec -= 5
        src.send(['joint1', 'joint2'], list(q), list(v))
        spin_until(ex, lambda: ctl.stats['refused'] > len(bad), 5)
    assert ctl.stats['refused'] == len(bad) + 1
    assert len(ctl.reader._names) <= 3  # the 20 002-name layout was never cached
    assert len(src.commands) == 1
    np.testing.assert_allclose(src.commands[0], [expected[1], expected[0]], rtol=0, atol=1e-15)


def test_state_bytes_no_decoder_takes_are_refused_and_good_ones_read_as_rclpy_reads_them():
    """The states come as CDR bytes (decoded by recording/cdr.py); bad bytes never crash it."""
    from rclpy.serialization import serialize_message

    arm = RobotModel.two_link()
    expected = PassiveController(arm, ConstantField([1.0, -2.0]), 1.5).torque(FIG6_Q0, FIG6_QDOT0)
    with ros_context() as (ctx, ex, nodes):
        ctl = PassiveControllerNode(context=ctx)
        add(ex, nodes, ctl)
        for data in (b'', b'\x00\x01\x00\x00\xff', b'\x00\x01\x00\x00' + b'\xff' * 64):
            ctl._on_state_bytes(data)
        assert ctl.stats == {'commands': 0, 'refused': 3, 'internal': 0, 'outside': 0}
        msg = JointState(name=['joint1', 'joint2'], position=list(FIG6_Q0),
                         velocity=list(FIG6_QDOT0))
        msg.header.stamp.sec = 1
        ctl._on_state_bytes(serialize_message(msg))
        assert ctl.stats['commands'] == 1
        # the same numbers as the law's own (the message carries the floats bit for bit)
        np.testing.assert_array_equal(ctl._out.tau, expected)


@pytest.mark.parametrize('margin', [0.0, 0.3])
def test_beyond_its_joint_limits_the_arm_is_held_passively_and_the_law_resumes(tmp_path, margin):
    """
    At a stop the controller does not go silent: gravity compensation (and barrier), then the law.

    The limited two-link arm: 0.4 rad past the stop, the command is G(q) exactly (passive: nothing
    but the model's gravity, cancelled; zero for this arm, which moves in the plane normal to
    gravity), said once; with limits.margin, G(q) - dU_b(q): the barrier's push back inside. Back
    inside, the law again.
    """
    from test_model import limited_two_link

    urdf = str(limited_two_link(tmp_path))
    with ros_context() as (ctx, ex, nodes):
        ctl = PassiveControllerNode(
            context=ctx, parameter_overrides=[Parameter('model.urdf', value=urdf),
                                              Parameter('limits.margin', value=margin)]
        )
        src = StatePublisher(ctx)
        add(ex, nodes, ctl, src)
        assert spin_until(
            ex,
            lambda: (
                src.pub.get_subscription_count() > 0 and ctl.cmd_pub.get_subscription_count() > 0
            ),
            10,
        )
        src.send(['joint1', 'joint2'], [2.9, 0.5], [0.1, 0.1])  # 0.4 rad past the stop
        assert spin_until(ex, lambda: len(src.commands) == 1, 5)
        held = ctl.controller.limit_hold(np.array([2.9, 0.5]))
        np.testing.assert_array_equal(src.commands[0], held)
        if margin:  # inwards on joint 1 (past its upper stop), nothing on joint 2 (well inside)
            assert held[0] < -1.0 and held[1] == 0.0
        else:
            np.testing.assert_array_equal(held, ctl.model.gravity_torque(np.array([2.9, 0.5])))
        beyond = ctl.controller.torque(np.array([2.9, 0.5]), np.array([0.1, 0.1]))
        assert np.abs(beyond - held).max() > 1e-3  # the law would have pushed (8.5e-3 N m)
        src.send(
            ['joint1', 'joint2'], [2.55, 0.5], [0.1, 0.1]
        )  # within joint_limit_tolerance (0.1): the law
        assert spin_until(ex, lambda: len(src.commands) == 2, 5)
        law = ctl.controller.torque(np.array([2.55, 0.5]), np.array([0.1, 0.1]))
        # the law, as the energy mode commands it for its first sample (no interval to correct)
        np.testing.assert_allclose(src.commands[1], law, rtol=1e-9, atol=1e-9)
    assert ctl.stats == {'commands': 2, 'refused': 0, 'internal': 0, 'outside': 1}


def test_no_state_means_no_command_and_one_report():
    with ros_context() as (ctx, ex, nodes):
        ctl = PassiveControllerNode(
            context=ctx, parameter_overrides=[Parameter('state_timeout', value=0.2)]
        )
        src = StatePublisher(ctx)
        add(ex, nodes, ctl, src)
        assert spin_until(
            ex,
            lambda: (
                src.pub.get_subscription_count() > 0 and ctl.cmd_pub.get_subscription_count() > 0
            ),
            10,
        )
        src.send(['joint1', 'joint2'], list(FIG6_Q0), list(FIG6_QDOT0))
        assert spin_until(ex, lambda: len(src.commands) == 1, 5)
        assert spin_until(ex, lambda: ctl.silent, 2)  # stale: reported (once), nothing published
        spin_until(ex, lambda: False, 0.5)
        assert len(src.commands) == 1
        src.send(['joint1', 'joint2'], list(FIG6_Q0), list(FIG6_QDOT0))
        assert spin_until(ex, lambda: len(src.commands) == 2 and not ctl.silent, 5)


@pytest.mark.realtime
def test_realtime_closed_loop():
    """robot_sim on its wall-clock timer (200 Hz) with the controller: the loop closes."""
    with ros_context() as (ctx, ex, nodes):
        sim, ctl, col = realtime_fig6(ctx)
        add(ex, nodes, sim, ctl, col)
        assert spin_until(ex, lambda: sim.finished.done(), 30)
    eff = np.array([m.effort for m in col.msgs['joint_states']])
    # The sim starts once the controller is matched, so every step carries a command (the first
    # state's effort is 0). Slack of 2 timeouts / 10 zero steps for a stall of the test machine (>
    # 50 ms).
    assert sim.stats['steps'] == 200 and sim.stats['timeouts'] <= 2
    assert np.sum(np.any(eff != 0.0, axis=1)) >= 190
    # The report's statistics (figures for the benchmark, not asserted): present and consistent.
    r = sim.report()
    # steps + 1 states were published (the initial one too): the last one's answer may be in.
    assert r['answered'] <= r['steps'] + 1 and 0.0 <= r['on_time_fraction'] <= 1.0
    assert 0.0 < r['budget_ms_p1'] <= 1e3 / 200 and 0.0 <= r['full_period_fraction'] <= 1.0
    assert r['latency_ms_p50'] <= r['latency_ms_p99'] <= r['latency_ms_max']


def test_damping_is_set_live_and_takes_energy_at_once():
    """ros2 param set damping.*: checked with a reason, and the next sample damps."""
    with fig6_live() as (ex, sim, ctl, setter, energy):
        assert energy[-1].data[F['damping_power']] == 0.0  # the paper's law: nothing damps
        for param, reason in [(Parameter('damping.gain', value=-1.0), 'damping.gain out of range'),
                              (Parameter('damping.space', value='cartesian'),
                               "'damping.space' must be 'joint' or 'task'")]:
            (r,) = set_params(ex, setter, [param])
            assert not r.successful and reason in r.reason, r.reason
        (r,) = set_params(ex, setter, [Parameter('damping.gain', value=0.5)])
        assert r.successful and ctl.sampled.damping.gain == 0.5
        k = len(energy)
        assert spin_until(ex, lambda: len(energy) > k + 20, 10)
        last = energy[-1].data
        # -2 d U_k: the damping's power at the sample, exactly the joint-space form
        assert last[F['damping_power']] == pytest.approx(-2 * 0.5 * last[F['kinetic']], rel=1e-9)
        assert last[F['damped']] > 0.0


def test_beta_auto_is_set_live_and_gives_beta_back_when_off():
    """ros2 param set beta_auto.*: beta follows beta_0; switched off, beta is the parameter's."""
    with fig6_live() as (ex, sim, ctl, setter, energy):
        (r,) = set_params(ex, setter, [Parameter('beta_auto.margin', value=0.0)])
        assert not r.successful and 'beta_auto.margin' in r.reason, r.reason
        (r,) = set_params(ex, setter, [Parameter('beta_auto.enabled', value=True)])
        assert r.successful
        k = len(energy)
        assert spin_until(ex, lambda: len(energy) > k + 200, 20)
        b, b0 = energy[-1].data[F['beta']], energy[-1].data[F['beta0']]
        # beta_0 of Fig. 6 changes slowly (0.8 .. 1.21): 200 samples (4 time constants) after the
        # switch beta is within a few per cent of max(1, 3 beta_0)
        assert b != 1.5 and b == pytest.approx(max(1.0, 3.0 * b0), rel=0.05)
        (r,) = set_params(ex, setter, [Parameter('beta_auto.enabled', value=False)])
        assert r.successful and ctl.controller.beta == 1.5
        k = len(energy)
        assert spin_until(ex, lambda: len(energy) > k + 5, 10)
        assert energy[-1].data[F['beta']] == 1.5


def test_bad_start_parameters_name_the_parameter(tmp_path):
    with ros_context() as (ctx, ex, nodes):
        for overrides, msg in [
            ([Parameter('beta', value=-1.0)], "'beta' must be >= 0.001"),
            ([Parameter('field.w', value=[1.0])], 'field.w has 1 entries but the model has 2'),
            ([Parameter('field.type', value='x')], "'field.type' must be"),
            ([Parameter('joints', value=['joint1', 'wrist'])], "'joints'"),
            ([Parameter('beta', value=[1.0])], "'beta' must be of type double"),
            ([Parameter('fiel.w', value=[1.0, 2.0])], 'unknown parameter.*fiel.w'),
            # Before: "parameter max_gap must be > 0", an internal name.
            ([Parameter('state_timeout', value=-1.0)], "'state_timeout' must be > 0"),
            ([Parameter('beta', value=1e308)], "'beta' must be >= 0.001, <= 1e4"),
        ]:
            with pytest.raises(ConfigError, match=msg):
                PassiveControllerNode(context=ctx, parameter_overrides=overrides)


def _script(name):
    path = shutil.which(
        name, path=os.path.dirname(sys.executable) + os.pathsep + os.environ.get('PATH', '')
    )
    return [path] if path else [sys.executable, '-m', f'passive_compensation_ros.nodes.{name}']


def test_two_processes_over_dds():
    """The console scripts as separate processes, lockstep, 2 s of sim time: the loop closes."""
    cfg = str(ROOT / 'config' / 'fig6_lines.yaml')
    env = dict(os.environ)
    ctl = subprocess.Popen(
        _script('passive_controller') + ['--ros-args', '--params-file', cfg],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        with ros_context() as (ctx, ex, nodes):
            col = Collector(ctx, {'joint_states': JointState})
            add(ex, nodes, col)
            # Start once both the controller and our collector hear the states (discovery takes
            # seconds).
            sim = subprocess.Popen(
                _script('robot_sim')
                + [
                    '--ros-args',
                    '--params-file',
                    cfg,
                    '-p',
                    'duration:=2.0',
                    '-p',
                    'wait_for_subscribers:=2',
                ],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
            assert spin_until(ex, lambda: sim.poll() is not None, 60), 'robot_sim did not finish'
            out = sim.stdout.read()
            assert sim.returncode == 0, out
            spin_until(
                ex,
                lambda: (
                    col.msgs['joint_states'] and col.msgs['joint_states'][-1].header.stamp.sec == 2
                ),
                5,
            )
        assert 'duration 2 s reached after 2000 steps (0 timeouts, 0 refused commands)' in out, out
        # The controller got every state: 0 timeouts above. We are an observer: discovery is per
        # endpoint, so the first few states can miss us, and robot_sim's writer keeps the last 10
        # (wire.STATE_QOS: a slow listener never holds the loop back), so a test process the
        # machine starves for more than 10 lockstep steps loses the oldest (a clean-clone CI run
        # lost 3 at 0.14 s). What arrives is in order, to the last, nearly all of it (9 in 10), and
        # each carries the controller's command.
        states = col.msgs['joint_states']
        k = [round((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) * 1000) for m in states]
        in_order = all(b > a for a, b in zip(k, k[1:]))
        assert k[-1] == 2000 and in_order and len(k) > 1800, (k[0], len(k), in_order)
        assert all(
            any(e != 0.0 for e in m.effort)
            for m in states
            if m.header.stamp.nanosec or m.header.stamp.sec
        )
    finally:
        ctl.terminate()
        try:
            ctl.wait(10)
        except subprocess.TimeoutExpired:
            ctl.kill()
    assert ctl.returncode == 0, ctl.stdout.read()


@pytest.mark.parametrize(
    'text',
    [
        None,
        'passive_controller:\n  ros__parameters: [unclosed\n',
        'passive_controller:\n  ros__parameters:\n    beta: fast\n',
    ],
    ids=['missing', 'malformed', 'wrong_type'],
)
def test_console_script_with_a_bad_params_file(tmp_path, text):
    path = tmp_path / 'p.yaml'
    if text is not None:
        path.write_text(text)
    r = subprocess.run(
        _script('passive_controller') + ['--ros-args', '--params-file', str(path)],
        env=dict(os.environ),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2, r.stderr
    assert 'Traceback' not in r.stderr and '[ERROR]' in r.stderr
    assert (
        "'beta' must be of type double" if text and 'fast' in text else 'params file'
    ) in r.stderr


class WrappingSim(Node):
    """
    Leave an encoder wrap out of the energy account.

    A lockstep two-link plant whose state message for t = 0.2 s reports joint1 one turn on (an
    encoder wrap): the node must leave that interval (and the one back) out of its energy account.
    """

    def __init__(self, ctx, steps=400, wrap_at=200):
        super().__init__('wrapping_sim', context=ctx)
        from passive_compensation_ros import RK4Integrator

        self.arm = RobotModel.two_link()
        self.integ = RK4Integrator(self.arm, 1e-3)
        self.q, self.v, self.k, self.steps, self.wrap_at = (
            FIG6_Q0.copy(),
            FIG6_QDOT0.copy(),
            0,
            steps,
            wrap_at,
        )
        self.effort = [0.0, 0.0]
        self.energy = [self.arm.kinetic_energy(self.q, self.v)]
        self.pub = self.create_publisher(JointState, 'joint_states', STATE_QOS)
        self.create_subscription(
            Float64MultiArray, 'effort_controller/commands', self._on_command, STATE_QOS
        )

    def publish(self):
        q = self.q + (np.array([2 * math.pi, 0.0]) if self.k == self.wrap_at else 0.0)
        m = JointState(
            name=['joint1', 'joint2'],
            position=q.tolist(),
            velocity=self.v.tolist(),
            effort=self.effort,
        )
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(self.k * 1_000_000, 1_000_000_000)
        self.pub.publish(m)

    def _on_command(self, msg):
        if self.k >= self.steps:
            return
        tau = np.array(msg.data)
        assert np.all(np.isfinite(tau))
        self.q, self.v = self.integ.step(self.q, self.v, tau)
        self.effort = tau.tolist()
        self.k += 1
        self.energy.append(self.arm.kinetic_energy(self.q, self.v))
        self.publish()


def test_a_wrapped_state_is_left_out_of_the_account_and_said_on_the_energy_topic():
    """
    A wrapped state is left out of the account and said on the energy topic.

    Before: one state with q1 + 2 pi took the arm 0.64 -> 20 J through the realtime sim. Now the
    two intervals it spoils are reported (skipped = 1 on the energy topic) and not accounted; the
    true energy stays within the mode's usual 1e-7 (measured 2e-9 without the wrap).
    """
    with ros_context() as (ctx, ex, nodes):
        ctl = PassiveControllerNode(
            context=ctx,
            parameter_overrides=scenario_parameters(
                'fig6_lines', 'passive_controller', **{'energy_correction.period': 1e-3}
            ),
        )  # the first one too
        sim = WrappingSim(ctx)
        col = Collector(ctx, {'passive_controller/energy': Float64MultiArray})
        add(ex, nodes, ctl, sim, col)
        assert spin_until(
            ex,
            lambda: (
                sim.pub.get_subscription_count() >= 1 and ctl.cmd_pub.get_subscription_count() >= 1
            ),
            10,
        )
        sim.publish()
        assert spin_until(ex, lambda: sim.k >= sim.steps, 30)
        spin_until(ex, lambda: len(col.msgs['passive_controller/energy']) > sim.steps, 5)
    e = np.array([m.data for m in col.msgs['passive_controller/energy']])
    assert e.shape[1] == len(ENERGY_FIELDS)
    skipped = np.flatnonzero(e[:, F['skipped']])
    np.testing.assert_array_equal(e[skipped, F['t']], [0.2, 0.201])
    assert np.all(e[:, F['fallback']] == 0) and np.all(np.isfinite(e[:, F['energy_error']]))
    assert np.abs(e[:, F['energy_error']]).max() < 1e-7
    k = np.array(sim.energy)
    assert np.ptp(k) / k[0] < 1e-7


def test_the_torque_is_bounded_by_default():
    """
    The torque is bounded by default.

    Before: no bound by default, and a state with qdot = 1e5 gave a command of 9.7e8 N m (such a
    state is now refused: joint_state.MAX_SPEED; 9e3 rad/s is not). Now the
    model's bound applies unless torque_limit is set: the built-in arm's stated 50 N m (its URDF
    says the same), the smallest effort limit of another URDF.
    """
    with ros_context() as (ctx, ex, nodes):
        ctl = PassiveControllerNode(context=ctx)
        src = StatePublisher(ctx)
        add(ex, nodes, ctl, src)
        assert ctl.controller.torque_limit == 50.0
        assert spin_until(
            ex,
            lambda: (
                src.pub.get_subscription_count() > 0 and ctl.cmd_pub.get_subscription_count() > 0
            ),
            10,
        )
        src.send(['joint1', 'joint2'], list(FIG6_Q0), [5e3, -9e3])  # within MAX_SPEED
        assert spin_until(ex, lambda: len(src.commands) == 1, 5)
    assert np.all(np.isfinite(src.commands[0])) and np.abs(src.commands[0]).max() <= 50.0 + 1e-9
    assert RobotModel.from_urdf(str(ROOT / 'urdf' / 'two_link.urdf')).default_torque_limit == 50.0


def test_the_energy_topic_follows_the_node_name():
    """
    The energy topic follows the node name.

    The contract's `passive_controller/energy` is the node's ~/energy: renamed (-r __node:=arm_ctl)
    or namespaced, it moves with the node (before: always /passive_controller/energy).
    """
    with ros_context() as (ctx, ex, nodes):
        plain = PassiveControllerNode(context=ctx)
        renamed = PassiveControllerNode(
            context=ctx, cli_args=['--ros-args', '-r', '__node:=arm_ctl', '-r', '__ns:=/left']
        )
        nodes += [plain, renamed]
        assert plain.energy_pub.topic_name == '/passive_controller/energy'
        assert renamed.energy_pub.topic_name == '/left/arm_ctl/energy'


def test_the_model_can_come_from_robot_description(tmp_path):
    """
    model.robot_description_topic: the controller waits for robot_sim's latched URDF, then runs.

    While it waits it refuses parameter changes with the reason; the run answers every state, and
    the recording carries /robot_description (std_msgs/msg/String) whose URDF is the sim's model.
    """
    from passive_compensation_ros.recording import runs
    from passive_compensation_ros.studies import run_scenario

    with ros_context() as (ctx, ex, nodes):
        wait = [Parameter('model.robot_description_topic', value=True)]
        ctl = PassiveControllerNode(context=ctx, parameter_overrides=wait)
        add(ex, nodes, ctl)
        r, = ctl.set_parameters([Parameter('beta', value=2.0)])
        assert not r.successful and 'waiting for robot_description' in r.reason
    with pytest.raises(ConfigError, match='model.urdf must be empty'):
        with ros_context() as (ctx, ex, nodes):
            PassiveControllerNode(context=ctx, parameter_overrides=[
                Parameter('model.robot_description_topic', value=True),
                Parameter('model.urdf', value=str(ROOT / 'urdf' / 'two_link.urdf'))])
    m = run_scenario.run(str(ROOT / 'config' / 'fig6_lines.yaml'), str(tmp_path), duration=0.3,
                         domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False,
                         overrides={'passive_controller': {'model.robot_description_topic': True}})
    rec = runs.load(str(tmp_path / 'run.mcap'))
    assert rec.types['/robot_description'] == 'std_msgs/msg/String'
    assert len(rec.commands()) == m['samples'] == 301
    model = RobotModel.from_urdf_string(rec.messages['/robot_description'][0][1].data)
    assert model.joint_names == ['joint1', 'joint2']


def test_the_energy_message_is_built_after_the_command_for_a_listener_at_energy_rate():
    """
    Nothing is built for an energy topic nobody hears; a listener gets it at energy_rate.

    Lockstep Fig. 6, 0.2 s. Without a subscriber the energy message is never built (its cost,
    ~60 us a sample on the two-link arm, stays off the loop) and the controller's priority is
    what this process runs at; with one and energy_rate 100 Hz, one message every 10 ms of the
    stamps, each after the command that answers its state.
    """
    with ros_context() as (ctx, ex, nodes):
        sim, ctl = fig6_nodes(ctx, duration=0.2)
        built = []
        publish = ctl._publish_energy
        ctl._publish_energy = lambda stamp, r: (built.append(stamp), publish(stamp, r))
        add(ex, nodes, sim, ctl)
        assert spin_until(ex, lambda: sim.finished.done(), 30)
    assert ctl.stats['commands'] >= 200 and built == []

    with ros_context() as (ctx, ex, nodes):
        sim = RobotSim(context=ctx, parameter_overrides=scenario_parameters(
            'fig6_lines', 'robot_sim', duration=0.2, wait_for_subscribers=2))
        ctl = PassiveControllerNode(context=ctx, parameter_overrides=scenario_parameters(
            'fig6_lines', 'passive_controller', energy_rate=100.0))
        col = Collector(ctx, {'joint_states': JointState,
                              'passive_controller/energy': Float64MultiArray,
                              'effort_controller/commands': Float64MultiArray})
        add(ex, nodes, sim, ctl, col)
        assert spin_until(ex, lambda: sim.finished.done(), 30)
        spin_until(ex, lambda: len(col.msgs['passive_controller/energy']) >= 21, 5)
    t = np.array([m.data[F['t']] for m in col.msgs['passive_controller/energy']])
    assert len(t) >= 15 and np.all(np.diff(t) >= 0.01 - 1e-9), t  # 100 Hz of the stamps
    assert np.all(np.abs(t * 100 - np.round(t * 100)) < 1e-6)  # the first state of each 10 ms
    e = col.msgs['passive_controller/energy'][-1]
    assert e.data[F['thread_priority']] == 0.0  # pytest runs at normal priority


def test_one_state_stamped_far_ahead_neither_silences_nor_resets_the_controller():
    """
    A state stamped 2^31 s ahead is refused, and the real states after it are answered.

    It used to become the reference: every real state was then "older than the last one" and the
    controller stayed silent for state_timeout. A time base that really jumps (the next state
    follows the jump) is taken from its second state on.
    """
    q, v = FIG6_Q0, FIG6_QDOT0
    with ros_context() as (ctx, ex, nodes):
        ctl = PassiveControllerNode(context=ctx)
        src = StatePublisher(ctx)
        add(ex, nodes, ctl, src)
        assert spin_until(ex, lambda: src.pub.get_subscription_count() > 0
                          and ctl.cmd_pub.get_subscription_count() > 0, 10)
        names = ['joint1', 'joint2']
        for _ in range(3):
            src.send(names, list(q), list(v))
        assert spin_until(ex, lambda: len(src.commands) >= 3, 10)
        real = src.sec
        src.sec = 2**31 - 2  # one rogue state from another clock
        src.send(names, list(q), list(v))
        src.sec = real
        for _ in range(3):  # the real states go on
            src.send(names, list(q), list(v))
        assert spin_until(ex, lambda: len(src.commands) >= 6, 10)
        assert ctl.stats['refused'] == 1 and ctl.last_stamp_ns == src.sec * 10**9
        src.sec += 1000  # the time base jumps for real: the first state is refused, then followed
        src.send(names, list(q), list(v))
        src.send(names, list(q), list(v))
        assert spin_until(ex, lambda: len(src.commands) >= 7, 10)
        spin_until(ex, lambda: False, 0.2)
    assert ctl.stats['refused'] == 2 and len(src.commands) == 7
    assert ctl.last_stamp_ns == src.sec * 10**9
