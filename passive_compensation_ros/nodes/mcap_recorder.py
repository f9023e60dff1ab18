"""
mcap_recorder: records topics to a rosbag2-compatible MCAP file (see ..recording).

Topics are found on the graph (any type whose .msg ships with ROS), subscribed raw (CDR bytes as
sent, nothing decoded) with a QoS adapted to the publishers' offers, as ``ros2 bag record`` does.
log_time (= publish_time) is the node's clock: with ``use_sim_time: true`` the sim time of /clock,
so that ``ros2 bag play`` replays a lockstep run at its real-time rate. The parameters of the nodes
named in ``record_parameters_of`` go into MCAP metadata records ``parameters/<node>`` (values as
YAML).
"""

from __future__ import annotations

import importlib
import os
import re
import time
import xml.etree.ElementTree as ET

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
import yaml

from .parameters import check_no_unknown_parameters, ConfigError, declare_from_schema, value
from .runtime import run
from .wire import bytes_decoder
from ..model.resources import msg_share_directories
from ..recording.mcap import BagWriter, Recording
from ..recording.tf import TF_TYPE, TfFrames

#: The QoS /tf and /tf_static are recorded as offered with (tf2_ros's publishers').
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
TF_STATIC_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: joint_states kept for /tf until robot_description arrives (then written, in order).
TF_PENDING = 10_000

_MSG_TYPE = re.compile(r'^([a-z][a-z0-9_]*)/msg/([A-Z][A-Za-z0-9]*)$')


def message_class(type_name: str):
    """
    Return the Python class of an installed ROS message type 'pkg/msg/Type' (LookupError if none).

    A recording's schema name decides nothing about what code runs: the name must be of ROS's form,
    and ``pkg`` an installed interface package (its share/pkg/msg/Type.msg exists where rosidl put
    it: AMENT_PREFIX_PATH or this interpreter's prefix) before ``pkg.msg`` is imported.
    """
    m = _MSG_TYPE.match(type_name or '')
    if m is None:
        raise LookupError(f"'{type_name}' is not a ROS message type name (pkg/msg/Type)")
    pkg, name = m.groups()
    if not any(
        os.path.isfile(os.path.join(share, pkg, 'msg', f'{name}.msg'))
        for share in msg_share_directories()
    ):
        raise LookupError(f'{type_name} is not an installed message type')
    try:
        cls = getattr(importlib.import_module(f'{pkg}.msg'), name, None)
    except ImportError as exc:
        raise LookupError(f'{type_name}: its Python module does not import ({exc})') from None
    if not (isinstance(cls, type) and hasattr(cls, 'get_fields_and_field_types')):
        raise LookupError(f'{type_name} is not a generated message class')
    return cls


def default_path(directory: str = 'runs') -> str:
    """runs/recording-YYYYmmdd-HHMMSS.mcap, with -2, -3, ... if that exists already."""
    stem = os.path.join(directory, time.strftime('recording-%Y%m%d-%H%M%S'))
    path, i = f'{stem}.mcap', 2
    while os.path.exists(path):
        path, i = f'{stem}-{i}.mcap', i + 1
    return path


class McapRecorder(Node):

    def __init__(self, **kwargs):
        super().__init__('mcap_recorder', **kwargs)
        declare_from_schema(self, 'mcap_recorder')
        check_no_unknown_parameters(self)
        path = value(self, 'path') or default_path()
        try:
            self.bag = BagWriter(
                path, chunk_size=value(self, 'chunk_size'), compression=value(self, 'compression')
            )
        except (OSError, ValueError) as exc:
            raise ConfigError(str(exc)) from None
        self.failed = None  # why writing stopped (a full disk), else None
        self.readable = None  # then: the messages a reader gets (those of the completed chunks)
        self.wanted = {self.resolve_topic_name(t): t for t in value(self, 'topics')}
        self.subscribed = {}
        self.problems = {}  # topic -> why it cannot be recorded
        self.param_clients = {
            n: AsyncParameterClient(self, n) for n in value(self, 'record_parameters_of')
        }
        self.param_pending = {}
        self.parameters_recorded = set()
        # /tf from joint_states and robot_description (no tf2_msgs wheel: written, not published)
        self.record_tf = value(self, 'record_tf')
        self.tf = None
        self._tf_channel = None
        self._tf_pending = []  # joint_states heard before robot_description (bounded)
        self._decode_state = bytes_decoder(JointState, 'sensor_msgs/msg/JointState')
        self._discover()
        # Discovery runs on the steady clock: on sim time it would wait for the /clock it is to
        # find.
        self.create_timer(0.1, self._discover, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'recording {sorted(self.wanted)} to {self.bag.path}')

    # ------------------------------------------------------------------ topics
    def _discover(self):
        if self.failed or self.bag.closed:
            return
        types = dict(self.get_topic_names_and_types())
        for topic in self.wanted:
            if topic in self.subscribed or topic not in types:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                # only subscribers so far (e.g. our own /clock clock): wait for a publisher
                continue
            type_name = types[topic][0]
            try:
                cls = message_class(type_name)
                offered = [i.qos_profile for i in infos]
                type_hash = (
                    str(infos[0].topic_type_hash)
                    if infos and hasattr(infos[0], 'topic_type_hash')
                    else ''
                )
                cid = self.bag.channel(topic, type_name, offered, type_hash)
            except OSError as exc:
                if isinstance(exc, FileNotFoundError):  # no .msg definition found: not recordable
                    self.get_logger().error(f'cannot record {topic} ({type_name}): {exc}')
                    self.problems[topic] = f'{type_name}: {exc}'
                    self.subscribed[topic] = None
                    continue
                return self._write_failed(exc)
            except LookupError as exc:
                self.get_logger().error(f'cannot record {topic} ({type_name}): {exc}')
                self.problems[topic] = f'{type_name}: {exc}'
                self.subscribed[topic] = None
                continue
            qos = self._adapted_qos(offered)
            handler = self._on_message
            if self.record_tf and topic == self.resolve_topic_name('robot_description'):
                handler = self._on_description
            elif self.record_tf and topic == self.resolve_topic_name('joint_states'):
                handler = self._on_joint_states
            self.subscribed[topic] = self.create_subscription(
                cls, topic, lambda data, cid=cid, h=handler: h(cid, data), qos, raw=True
            )
            self.get_logger().info(f'recording {topic} [{type_name}]')
        self._record_parameters()

    @staticmethod
    def _adapted_qos(offered):
        """
        Return the QoS to record a topic with, adapted to its publishers.

        Reliable only if every publisher offers it; transient-local likewise (ros2 bag record).
        Keep-all history: a burst never overwrites a sample the recorder has not taken yet.
        """
        reliable = bool(offered) and all(
            p.reliability == ReliabilityPolicy.RELIABLE for p in offered
        )
        latched = bool(offered) and all(
            p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered
        )
        return QoSProfile(
            history=HistoryPolicy.KEEP_ALL,
            depth=1000,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )

    def _on_message(self, cid, data, now: int | None = None):
        # publish_time = log_time: the EventsExecutor does not pass the DDS source timestamp to
        # Python.
        if self.bag.closed or self.failed:
            return
        if now is None:
            now = self.get_clock().now().nanoseconds
        try:
            self.bag.write(cid, data, now, now)
        except OSError as exc:
            self._write_failed(exc)

    # ------------------------------------------------------------------ /tf
    def _on_description(self, cid, data):
        self._on_message(cid, data)
        if self.tf is not None or self.bag.closed or self.failed:
            return
        try:
            self.tf = TfFrames(deserialize_message(data, String).data)
        except (ValueError, RuntimeError, ET.ParseError) as exc:
            self.get_logger().error(f'no /tf recorded: robot_description does not parse ({exc})')
            return
        now = self.get_clock().now().nanoseconds
        try:
            static = self.bag.channel('/tf_static', TF_TYPE, [TF_STATIC_QOS])
            self._tf_channel = self.bag.channel('/tf', TF_TYPE, [TF_QOS])
            self.bag.write(static, self.tf.static_message(now), now, now)
        except OSError as exc:
            return self._write_failed(exc)
        pending, self._tf_pending = self._tf_pending, []
        for raw, t in pending:
            self._write_tf(raw, t)

    def _on_joint_states(self, cid, data):
        now = self.get_clock().now().nanoseconds
        self._on_message(cid, data, now)
        if self._tf_channel is not None:
            self._write_tf(data, now)
        elif len(self._tf_pending) < TF_PENDING:
            self._tf_pending.append((bytes(data), now))

    def _write_tf(self, data, log_time: int):
        if self.bag.closed or self.failed:
            return
        try:
            msg = self._decode_state(data)  # recording/cdr.py's: the fields from the bytes
        except ValueError:  # recorded as it came (the controller says why it refuses it)
            return
        q = self.tf.q_of(msg.name, msg.position)
        if q is None:  # not this robot's state: recorded as it came, without /tf
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        try:
            self.bag.write(self._tf_channel, self.tf.moving_message(q, stamp), log_time, log_time)
        except OSError as exc:
            self._write_failed(exc)

    def _write_failed(self, exc: OSError):
        """
        Stop recording on a full disk (or any write error).

        Stop recording, keep the process and the file, say which file, what was kept and
        how to make it complete.
        """
        self.failed = f'cannot write {self.bag.path}: {exc.strerror or exc}'
        for sub in self.subscribed.values():
            if sub is not None:
                self.destroy_subscription(sub)
        self.subscribed = dict.fromkeys(self.subscribed)
        # What a reader gets: the messages of the completed chunks (the one being filled is lost).
        try:
            self.readable = len(Recording(self.bag.path).messages)
            readable = f'{self.readable} of them readable'
        except OSError as read_exc:
            readable = f'the file cannot be read back ({read_exc.strerror or read_exc})'
        self.get_logger().error(
            f'{self.failed} after {self.bag.count} messages ({readable}: the completed chunks); '
            f'recording stopped. A complete file from them: mcap_replay --recover '
            f'{self.bag.path} {os.path.splitext(self.bag.path)[0]}.recovered.mcap'
        )

    def ready(self, topics) -> bool:
        """Tell whether each of ``topics`` is subscribed and matched with its publishers."""
        for t in topics:
            sub = self.subscribed.get(self.resolve_topic_name(t))
            if sub is None or sub.get_publisher_count() < 1:
                return False
        return True

    # ------------------------------------------------------------------ parameters
    def _record_parameters(self):
        for node_name, client in self.param_clients.items():
            if node_name in self.parameters_recorded or node_name in self.param_pending:
                continue
            if not client.services_are_ready():
                continue
            fut = client.list_parameters()
            self.param_pending[node_name] = fut
            fut.add_done_callback(lambda f, n=node_name: self._got_names(n, f))

    def _got_names(self, node_name, fut):
        names = list(fut.result().result.names)
        get = self.param_clients[node_name].get_parameters(names)
        get.add_done_callback(lambda f: self._got_values(node_name, names, f))

    def _got_values(self, node_name, names, fut):
        values = {
            n: yaml.safe_dump(
                _plain(parameter_value_to_python(v)), default_flow_style=True
            ).strip()
            for n, v in zip(names, fut.result().values)
        }
        if not self.bag.closed and not self.failed:
            try:
                self.bag.metadata(f'parameters/{node_name}', values)
            except OSError as exc:
                self._write_failed(exc)
        self.parameters_recorded.add(node_name)
        self.param_pending.pop(node_name, None)

    def close(self):
        if self.bag.closed:
            return
        try:
            self.bag.close()
        except OSError as exc:
            if not self.failed:
                self._write_failed(exc)
            return
        if not self.failed:
            self.get_logger().info(f'closed {self.bag.path}: {self.bag.count} messages')


def _plain(v):
    if hasattr(v, 'tolist'):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    return v


def main(args=None):
    raise SystemExit(run(McapRecorder, args, schema='mcap_recorder', doc=__doc__))


if __name__ == '__main__':
    main()
