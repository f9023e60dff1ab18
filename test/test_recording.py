"""
MCAP recording.

MCAP recording: what rosbag2 Jazzy writes and reads, checked with two independent readers (mcap +
mcap_ros2, and rosbags' rosbag2 reader), and kill-safety of the recorder.
"""

import os
import signal
import subprocess
import sys
import time

from conftest import FIG6_Q0, FIG6_QDOT0
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
import numpy as np
from passive_compensation_ros import (
    ConstantField,
    PassiveController,
    RobotModel,
    SampledPassiveController,
    simulate,
)
from passive_compensation_ros.nodes.mcap_recorder import McapRecorder
from passive_compensation_ros.nodes.parameters import ConfigError
from passive_compensation_ros.nodes.wire import STATE_QOS
from passive_compensation_ros.recording.mcap import (
    message_definition,
    qos_yaml,
    Recording,
    SEPARATOR,
)
import pinocchio as pin
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosutil import add, ros_context, spin_until
from sensor_msgs.msg import JointState
import yaml

TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/effort_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/passive_controller/energy': 'std_msgs/msg/Float64MultiArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
}

#: The independent reader is a test dependency from PyPI (no rosdep key): `pip install
#: rosbags==0.11.9`.
ROSBAGS = 'rosbags (pip install rosbags==0.11.9) cross-checks the recordings'


def test_message_definition_is_rosbag2s_concatenation():
    text = message_definition('sensor_msgs/msg/JointState')
    parts = text.split('\n' + SEPARATOR + '\n')
    assert len(SEPARATOR) == 80 and set(SEPARATOR) == {'='}
    assert parts[0].startswith(
        '# This is a message that holds data to describe the state of a set of torque'
    )
    # Dependencies once each, depth-first: JointState -> std_msgs/Header ->
    # builtin_interfaces/Time.
    assert [p.split('\n', 1)[0] for p in parts[1:]] == [
        'MSG: std_msgs/Header',
        'MSG: builtin_interfaces/Time',
    ]
    assert 'builtin_interfaces/Time stamp' in parts[1] and 'uint32 nanosec' in parts[2]


def test_offered_qos_yaml_has_every_key_with_string_policies():
    (d,) = yaml.safe_load(qos_yaml([STATE_QOS]))
    assert list(d) == [
        'history',
        'depth',
        'reliability',
        'durability',
        'deadline',
        'lifespan',
        'liveliness',
        'liveliness_lease_duration',
        'avoid_ros_namespace_conventions',
    ]
    assert (d['history'], d['depth'], d['reliability'], d['durability']) == (
        'keep_last',
        10,
        'reliable',
        'volatile',
    )
    assert d['liveliness'] == 'system_default' and d['avoid_ros_namespace_conventions'] is False
    for k in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        assert set(d[k]) == {'sec', 'nsec'}
    parse_qos = pytest.importorskip('rosbags.rosbag2.metadata', reason=ROSBAGS).parse_qos
    assert parse_qos(qos_yaml([STATE_QOS, QoSProfile(depth=1)]))


def test_recording_reads_back_with_mcap_ros2_and_rosbags(fig6_recording):
    path, metrics = fig6_recording
    # --- the official reader: profile, statistics, schemas, channels
    with open(path, 'rb') as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
    assert header.profile == 'ros2'
    assert summary.statistics is not None and summary.statistics.chunk_count >= 1
    chans = {c.topic: c for c in summary.channels.values()}
    for topic, type_name in TOPICS.items():
        ch = chans[topic]
        assert ch.message_encoding == 'cdr'
        assert (
            summary.schemas[ch.schema_id].name == type_name
            and summary.schemas[ch.schema_id].encoding == 'ros2msg'
        )
        offers = yaml.safe_load(ch.metadata['offered_qos_profiles'])
        assert offers and offers[0]['reliability'] in ('reliable', 'best_effort')
    counts = {
        summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()
    }
    for topic in TOPICS:
        assert counts[topic] == 501, (topic, counts)  # states t_0 .. t_500 and one answer each
    # --- decoded with mcap_ros2
    js = [m.ros_msg for m in read_ros2_messages(str(path), topics=['/joint_states'])]
    q = np.array([m.position for m in js])
    v = np.array([m.velocity for m in js])
    # --- decoded independently by rosbags (its rosbag2 reader over the bare MCAP file)
    Reader = pytest.importorskip('rosbags.rosbag2', reason=ROSBAGS).Reader
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(path) as rb:
        conns = {c.topic: c for c in rb.connections}
        assert {t: conns[t].msgtype for t in TOPICS} == TOPICS
        assert conns['/joint_states'].msgcount == 501
        q2 = np.array(
            [
                store.deserialize_cdr(raw, c.msgtype).position
                for c, _, raw in rb.messages(connections=[conns['/joint_states']])
            ]
        )
    np.testing.assert_array_equal(q, q2)
    # --- what was published: the lockstep run is the offline zero-order-hold loop (test_robot_sim)
    assert metrics['lockstep_timeouts'] == 0, metrics  # none stepped with zero torque instead
    arm = RobotModel.two_link()
    # run_scenario: energy correction on, the controller told the period.
    ctrl = SampledPassiveController(
        PassiveController(arm, ConstantField([1.0, -2.0]), 1.5), period=1e-3
    )
    _, Q, V, _ = simulate(arm, ctrl, FIG6_Q0, FIG6_QDOT0, 0.5, 1000.0)
    np.testing.assert_allclose(q, Q, atol=1e-12)
    np.testing.assert_allclose(v, V, atol=1e-12)
    # log_time is sim time (recorder on /clock): state k logged at k ms.
    log_ns = [m.log_time_ns for m in read_ros2_messages(str(path), topics=['/joint_states'])]
    assert log_ns[-1] - log_ns[0] == pytest.approx(500_000_000, abs=2_000_000)
    # The parameters each node ran with are in the file.
    meta = Recording(str(path)).metadata
    assert yaml.safe_load(meta['parameters/passive_controller']['beta']) == 1.5
    assert yaml.safe_load(meta['parameters/robot_sim']['disturbance.start']) == [10.0]
    assert metrics['samples'] == 501


@pytest.mark.ros
def test_unwritable_path_is_a_clear_error_at_start_up():
    with ros_context() as (ctx, ex, nodes):
        with pytest.raises(ConfigError, match='cannot write MCAP file'):
            McapRecorder(
                context=ctx, parameter_overrides=[Parameter('path', value='/proc/nope/run.mcap')]
            )


def _script(name):
    import shutil

    path = shutil.which(
        name, path=os.path.dirname(sys.executable) + os.pathsep + os.environ.get('PATH', '')
    )
    return [path] if path else [sys.executable, '-m', f'passive_compensation_ros.nodes.{name}']


class Flood(Node):

    def __init__(self, ctx):
        super().__init__('flood', context=ctx)
        # A deep reliable history: the test's burst must not overwrite samples the recorder has not
        # taken.
        self.pub = self.create_publisher(JointState, 'joint_states', QoSProfile(depth=2000))
        self.k = 0

    def send(self, n):
        for _ in range(n):
            self.k += 1
            m = JointState(
                name=['joint1', 'joint2'], position=[float(self.k), 0.0], velocity=[0.0, 0.0]
            )
            self.pub.publish(m)


@pytest.mark.ros
@pytest.mark.parametrize('sig', [signal.SIGKILL, signal.SIGINT, signal.SIGTERM])
def test_recorder_survives_kill(sig, tmp_path):
    """
    The recording survives SIGKILL, SIGINT and SIGTERM.

    SIGKILL: every completed chunk reads back, in order, nothing invented. SIGINT, SIGTERM: a
    complete file (summary, statistics).
    """
    path = tmp_path / 'kill.mcap'
    rec = subprocess.Popen(
        _script('mcap_recorder')
        + [
            '--ros-args',
            '-p',
            f'path:={path}',
            '-p',
            'chunk_size:=4096',
            '-p',
            'topics:=[joint_states]',
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        with ros_context() as (ctx, ex, nodes):
            flood = Flood(ctx)
            add(ex, nodes, flood)
            assert spin_until(ex, lambda: flood.pub.get_subscription_count() > 0, 30)
            # Enough for many 4 KiB chunks; pace the publisher so the recorder keeps up.
            deadline = time.monotonic() + 20
            while flood.k < 3000 and time.monotonic() < deadline:
                flood.send(50)
                spin_until(ex, lambda: False, 0.01)
            spin_until(ex, lambda: False, 0.5)
        rec.send_signal(sig)
        rec.wait(20)
    finally:
        if rec.poll() is None:
            rec.kill()
    r = Recording(str(path))
    k = [JointState_position0(m.data) for m in r.messages]
    assert len(k) > 500
    gaps = [(a, b) for a, b in zip(k, k[1:]) if b != a + 1]
    assert not gaps, f'{sig!r}: gaps {gaps[:5]}'  # contiguous: no message lost or invented inside
    if sig != signal.SIGKILL:
        assert rec.returncode == 0 and r.complete
        with open(path, 'rb') as f:
            assert make_reader(f).get_summary().statistics.message_count == len(k)
    else:
        assert not r.complete  # no summary, but the chunks are there
        # ... and `mcap_replay --recover` rewrites them as a complete file both readers open whole.
        fixed = tmp_path / 'fixed.mcap'
        out = subprocess.run(
            _script('mcap_replay') + ['--recover', str(path), str(fixed)],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert out.returncode == 0 and f'{len(k)} messages recovered' in out.stdout, (
            out.stdout + out.stderr
        )
        with open(fixed, 'rb') as f:
            assert make_reader(f).get_summary().statistics.message_count == len(k)
        Reader = pytest.importorskip('rosbags.rosbag2', reason=ROSBAGS).Reader
        with Reader(fixed) as bag:
            assert bag.message_count == len(k)


@pytest.mark.ros
def test_a_full_disk_stops_the_recording_says_so_and_leaves_a_recoverable_file(tmp_path):
    """
    A full disk stops the recording, says so and leaves a recoverable file.

    Before: the recorder died with '[FATAL] ... [Errno 28] No space left on device' and two chained
    tracebacks naming neither the file nor what was kept. The disk here is full after 64 KiB.
    """
    import errno

    from passive_compensation_ros.recording.mcap import recover

    path = tmp_path / 'full.mcap'
    with ros_context() as (ctx, ex, nodes):
        rec = McapRecorder(
            context=ctx,
            parameter_overrides=[
                Parameter('path', value=str(path)),
                Parameter('chunk_size', value=4096),
                Parameter('topics', value=['joint_states']),
            ],
        )
        sink, room = rec.bag._file, [64 * 1024]
        write = sink.write

        def full(data):
            if len(data) > room[0]:
                raise OSError(errno.ENOSPC, 'No space left on device')
            room[0] -= len(data)
            return write(data)

        sink.write = full
        flood = Flood(ctx)
        add(ex, nodes, rec, flood)
        assert spin_until(ex, lambda: rec.ready(['joint_states']), 30)
        for _ in range(100):
            flood.send(50)
            spin_until(ex, lambda: False, 0.01)
        assert rec.failed and str(path) in rec.failed and 'No space left on device' in rec.failed
        kept = rec.bag.count
        assert 0 < kept < flood.k and all(s is None for s in rec.subscribed.values())
    n, problem = recover(str(path), str(tmp_path / 'fixed.mcap'))
    # The write that failed may have come after the chunk holding its message was on disk: kept +
    # 1.
    assert problem and 0 < n <= kept + 1
    # The error says how many are readable: the recovered file's count (it said `kept` before:
    # 18 902 where 17 748 could be read).
    assert rec.readable == n
    with open(tmp_path / 'fixed.mcap', 'rb') as f:
        assert make_reader(f).get_summary().statistics.message_count == n


def JointState_position0(data: bytes) -> int:
    from rclpy.serialization import deserialize_message

    return int(deserialize_message(data, JointState).position[0])


@pytest.mark.ros
def test_the_recorder_without_a_path_writes_under_runs(tmp_path, monkeypatch):
    """
    The recorder without a path writes under runs/.

    Before: ./run.mcap in whatever folder it was started in (the repository root, not ignored by
    git).
    """
    monkeypatch.chdir(tmp_path)
    with ros_context() as (ctx, ex, nodes):
        rec = McapRecorder(context=ctx)
        nodes.append(rec)
        other = McapRecorder(context=ctx)  # the same second: a new name, never the first's file
        nodes.append(other)
        assert rec.bag.path.startswith(
            os.path.join('runs', 'recording-')
        ) and rec.bag.path.endswith('.mcap')
        assert other.bag.path != rec.bag.path


@pytest.mark.ros
def test_an_empty_list_on_the_command_line_empties_an_array_parameter(tmp_path):
    """
    An empty list on the command line empties an array parameter.

    `-p record_parameters_of:=[]` arrives untyped: it used to crash the recorder at start-up
    (ParameterUninitializedException, a traceback); it is the empty list.
    """
    with ros_context() as (ctx, ex, nodes):
        rec = McapRecorder(
            context=ctx,
            cli_args=[
                '--ros-args',
                '-p',
                f'path:={tmp_path / "e.mcap"}',
                '-p',
                'record_parameters_of:=[]',
            ],
        )
        nodes.append(rec)
        assert rec.param_clients == {}


def test_every_recording_opens_with_the_robot_moving_in_a_3d_panel(fig6_recording):
    """
    /robot_description, /tf (one per state) and /tf_static, decoded by an independent reader.

    rosbags (its own tf2_msgs and std_msgs definitions) decodes them; chaining the /tf transforms
    base_link -> link1 -> link2 and the static link2 -> tip gives the tip of the recorded q, as the
    model's forward kinematics does (1e-12 m: rounding of two rotations).
    """
    path, _ = fig6_recording
    Reader = pytest.importorskip('rosbags.rosbag2', reason=ROSBAGS).Reader
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(path) as rb:
        conns = {c.topic: c for c in rb.connections}
        assert conns['/tf'].msgtype == conns['/tf_static'].msgtype == 'tf2_msgs/msg/TFMessage'
        assert conns['/robot_description'].msgtype == 'std_msgs/msg/String'
        assert conns['/tf'].msgcount == conns['/joint_states'].msgcount == 501
        tf = [store.deserialize_cdr(raw, c.msgtype)
              for c, _, raw in rb.messages(connections=[conns['/tf']])]
        static, = [store.deserialize_cdr(raw, c.msgtype)
                   for c, _, raw in rb.messages(connections=[conns['/tf_static']])]
        urdf, = [store.deserialize_cdr(raw, c.msgtype).data
                 for c, _, raw in rb.messages(connections=[conns['/robot_description']])]
    arm = RobotModel.from_urdf_string(urdf)
    assert arm.joint_names == ['joint1', 'joint2']
    js = [m.ros_msg for m in read_ros2_messages(str(path), topics=['/joint_states'])]

    def matrix(t):
        r, p = t.transform.rotation, t.transform.translation
        T = np.eye(4)
        T[:3, :3] = pin.Quaternion(r.w, r.x, r.y, r.z).toRotationMatrix()
        T[:3, 3] = [p.x, p.y, p.z]
        return T

    (tip,) = static.transforms
    assert (tip.header.frame_id, tip.child_frame_id) == ('link2', 'tip')
    for k in (0, 250, 500):
        a, b = tf[k].transforms
        assert [(a.header.frame_id, a.child_frame_id), (b.header.frame_id, b.child_frame_id)] == [
            ('base_link', 'link1'), ('link1', 'link2')]
        assert (a.header.stamp.sec, a.header.stamp.nanosec) == (
            js[k].header.stamp.sec, js[k].header.stamp.nanosec)
        x = (matrix(a) @ matrix(b) @ matrix(tip))[:3, 3]
        np.testing.assert_allclose(x, arm.tip_position(np.array(js[k].position)), atol=1e-12)


@pytest.mark.skipif(not os.path.exists('/dev/full'), reason='needs /dev/full (Linux)')
def test_a_write_error_names_the_file(fig6_recording, capsys):
    """Recovering onto a full disk names the file it could not write (the bare OSError did not)."""
    from passive_compensation_ros.nodes import mcap_replay
    from passive_compensation_ros.recording.mcap import recover

    with pytest.raises(OSError, match='cannot write /dev/full: No space left on device'):
        recover(str(fig6_recording[0]), '/dev/full')
    assert mcap_replay.recover_main([str(fig6_recording[0]), '/dev/full']) == 2
    assert 'cannot write /dev/full' in capsys.readouterr().err


@pytest.mark.ros
def test_a_state_that_does_not_decode_is_recorded_without_its_tf(tmp_path):
    """
    A joint_states message no decoder takes is kept as it came, with no /tf; the next has its own.

    Before: /tf decoded each state with rclpy's deserialize_message, which raised in the
    recorder's callback on such bytes.
    """
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    path = tmp_path / 'bad.mcap'
    with ros_context() as (ctx, ex, nodes):
        rec = McapRecorder(context=ctx, parameter_overrides=[Parameter('path', value=str(path))])
        nodes.append(rec)
        desc = rec.bag.channel('/robot_description', 'std_msgs/msg/String')
        js = rec.bag.channel('/joint_states', 'sensor_msgs/msg/JointState')
        rec._on_description(desc, serialize_message(String(data=RobotModel.two_link().urdf())))
        good = JointState(name=['joint1', 'joint2'], position=[0.1, 0.2], velocity=[0.0, 0.0])
        for data in (b'\x00\x01\x00\x00\xff\xff\xff\x7f', b'\x00\x01', serialize_message(good)):
            rec._on_joint_states(js, data)
        rec.close()
    counts = {}
    with open(path, 'rb') as f:
        for _, channel, _ in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert counts == {'/robot_description': 1, '/tf_static': 1, '/joint_states': 3, '/tf': 1}
