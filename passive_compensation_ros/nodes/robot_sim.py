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
import math
import sys
import threading
import time

import numpy as np
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from .common import (
    answered_stamp,
    as_float64_array,
    check_no_unknown_parameters,
    COMMAND_QOS,
    ConfigError,
    declare_from_schema,
    DESCRIPTION_QOS,
    enforce_declared_ranges,
    LogSummary,
    model_from_parameters,
    ns_to_stamp,
    run,
    short as _short,
    STATE_QOS,
    value,
)
from ..params import build, schema as parameter_schema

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
        self.cmd_sub = self.create_subscription(
            Float64MultiArray, 'effort_controller/commands', self._on_command, COMMAND_QOS
        )
        self.create_subscription(Float64MultiArray, 'disturbance', self._on_disturbance, 10)
        self.msg = JointState()
        self.msg.name = list(self.model.joint_names)
        self.clock = Clock()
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

    def _stamp_ns(self, k: int) -> int:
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

    def _step(self, tau: np.ndarray, publish: bool = True) -> bool:
        """Step the plant with tau and publish the state (publish False: an overrun's step)."""
        if self.finished.done():
            return False
        self.loop.stepped()
        with self.plant_lock:  # a disturbance may come from the executor's thread
            why = self.robot.step(tau)
        if why is not None:
            self._fail(why + '; nothing more is published')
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

    def _fail(self, why: str):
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
        return out

    def _write_report(self):
        path = value(self, 'report_path')
        if path:
            with open(path, 'w') as f:
                json.dump(self.report(), f, indent=2)

    def _publish_state(self):
        ns = round(self.k * 1e9 / self.rate_hz)
        ns_to_stamp(ns, self.msg.header.stamp)
        q, qdot = self.robot.reported()
        self.msg.position = as_float64_array(q)
        self.msg.velocity = as_float64_array(qdot) if qdot is not None else array('d')
        self.msg.effort = as_float64_array(self.applied)
        if self.true_pub is not None:
            self._publish_true_state()
        if self.contact_pub is not None:
            self._publish_contact(ns)
        ns_to_stamp(ns, self.clock.clock)
        self.clock_pub.publish(self.clock)
        self.loop.publishing(self.steps_total is not None and self.k >= self.steps_total)
        self.state_pub.publish(self.msg)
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

    def _publish_true_state(self):
        true = JointState()
        true.header.stamp = self.msg.header.stamp
        true.name = self.msg.name
        true.position = as_float64_array(self.q)
        true.velocity = as_float64_array(self.qdot)
        true.effort = self.msg.effort
        self.true_pub.publish(true)


class Lockstep:
    """Publish the state at t_k, wait for the command that answers it, step (deterministic)."""

    def __init__(self, sim: RobotSim):
        self.sim = sim
        self.timeout = value(sim, 'lockstep_timeout')
        self.waiting_since = None  # wall time the pending state was published
        sim.create_timer(min(0.05, self.timeout / 4), self._watchdog)

    def needs_answer_to_start(self) -> bool:
        return False

    def reset(self) -> None:
        pass

    def block(self) -> None:
        """From now on each pending state is stepped with zero torque when it is answered."""

    def blocked_command(self, answers) -> None:
        sim = self.sim
        if self.is_answer(answers) if answers is not None else self.waiting_since is not None:
            sim._step(np.zeros(sim.n))

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def is_answer(self, answers: int) -> bool:
        """Tell whether a tagged command answers the pending state."""
        sim = self.sim
        return self.waiting_since is not None and answers == sim._stamp_ns(sim.k)

    def take(self, tau, answers) -> None:
        """Step with the answer (through the lockstep channel's delays, if any)."""
        sim = self.sim
        if self.waiting_since is None:
            sim.stats['foreign'] += 1
            sim.get_logger().warning(
                'lockstep: command without a pending state (more than one controller?); ignored',
                throttle_duration_sec=1.0,
            )
            return
        if sim.channel.active:
            sim.channel.offer(sim.k, tau)
            tau = sim.channel.take(sim.k)[0]
        sim._step(tau)

    def stepped(self) -> None:
        self.waiting_since = None

    def publishing(self, last: bool) -> None:
        if not last:  # the final state waits for nothing
            self.waiting_since = time.monotonic()

    def published(self) -> None:
        pass

    def report(self) -> dict:
        return {}

    def _watchdog(self):
        sim = self.sim
        if self.waiting_since is not None and time.monotonic() - self.waiting_since > self.timeout:
            sim.stats['timeouts'] += 1
            sim.get_logger().warning(
                f'lockstep: no command within {self.timeout:g} s at t = {sim.k * sim.dt:.3f} s; '
                'stepping with zero torque',
                throttle_duration_sec=2.0,
            )
            sim._step(np.zeros(sim.n))


#: The longest a thread waits for the GIL when another holds it [s] (sys.setswitchinterval).
GIL_SWITCH = 1e-4


class Realtime:
    """
    robot_sim's own thread steps at absolute deadlines t_0 + k h with the newest command.

    The thread sleeps to the next deadline (an absolute one: a late wake-up never shifts the ones
    after it), steps and publishes the state at once. A wake-up later than a whole period still
    steps the robot through every period it missed, holding the command (a real arm does not stop
    moving because its computer was late), then publishes the state it reached: the overrun is
    counted with its lateness. A command older than ``command_timeout`` is replaced by zero torque.
    The thread inherits the process's scheduling (thread_priority, set before rclpy started).
    """

    def __init__(self, sim: RobotSim):
        self.sim = sim
        self.command_timeout = value(sim, 'command_timeout')
        self.timeout_ns = round(self.command_timeout * 1e9)
        self.latest = None  # (torque, wall time received): set by the executor's thread
        self.previous = None  # the one before it (what a drive held until the latest came)
        self.latest_answer = -1  # the stamp the newest applied command answered [ns]
        self.latency = LatencyStats()  # how fast and how often the answers came
        self._thread = None
        self._stop = threading.Event()
        self.lateness = []  # per tick: how late the thread woke after its deadline [s]
        self.overruns = 0  # ticks later than a whole period
        self.missed = 0  # periods stepped without a state published (during overruns)

    def needs_answer_to_start(self) -> bool:
        return self.latest is None

    def block(self) -> None:
        """From now on the ticks apply zero torque."""
        self.latest = self.previous = None

    def blocked_command(self, answers) -> None:
        pass

    def reset(self) -> None:
        self.latency = LatencyStats()  # the handshake's answers do not count

    def start(self) -> None:
        # A thread woken at its deadline waits for the GIL until the running one lets it go:
        # Python asks for it after 5 ms by default, more than a period; ask after GIL_SWITCH.
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, GIL_SWITCH))
        self._thread = threading.Thread(target=self._run, name='robot_sim_loop', daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()

    def join(self, timeout: float = 2.0) -> None:
        """Stop the loop thread and wait for it (before the node is destroyed)."""
        self._stop.set()
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout)
            sys.setswitchinterval(self._switch)

    def is_answer(self, answers: int) -> bool:
        """
        Tell whether a tagged command answers a state published since the last one applied.

        An answer to a state older than command_timeout is stale whenever it arrives (a dead
        controller's last commands, delivered late, were applied for another command_timeout).
        """
        sim = self.sim
        now = sim._stamp_ns(sim.k)
        return self.latest_answer <= answers <= now and now - answers <= self.timeout_ns

    def take(self, tau, answers) -> None:
        """Keep the newest command for the next tick (before the start: the handshake's)."""
        now = time.monotonic()
        self.previous, self.latest = self.latest, (tau, now)
        if answers is not None:
            self.latest_answer = answers
        self.latency.answer(now)

    def stepped(self) -> None:
        pass

    def publishing(self, last: bool) -> None:
        pass

    def published(self) -> None:
        self.latency.published(time.monotonic())

    def report(self) -> dict:
        out = self.latency.summary(self.sim.dt)
        if self.lateness:
            late = np.array(self.lateness) * 1e3
            out.update(
                tick_late_ms_p50=float(np.median(late)),
                tick_late_ms_p99=float(np.percentile(late, 99)),
                tick_late_ms_max=float(late.max()),
                overruns=self.overruns,
                missed_periods=self.missed,
            )
        return out

    def _command(self, now: float) -> np.ndarray:
        """Return what a drive would apply at ``now``: the newest command received by then."""
        sim = self.sim
        latest = self.latest
        if latest is not None and latest[1] > now:  # came after that deadline (a missed period)
            latest = self.previous
        if latest is not None:
            age = now - latest[1]
            if age <= self.command_timeout:
                return latest[0]
            sim.stats['timeouts'] += 1
            sim.get_logger().warning(
                f'realtime: last command is {age:.3f} s old (> {self.command_timeout:g} s); '
                'applying zero torque',
                throttle_duration_sec=2.0,
            )
        return np.zeros(sim.n)

    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:  # noqa: BLE001 - a fault of ours: say it and stop, never hang
            self.sim._fail(f'internal error in the realtime loop: {type(exc).__name__}: {exc}')

    def _loop(self) -> None:
        sim, h = self.sim, self.sim.dt
        t0, k = time.monotonic(), 0  # the deadline of tick k is t0 + k h
        while not self._stop.is_set():
            k += 1
            delay = t0 + k * h - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            now = time.monotonic()
            due = int((now - t0) / h)  # the periods that have ended by now (>= k)
            self.lateness.append(now - (t0 + k * h))
            self.latency.tick(now)
            if due > k:  # woke more than a period late: the robot moved on meanwhile, under the
                self.overruns += 1  # command a drive held at each of those deadlines
                for i in range(k, due):
                    self.missed += 1
                    if not sim._step(self._command(t0 + i * h), publish=False):
                        # the run's last step was published (a failed step was not)
                        self.missed -= sim.finished.done() and not sim.failed
                        return
                k = due
            if not sim._step(self._command(now)):
                return


class LatencyStats:
    """
    How fast and how often a realtime loop's answers came (wall clock).

    Per tick: the time the last state had for its answer (from its publication to the tick: the
    period, less what the sim's own timer was late by) and whether it was answered by then.
    """

    def __init__(self):
        self.state_wall = None  # when the last state was published
        self.answered = True
        self.latencies = []  # publication -> answer [s]
        self.budgets = []  # per tick: (time the last state had for its answer [s], answered)

    def published(self, now: float) -> None:
        self.state_wall, self.answered = now, False

    def answer(self, now: float) -> None:
        if not self.answered and self.state_wall is not None:
            self.answered = True
            self.latencies.append(now - self.state_wall)

    def tick(self, now: float) -> None:
        if self.state_wall is not None:
            self.budgets.append((now - self.state_wall, self.answered))

    def summary(self, dt: float) -> dict:
        """Return the on-time fractions and latency percentiles [ms] of the run so far."""
        lat = np.array(self.latencies) * 1e3
        budget = np.array([b for b, _ in self.budgets])
        ok = np.array([a for _, a in self.budgets], dtype=bool)
        full = budget >= 0.75 * dt  # states the sim published on time (its own step ~0.15 ms)
        out = {
            'on_time_fraction': float(ok.mean()),
            'answered': len(lat),
            'budget_ms_p1': float(np.percentile(budget, 1)) * 1e3,
            'full_period_fraction': float(full.mean()),
            'on_time_fraction_full_period': float(ok[full].mean()) if full.any() else math.nan,
        }
        if lat.size:
            out.update(
                latency_ms_p50=float(np.median(lat)),
                latency_ms_p99=float(np.percentile(lat, 99)),
                latency_ms_max=float(lat.max()),
            )
        return out


def _plant_name(integrator) -> str:
    friction = getattr(integrator, 'friction', None)
    err = getattr(integrator, 'mass_matrix_error', None)
    name = 'RK4' if err is None else f'MuJoCo (its M(q) off the model by {err:.1e}, relative)'
    return name + (' with joint friction' if friction is not None else '')


def main(args=None):
    raise SystemExit(run(RobotSim, args, schema='robot_sim', doc=__doc__))


if __name__ == '__main__':
    main()
