"""
robot_sim: the simulated arm (eqs. 8-9) as a ROS node.

Integrates M(q) qddot + C(q, qdot) qdot = tau_cmd + tau_e (eqs. 8-9)
with the core's RK4, holding each command over one step (zero-order hold), and publishes
sensor_msgs/JointState and /clock.

Modes
  lockstep  publish the state at t_k, wait for the command that answers it, step. Deterministic
            and as fast as the loop allows. No answer within ``lockstep_timeout`` (wall) -> zero
            torque, warn.
  realtime  the node's own thread steps at absolute deadlines at ``rate_hz`` with the latest
            command, and publishes at once; a late tick still steps the robot through every
            period it missed. A command older than ``command_timeout`` is replaced by zero torque.
Both start at t = 0 once ``wait_for_subscribers`` subscribers hear joint_states and a command
publisher is matched; realtime also offers the initial state until a command answers it.
"""

from __future__ import annotations

from array import array
from collections import deque
import json
import threading

import numpy as np
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from .parameters import (
    check_no_unknown_parameters,
    ConfigError,
    declare_from_schema,
    enforce_declared_ranges,
    model_from_parameters,
    value,
)
from .runtime import LogSummary, run, short as _short
from .sim_loops import Lockstep, Realtime
from .wire import (
    answered_stamp,
    bytes_decoder,
    COMMAND_QOS,
    DESCRIPTION_QOS,
    STATE_QOS,
)
from ..params import build, schema as parameter_schema
from ..recording import cdr

#: The states whose answers are remembered: a second answer to one of them is a second commander.
ANSWERS_KEPT = 256
#: robot_sim/contact (environment.* only), one per state: layout.dim[0].label lists them.
CONTACT_FIELDS = (
    't',  # the state's stamp [s]
    'fx', 'fy', 'fz',  # the contacts' total force on the tip sphere [N, base frame]
    'contacts',  # contact points at this state
    'contact_work',  # the work the contacts did on the arm so far [J] (their power, integrated)
    'disturbance_work',  # the work of the disturbance torques so far [J] (exact: tau_e . dq)
    'actuator_work',  # the work of the applied commands so far [J] (exact: tau . dq)
    'energy',  # the arm's energy, U_k + V (gravity), in the plant's model [J]
)


class RobotSim(Node):

    def __init__(self, **kwargs):
        super().__init__('robot_sim', **kwargs)
        declare_from_schema(self, 'robot_sim')
        check_no_unknown_parameters(self)
        enforce_declared_ranges(self)
        self.model = model_from_parameters(self)
        self.n = self.model.n
        self.rate_hz = value(self, 'rate_hz')
        self.dt = 1.0 / self.rate_hz
        self.mode = value(self, 'mode')
        self.duration = value(self, 'duration')
        self.steps_total = int(round(self.duration * self.rate_hz)) if self.duration > 0 else None
        self.robot, self.channel = self._plant_from_parameters()
        self._init_loop_state()
        self.state_pub = self.create_publisher(JointState, 'joint_states', STATE_QOS)
        self._publish_description()
        # With sensing on, the plant's own state beside what it reports (robot_sim/true_state).
        self.true_pub = (
            self.create_publisher(JointState, '~/true_state', STATE_QOS)
            if self.robot.sensor is not None and self.robot.sensor.on
            else None
        )
        self.clock_pub = self.create_publisher(Clock, '/clock', 10)
        # With boxes to touch (environment.*): the contact and the energy account of the arm.
        self.contact_pub, self.contact = None, None
        if getattr(self.robot.integrator, 'environment', None) is not None:
            self.contact_pub = self.create_publisher(Float64MultiArray, '~/contact', 10)
            self.contact = Float64MultiArray()
            dim = MultiArrayDimension(label=','.join(CONTACT_FIELDS), size=len(CONTACT_FIELDS),
                                      stride=len(CONTACT_FIELDS))
            self.contact.layout.dim = [dim]
        self._decode_command = bytes_decoder(Float64MultiArray, 'std_msgs/msg/Float64MultiArray')
        self.cmd_sub = self.create_subscription(
            Float64MultiArray, 'effort_controller/commands', self._on_command_bytes, COMMAND_QOS,
            raw=True,
        )
        self.create_subscription(Float64MultiArray, 'disturbance', self._on_disturbance, 10)
        self._state_encoder = cdr.JointStateEncoder(self.model.joint_names)
        self.loop = (Lockstep if self.mode == 'lockstep' else Realtime)(self)
        self._start_timer = self.create_timer(0.01, self._try_start)
        self.create_timer(0.5, self._watch_commanders)
        self.get_logger().info(self._describe())

    def _init_loop_state(self):
        self.finished = Future()
        self.started = False  # the loop runs (a second start would run a second loop)
        self.plant_lock = threading.Lock()
        self.log = LogSummary(self.get_logger())  # a flood of refusals costs microseconds
        self.stats = {
            'steps': 0,
            'timeouts': 0,
            'rejected': 0,
            'disturbances_refused': 0,
            'foreign': 0,
            'commanders': 0,
            'blocked': 0,
        }
        # Commands must carry the stamp of the state they answer (commands_labelled): a rogue
        # publisher without the label then never reaches the arm, whoever comes first.
        self.tagged = value(self, 'commands_labelled')
        self.blocked = None  # why commands are no longer applied (two answers to one state)
        self._answered, self._answered_order = set(), deque(maxlen=ANSWERS_KEPT)
        self._commanders = []
        self.failed = None  # why the sim stopped before its duration (its own state went bad)

    def _describe(self) -> str:
        ch = self.channel
        return (
            f'{self.model.describe()}; {self.mode} at {self.rate_hz:g} Hz'
            + (f' for {self.duration:g} s' if self.steps_total else '')
            + f'; plant {_plant_name(self.robot.integrator)}'
            + f'; {len(self.robot.pulses)} scripted pulse(s)'
            + (
                f'; commands {ch.delay} sample(s) late, held with probability '
                f'{ch.late_probability:g} for up to {ch.late_burst} tick(s)'
                if ch.active
                else ''
            )
        )

    # The plant's state lives in the SimulatedRobot; these read it (tests and reports use them).
    k = property(lambda self: self.robot.k)
    q = property(lambda self: self.robot.q)
    qdot = property(lambda self: self.robot.qdot)
    applied = property(lambda self: self.robot.applied)

    # ------------------------------------------------------------------ parameters
    def _plant_from_parameters(self):
        names = parameter_schema.node_schema('robot_sim')
        p = {name: value(self, name) for name in names}
        try:
            robot = build.simulated_robot(p, self.model)
            channel = build.channel(p, self.n)
        except ValueError as exc:
            text = str(exc)
            raise ConfigError(text if text.startswith('disturbance') else f'parameter {exc}')
        if channel.active and self.mode != 'lockstep':
            raise ConfigError(
                "parameters command_delay and late_probability reproduce a realtime loop's timing "
                "in lockstep; in realtime the machine's own timing applies (set them to 0)"
            )
        return robot, channel

    # ------------------------------------------------------------------ inputs
    def _on_command_bytes(self, data: bytes):
        """Decode a command from its CDR bytes and take it; bytes no decoder takes: refused."""
        try:
            msg = self._decode_command(data)
        except ValueError as exc:
            self.stats['rejected'] += 1
            self.log('error', 'refused', f'refused: {_short(str(exc))}; ignored')
            return
        self._on_command(msg)

    def _on_command(self, msg: Float64MultiArray):
        if self.finished.done():
            return  # the answer to the final state, or the run has stopped
        answers = answered_stamp(msg)
        if self.blocked is not None:
            self.stats['blocked'] += 1
            self.loop.blocked_command(answers)
            return
        if self.tagged and answers and answers in self._answered:  # t = 0: the handshake's
            return self._block(answers)
        if not self._from_the_commander(answers):
            self.stats['foreign'] += 1
            self.log('warning', 'foreign', 'command ignored: it answers no state this sim '
                     'published (another commander on the topic?)')
            return
        tau, problem = self.robot.check_command(msg.data)
        if problem is not None:
            # Refused, and it costs the loop nothing: no step, the last good command stays (a
            # rogue's malformed message used to be applied as a zero-torque step).
            self.stats['rejected'] += 1
            self.log('error', 'refused', f'refused: {_short(problem)}; ignored')
            return
        if answers is not None:
            self._remember_answer(answers)
        self.loop.take(tau, answers)

    def _remember_answer(self, answers: int) -> None:
        """Keep the stamps of the last ANSWERS_KEPT states answered (a second answer: a fault)."""
        kept = self._answered_order
        if len(kept) == kept.maxlen:
            self._answered.discard(kept[0])
        kept.append(answers)
        self._answered.add(answers)

    def _block(self, answers: int) -> None:
        """
        Two answers to one state: two commanders copy the protocol. Stop applying commands.

        rclpy gives a subscriber no publisher identity per message, so which of them is the
        controller cannot be told: from now on the arm gets zero torque (it moves freely, passive)
        and the run goes on; the report says why (``blocked``).
        """
        self.blocked = (
            f'two commands answered the state of t = {answers * 1e-9:.6f} s: another commander '
            'copies the answers label, and the sim cannot tell which is the controller; no more '
            'commands are applied (zero torque). Run one controller per sim, or secure the graph '
            '(SROS2)'
        )
        self.stats['blocked'] += 1
        self.loop.block()
        self.get_logger().error(self.blocked)

    def _from_the_commander(self, answers) -> bool:
        """
        Tell whether this command is an answer of the loop's controller.

        With commands_labelled (the default) only commands that carry the stamp of the state they
        answer count (passive_controller's do): in lockstep to the pending state, in realtime to a
        state published since the last one applied. rclpy gives a subscriber no publisher
        identity per message, so the stamp is what tells a rogue apart.
        """
        if not self.tagged:  # a commander that does not say (any ros2_control one): all count
            return True
        if answers is None:
            return False
        return self.loop.is_answer(answers)

    def stamp_ns(self, k: int) -> int:
        return round(k * 1e9 / self.rate_hz)

    def _watch_commanders(self):
        """Report more than one publisher on the command topic, by node and GID (once a change)."""
        infos = self.cmd_sub.get_publisher_count() > 1 and self.get_publishers_info_by_topic(
            self.cmd_sub.topic_name
        )
        pubs = sorted(
            {
                f'{i.node_namespace.rstrip("/")}/{i.node_name} ({i.endpoint_gid})'
                for i in infos or ()
            }
        )
        self.stats['commanders'] = max(
            self.stats['commanders'], len(pubs) or self.cmd_sub.get_publisher_count()
        )
        if pubs != self._commanders:
            self._commanders = pubs
            if len(pubs) > 1:
                how = (
                    'only answers to its own states are applied'
                    if self.tagged
                    else 'their commands cannot be told apart: run one controller per sim'
                )
                self.get_logger().warning(
                    f'{len(pubs)} publishers on {self.cmd_sub.topic_name}: '
                    f'{", ".join(pubs)}; {how}'
                )

    def _on_disturbance(self, msg: Float64MultiArray):
        if not value(self, 'disturbance_topic.enabled'):
            self.log('warning', 'disturbance',
                     "'disturbance' message ignored: disturbance_topic.enabled is false")
            return
        steps = max(1, int(round(value(self, 'disturbance_topic.hold') * self.rate_hz)))
        with self.plant_lock:
            why = self.robot.push(list(msg.data), steps)
        if why is not None:
            self.stats['disturbances_refused'] += 1
            self.log('error', 'disturbance_refused', f'refused: {_short(why)}')

    # ------------------------------------------------------------------ the loop
    def _try_start(self):
        """
        Start once the controller is matched both ways.

        It hears the state and we hear it, so no step runs before the loop can close: t = 0 is the
        first state the controller can answer.
        """
        if self.started:  # a timer event queued before the cancel: the loop runs already
            return
        wanted = value(self, 'wait_for_subscribers')
        if (
            self.state_pub.get_subscription_count() >= wanted
            and self.clock_pub.get_subscription_count()
            >= value(self, 'wait_for_clock_subscribers')
            and (wanted == 0 or self.cmd_sub.get_publisher_count() >= 1)
        ):
            if wanted and self.loop.needs_answer_to_start():
                # Matched on our side is not matched on the controller's (discovery is per endpoint
                # and asymmetric): offer the initial state until a command answers it, then start
                # the clock.
                self._publish_state()
                return
            self._start_timer.cancel()
            why = (
                'wait_for_subscribers = 0'
                if not wanted
                else ('controller answered' if self.mode == 'realtime' else 'controller matched')
            )
            self.get_logger().info(f'{why}: starting {self.mode}')
            self.started = True
            self.loop.reset()
            self._publish_state()  # t = 0, before the loop's first tick can come
            self.loop.start()

    def step(self, tau: np.ndarray, publish: bool = True) -> bool:
        """Step the plant with tau and publish the state (publish False: an overrun's step)."""
        if self.finished.done():
            return False
        self.loop.stepped()
        with self.plant_lock:  # a disturbance may come from the executor's thread
            why = self.robot.step(tau)
        if why is not None:
            self.fail(why + '; nothing more is published')
            return False
        self.stats['steps'] += 1
        done = self.steps_total is not None and self.k >= self.steps_total
        if publish or done:
            self._publish_state()
        if done:
            self.get_logger().info(
                f'duration {self.duration:g} s reached after {self.k} steps '
                f'({self.stats["timeouts"]} timeouts, {self.stats["rejected"]} refused commands'
                + (
                    f', {self.channel.stats["held"]} held by command_delay/late_probability'
                    if self.channel.active
                    else ''
                )
                + ')'
            )
            self.finished.set_result(True)
            self.loop.stop()
            self._watch_commanders()
            self._write_report()
            return False
        return True

    def close(self) -> None:
        """Stop the realtime loop's thread before the node goes (run() and tests call it)."""
        join = getattr(self.loop, 'join', None)
        if join is not None:
            join()

    def fail(self, why: str):
        """Stop stepping for good, say why once, and finish (the console script then exits 1)."""
        self.failed = why
        self.get_logger().error(f'stopped: {why}')
        self.loop.stop()
        self.finished.set_result(False)
        self._write_report()

    def report(self) -> dict:
        out = dict(self.stats, mode=self.mode, rate_hz=self.rate_hz)
        if self.failed:
            out['failed'] = self.failed
        if self.blocked:
            out['blocked_why'] = self.blocked
        if self.channel.active:
            out.update(
                held=self.channel.stats['held'], overwritten=self.channel.stats['overwritten']
            )
        if self.stats['steps']:
            out.update(self.loop.report())
        out['disturbance_work_j'] = self.robot.work_disturbance  # exact: tau_e . dq of each step
        stops = getattr(self.robot.integrator, 'stops', None)
        if stops is not None:  # our RK4 plant's joint stops (plant.joint_limits)
            out.update(stop_work_j=stops.work, stop_depth_max=stops.deepest)
        return out

    def _write_report(self):
        path = value(self, 'report_path')
        if path:
            with open(path, 'w') as f:
                json.dump(self.report(), f, indent=2)

    def _publish_state(self):
        ns = round(self.k * 1e9 / self.rate_hz)
        q, qdot = self.robot.reported()
        position, effort = q.tolist(), self.applied.tolist()
        velocity = qdot.tolist() if qdot is not None else []
        # CDR bytes from a template (recording/cdr.py): ~3 us against rclpy's ~9 us for the
        # message object; the same message on the wire (test_cdr)
        state = self._state_encoder.encode(ns, position, velocity, effort)
        if self.true_pub is not None:
            self._publish_true_state(ns, effort)
        if self.contact_pub is not None:
            self._publish_contact(ns)
        self.clock_pub.publish(cdr.encode_clock(ns))
        self.loop.publishing(self.steps_total is not None and self.k >= self.steps_total)
        self.state_pub.publish(state)
        self.loop.published()

    def _publish_description(self):
        """Publish the model's URDF (locked joints fixed) on robot_description, latched."""
        self.description_pub = self.create_publisher(String, 'robot_description', DESCRIPTION_QOS)
        try:
            text = self.model.urdf()
        except ValueError as exc:  # a model built in code without a URDF
            self.get_logger().warning(f'no robot_description published: {exc}')
            return
        self.description_pub.publish(String(data=text))

    def _publish_contact(self, ns: int) -> None:
        r, plant = self.robot, self.robot.integrator
        energy = self.model.kinetic_energy(r.q, r.qdot) + self.model.gravity_potential(r.q)
        self.contact.data = array('d', [ns * 1e-9, *plant.contact_force.tolist(),
                                        float(plant.contacts), plant.contact_work,
                                        r.work_disturbance, r.work_actuator, energy])
        self.contact_pub.publish(self.contact)

    def _publish_true_state(self, ns: int, effort: list):
        self.true_pub.publish(self._state_encoder.encode(ns, self.q.tolist(), self.qdot.tolist(),
                                                         effort))


def _plant_name(integrator) -> str:
    friction = getattr(integrator, 'friction', None)
    err = getattr(integrator, 'mass_matrix_error', None)
    name = 'RK4' if err is None else f'MuJoCo (its M(q) off the model by {err:.1e}, relative)'
    return name + (' with joint friction' if friction is not None else '')


def main(args=None):
    raise SystemExit(run(RobotSim, args, schema='robot_sim', doc=__doc__))


if __name__ == '__main__':
    main()
