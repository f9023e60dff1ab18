"""
What every effort controller node here shares: joint_states in, one command per state out.

The shell of passive_controller, pvfc_controller and passive_ds_controller: the command order
(``joints``), the JointState reader and its refusals, the stamp order, the silence watch, the
command message that names the state it answers, and an energy message whose layout label lists its
fields. A subclass supplies ``self.sampled`` (a sampled law: ``command(t, q, qdot, applied)``,
``law``, ``limit_hold(q)``), ``ENERGY_FIELDS`` and ``ENERGY_VALUES`` (control.energy_record), or
its own ``_command`` and ``_publish_energy``.
"""

from __future__ import annotations

from array import array
import math
import time

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from .parameters import (
    check_declared_ranges,
    check_no_unknown_parameters,
    ConfigError,
    declare_from_schema,
    model_from_parameters,
    MODEL_PARAMETERS,
    value,
)
from .runtime import LogSummary, short as _short
from .wire import (
    bytes_decoder,
    command_label,
    COMMAND_QOS,
    DESCRIPTION_QOS,
    stamp_to_ns,
    STATE_QOS,
)
from ..control.joint_state import JointStateReader
from ..floats import all_finite
from ..params import build
from ..recording import cdr


#: A state stamped more than this ahead of the last one, while the states keep coming, is not the
#: next state [ns]: no loop's time moves a minute between two of its states.
FUTURE_JUMP_NS = 60_000_000_000
#: While nobody listens to the energy topic, its subscribers are counted at a sample at most this
#: often [s] (~2 us a count): one that matches misses at most a millisecond's messages (a fast
#: lockstep's few; at 1 kHz in real time, none).
LISTENERS_EVERY = 1e-3


class EffortControllerNode(Node):
    """Joint states in, effort commands out; the law is the subclass's ``_command``."""

    ENERGY_FIELDS: tuple = ()
    #: f(t_ns, e, beta0, ctrl, out, mode, q, qdot, distance, priority) -> the energy message's data
    ENERGY_VALUES = None

    def __init__(self, name: str, **kwargs):
        """
        Declare the node's parameters from its schema, check them, build its model, set up.

        With ``model.robot_description_topic`` the model comes from the first robot_description
        message (transient local, as ros2_control controllers take it); until then the node
        commands nothing and refuses parameter changes.
        """
        super().__init__(name, **kwargs)
        declare_from_schema(self, name)
        check_no_unknown_parameters(self)
        check_declared_ranges(self)
        # The publishers at once (a recorder can match them while the model is awaited).
        self.cmd_pub = self.create_publisher(
            Float64MultiArray, 'effort_controller/commands', COMMAND_QOS
        )
        self.energy_pub = self.create_publisher(Float64MultiArray, '~/energy', 10)  # <node>/energy
        self.model = None
        if not value(self, 'model.robot_description_topic'):
            self.model = model_from_parameters(self)
            self._setup()
            return
        given = [n for n in ('model.urdf', 'model.robot_description') if value(self, n)]
        if given:
            raise ConfigError(
                f'model.robot_description_topic takes the model from the topic: {given[0]} must '
                'be empty'
            )
        self.add_on_set_parameters_callback(self._refuse_while_waiting)
        self._description_sub = self.create_subscription(
            String, 'robot_description', self._on_description, DESCRIPTION_QOS
        )
        self.get_logger().info('waiting for the model on robot_description')

    def _setup(self) -> None:
        """Build the law from the parameters and start the topics (the model is known)."""
        raise NotImplementedError

    def _refuse_while_waiting(self, params) -> SetParametersResult:
        return SetParametersResult(
            successful=False, reason='no model yet: waiting for robot_description'
        )

    def _on_description(self, msg) -> None:
        if self.model is not None:
            self.get_logger().warning(
                'a new robot_description is ignored: restart the controller to change its model',
                throttle_duration_sec=10.0,
            )
            return
        p = {name: value(self, name) for name in MODEL_PARAMETERS}
        p['model.robot_description'] = msg.data
        try:
            self.model = build.model(p)
            self.remove_on_set_parameters_callback(self._refuse_while_waiting)
            self._setup()
        except (ValueError, ConfigError) as exc:
            self.model = None
            self.get_logger().error(f'robot_description refused: {exc}; still waiting')

    def _start_io(self):
        """Create the topics, the reader and the watch (after the model and parameters)."""
        self._command_order()
        self.state_timeout = value(self, 'state_timeout')
        self.publish_energy = value(self, 'publish_energy')
        rate = value(self, 'energy_rate')
        self.energy_period_ns = int(1e9 / rate) if rate > 0 else 0
        self._energy_next_ns = None
        self._energy_listeners = 0  # counted while 0 (LISTENERS_EVERY), by the watch timer after
        self._listeners_asked = -math.inf  # when [monotonic s] they were last counted at a sample
        self._messages()
        self._decode_state = bytes_decoder(JointState, 'sensor_msgs/msg/JointState')
        self.create_subscription(JointState, 'joint_states', self._on_state_bytes, STATE_QOS,
                                 raw=True)
        self.reader = JointStateReader(self.model, value(self, 'joint_limit_tolerance'))
        self.last_stamp_ns = None
        self.last_state_wall = None
        self._ahead_ns = None  # a stamp far ahead of the last: a new time base if the next follows
        self.silent = False
        self._outside = False  # the last state was beyond the joint limits (held: _hold_outside)
        self.stats = {'commands': 0, 'refused': 0, 'internal': 0, 'outside': 0}
        self.log = LogSummary(self.get_logger())  # refusals cost microseconds (a flood of them)
        self.create_timer(self.state_timeout / 2, self._watch_state)

    def _command_order(self):
        """Read the ``joints`` order of the commands and map it to the model's joints."""
        self.joints = value(self, 'joints') or list(self.model.joint_names)
        unknown = [j for j in self.joints if j not in self.model.joint_names]
        if unknown or sorted(self.joints) != sorted(self.model.joint_names):
            raise ConfigError(
                f"parameter 'joints' {self.joints} must be a permutation of the model's joints "
                f'{self.model.joint_names}'
            )
        self.cmd_index = np.array([self.model.joint_names.index(j) for j in self.joints])
        self.cmd_identity = bool(np.all(self.cmd_index == np.arange(self.model.n)))

    def _messages(self):
        """Build the energy message once (it is refilled every sample); the command's label."""
        self.cmd_label = command_label(self.joints)
        self.energy = Float64MultiArray()
        k = len(self.ENERGY_FIELDS)
        self.energy.layout.dim = [
            MultiArrayDimension(label=','.join(self.ENERGY_FIELDS), size=k, stride=k)
        ]

    def _refuse(self, problem: str):
        self.stats['refused'] += 1
        self.log('error', 'refused',
                 f'refused joint_states: {_short(problem)}; no command published')

    def _internal(self, problem: str):
        self.stats['internal'] += 1
        self.log('error', 'internal',
                 f"internal error, not the input's: {problem}; no command published")

    def _hold_outside(self, r):
        """
        Return the command for a state beyond the joint limits: the law's hold.

        Gravity compensation, and the barrier's push back inside where limits.margin raises one
        (sampled.limit_hold): passive, so the arm at a stop is neither pushed further in nor
        dropped, and a person can move it back. The law takes over at the first state inside
        again, its energy account starting anew from there: the interval back is not the law's.
        """
        self.stats['outside'] += 1
        self._outside = True
        self.log('warning', 'outside', f'joint_states {r.outside}: commanding gravity '
                 'compensation (and the barrier, if any) only, no field, no steering, until the '
                 'arm is back inside')
        return self.sampled.limit_hold(r.q)

    def _on_state_bytes(self, data: bytes):
        """Read a JointState from its CDR bytes; bytes no decoder takes: refused."""
        # A loop's states: laid out as the last one, read in one pass with no message object.
        known = self._state_numbers(data)
        if known is not None and (r := self.reader.read_known(*known[1:])) is not None:
            return self._on_reading(known[0], r)
        try:  # anything else: the message, and read() to say what is wrong with it
            msg = self._decode_state(data)
        except ValueError as exc:
            return self._refuse(str(exc))
        return self._on_state(msg)

    def _state_numbers(self, data):
        """(stamp [ns], names, position, velocity, effort) of a state laid out as the last."""
        return self._decode_state.numbers(data)

    def _on_state(self, msg: JointState):
        r = self.reader.read(msg.name, msg.position, msg.velocity, msg.effort)
        if isinstance(r, str):
            return self._refuse(r)
        return self._on_reading(stamp_to_ns(msg.header.stamp), r)

    def _on_reading(self, stamp: int, r):
        """Check the stamp of a reading, command it, publish, then the rest after the command."""
        now = time.monotonic()
        why = self._stamp_problem(stamp, now)
        if why is not None:
            return self._refuse(why)
        self.last_stamp_ns = stamp
        self.last_state_wall = now
        if self.silent:
            self.silent = False
            self.get_logger().info('joint_states resumed: commanding again')
        if r.effort_problem:
            self.log('warning', 'effort', r.effort_problem)
        if r.outside is None and self._outside:
            self._outside = False
            self.get_logger().info('joint_states back inside the joint limits: the law again')
        tau = self._command(stamp, r) if r.outside is None else self._hold_outside(r)
        if tau is None:
            return None
        values = (tau if self.cmd_identity else tau[self.cmd_index]).tolist()
        if not all_finite(values):  # the laws check this; a last guard on the topic
            return self._internal(f'non-finite command {values}')
        # CDR bytes (recording/cdr.py; the same message as rclpy's): the label names the state
        # it answers, which robot_sim checks
        self.cmd_pub.publish(cdr.encode_float64_multi_array(self.cmd_label + str(stamp), values))
        self.stats['commands'] += 1
        if r.outside is not None:  # the hold: the law did not run, it has nothing to report
            return None
        # Everything else after the command is out: it never delays one. (The energy message
        # last: a recording whose energy is complete has everything else too.)
        self._after_command(stamp, r)
        if self._energy_due(stamp, now):
            self._publish_energy(stamp, r)
        return None

    def _energy_due(self, stamp_ns: int, now: float) -> bool:
        """Tell whether an energy message is due: someone listens, and energy_rate allows it."""
        if not self.publish_energy:
            return False
        if not self._energy_listeners:
            if now - self._listeners_asked < LISTENERS_EVERY:
                return False
            self._listeners_asked = now
            self._energy_listeners = self.energy_pub.get_subscription_count()  # ~2 us
            if not self._energy_listeners:
                return False
        if self.energy_period_ns:
            if self._energy_next_ns is not None and stamp_ns < self._energy_next_ns:
                return False
            self._energy_next_ns = stamp_ns + self.energy_period_ns
        return True

    def _after_command(self, stamp_ns: int, reading) -> None:
        """Work a subclass does after the command is published (markers, diagnostics)."""

    def _stamp_problem(self, stamp: int, now: float) -> str | None:
        """
        Say why a stamp cannot be the next state's while the states keep coming, or None.

        Older than the last one: out of order. More than FUTURE_JUMP ahead of it: a state from
        another clock (one stamped 2^31 s ahead used to become the reference and silence the
        controller for state_timeout). A real jump of the time base is taken at the second state
        that follows it.
        """
        last = self.last_stamp_ns
        if last is None or now - self.last_state_wall >= self.state_timeout:
            return None  # the first state, or after a silence: any time base
        if stamp < last:
            return f'stamp {stamp * 1e-9:.6f} s is older than the last one ({last * 1e-9:.6f} s)'
        if stamp - last > FUTURE_JUMP_NS:
            ahead, self._ahead_ns = self._ahead_ns, stamp
            if ahead is not None and 0 <= stamp - ahead <= FUTURE_JUMP_NS:
                self._ahead_ns = None
                self.get_logger().warning(
                    f"the states' time base jumped by {(stamp - last) * 1e-9:.6g} s: following it"
                )
                return None
            return (
                f'stamp {stamp * 1e-9:.6f} s is {(stamp - last) * 1e-9:.6g} s ahead of the last '
                f'one ({last * 1e-9:.6f} s, {now - self.last_state_wall:.3g} s ago): not the next '
                'state (taken as a new time base only if the next state follows it)'
            )
        return None

    def _command(self, stamp_ns: int, reading) -> np.ndarray | None:
        """Return the torque for a checked reading (model order), or None after a refusal."""
        try:
            self._out = self.sampled.command(stamp_ns * 1e-9, reading.q, reading.qdot,
                                             reading.effort)
        except ValueError as exc:
            return self._refuse(str(exc))
        except FloatingPointError as exc:
            return self._internal(str(exc))
        return self._out.tau

    def _publish_energy(self, stamp_ns: int, reading) -> None:
        s = self.sampled
        self.energy.data = array('d', self.ENERGY_VALUES(
            stamp_ns, None, None, s.law, self._out, s, reading.q, reading.qdot, None, None))
        self.energy_pub.publish(self.energy)

    def _watch_state(self):
        if self.publish_energy:
            self._energy_listeners = self.energy_pub.get_subscription_count()
        if (
            not self.silent
            and self.last_state_wall is not None
            and time.monotonic() - self.last_state_wall > self.state_timeout
        ):
            self.silent = True
            self.get_logger().warning(
                f'no joint_states for {self.state_timeout:g} s: not commanding until they resume'
            )
