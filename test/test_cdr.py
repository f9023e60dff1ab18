"""cdr: the fast CDR readers and the /tf template agree with mcap_ros2's dynamic (de)serializer."""

import struct

from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory
import numpy as np
from passive_compensation_ros.model.robot import resolve_urdf, RobotModel
from passive_compensation_ros.recording import cdr
from passive_compensation_ros.recording.mcap import message_definition, Recording
from passive_compensation_ros.recording.tf import TF_TYPE, TfFrames
import pinocchio as pin
import pytest


def _same(fast, slow, path=''):
    """Compare a cdr record with a decoded ROS message, field by field (floats exactly)."""
    if hasattr(slow, '__slots__') and not isinstance(slow, (str, bytes)):
        for name in slow.__slots__:
            _same(getattr(fast, name), getattr(slow, name), f'{path}.{name}')
    elif isinstance(slow, (list, tuple)) or hasattr(slow, 'tolist'):
        slow, fast = list(slow), list(fast)
        assert len(fast) == len(slow), path
        for i, (a, b) in enumerate(zip(fast, slow)):
            _same(a, b, f'{path}[{i}]')
    elif isinstance(slow, float):
        assert fast == slow or (np.isnan(fast) and np.isnan(slow)), path  # the same float
    else:
        assert fast == slow, path


def test_every_sample_type_decodes_as_the_dynamic_decoder_does(fig6_recording):
    """Each JointState, Float64MultiArray and Clock of a recording reads the same both ways."""
    rec = Recording(str(fig6_recording[0]))
    factory = DecoderFactory()
    seen, decoders = {}, {}
    for m in rec.messages:
        ch = rec.channels[m.channel_id]
        schema = rec.schemas[ch.schema_id]
        if m.channel_id not in decoders:  # one per channel, as a reader keeps it: its cache works
            decoders[m.channel_id] = cdr.decoder(schema.name)
        fast = decoders[m.channel_id]
        if fast is None:
            continue
        assert schema.data.decode() == message_definition(schema.name)
        slow = factory.decoder_for(ch.message_encoding, schema)
        _same(fast(m.data), slow(m.data), ch.topic)
        seen[schema.name] = seen.get(schema.name, 0) + 1
    assert set(seen) == set(cdr.DECODERS), seen  # each type was in the recording
    assert seen['sensor_msgs/msg/JointState'] >= 500  # 0.5 s at 1 kHz


def test_a_state_of_another_layout_is_not_read_at_the_last_ones_offsets():
    """
    A JointState of the same length but another layout is read field by field.

    The decoder remembers the last layout; one that differs in the names or in which arrays are
    filled is not read at the old offsets.
    """
    decode = cdr.decoder('sensor_msgs/msg/JointState')
    ab, xy = cdr.JointStateEncoder(['a', 'b']), cdr.JointStateEncoder(['x', 'y'])
    msgs = [
        (ab, [9.0, 8.0, 7.0], [], [1.0]),
        (ab, [6.0, 5.0, 4.0], [], [2.0]),  # the same layout: read at the remembered offsets
        (ab, [9.0], [], [1.0, 2.0, 3.0]),  # the same length, other array sizes
        (xy, [9.0], [], [1.0, 2.0, 3.0]),  # the same length, other names
        (ab, [1.0, 2.0, 3.0, 4.0], [], []),  # the same length, effort empty
    ]
    for k, (enc, p, v, e) in enumerate(msgs):
        data = enc.encode(10**9 * k + 7, p, v, e)
        m = decode(data)
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == (k, 7)
        assert m.name == enc._names
        assert (m.position.tolist(), m.velocity.tolist(), m.effort.tolist()) == (p, v, e)
    assert len({len(enc.encode(0, p, v, e)) for enc, p, v, e in msgs}) == 1


def test_a_truncated_or_foreign_message_is_refused_not_misread():
    """Bytes cut short or in big-endian CDR raise ValueError (the caller takes the dynamic one)."""
    enc = serialize_dynamic('std_msgs/msg/Float64MultiArray',
                            message_definition('std_msgs/msg/Float64MultiArray'))
    data = enc['std_msgs/msg/Float64MultiArray'](
        {'layout': {'dim': [{'label': 'a,b', 'size': 2, 'stride': 2}], 'data_offset': 0},
         'data': [1.0, 2.0]}
    )
    decode = cdr.decoder('std_msgs/msg/Float64MultiArray')
    assert decode(data).data.tolist() == [1.0, 2.0]
    with pytest.raises((ValueError, struct.error)):
        decode(data[:-4])
    with pytest.raises(ValueError, match='little-endian'):
        decode(b'\x00\x00' + data[2:])


PANDA = 'package://example-robot-data/robots/panda_description/urdf/panda.urdf'


@pytest.mark.parametrize('urdf', ['two_link', PANDA])
def test_the_tf_template_is_the_dynamic_serializers_bytes(urdf):
    """/tf and /tf_static from the template are byte for byte mcap_ros2's serialization."""
    if urdf == 'two_link':
        text = RobotModel.two_link().urdf()
    else:
        text = open(resolve_urdf(urdf)).read()
    frames = TfFrames(text)
    slow = serialize_dynamic(TF_TYPE, message_definition(TF_TYPE))[TF_TYPE]
    rng = np.random.default_rng(3)
    for stamp in (0, 1_234_567_891, 2**31 * 1_000_000_000 - 1):
        q = rng.uniform(-1.0, 1.0, frames.model.nq)
        for pairs, poses, fast in (
            (frames.moving, frames.moving_poses(q), frames.moving_message(q, stamp)),
            (frames.fixed, frames._poses(frames.fixed, pin.neutral(frames.model)),
             frames.static_message(stamp)),
        ):
            sec, nsec = divmod(stamp, 1_000_000_000)
            msg = {'transforms': [
                {'header': {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': p},
                 'child_frame_id': c,
                 'transform': {'translation': dict(zip('xyz', pose[:3])),
                               'rotation': dict(zip('xyzw', pose[3:]))}}
                for ((p, c), _), pose in zip(pairs, poses)]}
            assert len(msg['transforms']) == len(pairs)
            assert fast == slow(msg)


@pytest.mark.parametrize('urdf', ['two_link', PANDA])
def test_the_closed_form_tf_is_pinocchios_forward_kinematics(urdf):
    """
    poses() (A X(theta) B per movable joint) = Pinocchio's frames, oMf[parent]^-1 oMf[child].

    Revolute joints (both arms) and prismatic ones (the Panda's fingers, one of them about an
    unaligned axis), across several turns. 1e-12: the same products in another order (~10 flops
    each of size <= 1 m) differ by a few ulps. A quaternion's sign is Eigen's own (the same
    branch of its algorithm) except where two diagonal terms of the rotation tie and rounding picks
    the other branch: q and -q, one rotation (rare: counted).
    """
    text = RobotModel.two_link().urdf() if urdf == 'two_link' else open(resolve_urdf(urdf)).read()
    frames = TfFrames(text)
    assert frames.closed_form
    rng, flipped = np.random.default_rng(5), 0
    for _ in range(200):
        q = rng.uniform(-7.0, 7.0, frames.model.nq)
        got, want = np.array(frames.moving_poses(q)), np.array(frames._poses(frames.moving, q))
        assert np.abs(got[:, :3] - want[:, :3]).max() < 1e-12
        same = np.abs(got[:, 3:] - want[:, 3:]).max(axis=1)
        other = np.abs(got[:, 3:] + want[:, 3:]).max(axis=1)
        assert np.minimum(same, other).max() < 1e-12
        flipped += int((other < same).sum())
    assert flipped <= 0.01 * 200 * len(frames.moving)


def test_a_joint_the_closed_form_does_not_know_takes_the_kinematics_pass():
    """A continuous joint (Pinocchio: cos and sin in q, nq = 2) leaves /tf to Pinocchio's pass."""
    text = RobotModel.two_link().urdf().replace('type="revolute"', 'type="continuous"', 1)
    frames = TfFrames(text)
    assert not frames.closed_form and frames.model.nq == 3
    q = np.array([np.cos(0.4), np.sin(0.4), 0.7])
    assert frames.moving_poses(q) == frames._poses(frames.moving, q)
    x, y, _, qx, qy, qz, qw = frames.moving_poses(q)[0]
    assert (x, y) == (0.0, 0.0) and qz == pytest.approx(np.sin(0.2)) and qw == pytest.approx(
        np.cos(0.2))


@pytest.mark.parametrize('velocity', [[0.3, -0.4, 1e300], []])
@pytest.mark.parametrize('effort', [[0.5, float('nan'), -2.0], []])
def test_the_state_encoder_makes_the_message_rclpy_reads(velocity, effort):
    """robot_sim's JointState bytes: rclpy decodes the message that was meant, and so does ours."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    names = ['joint1', 'gelenk_ä', 'j3']  # a non-ASCII name: its UTF-8 length counts
    data = cdr.JointStateEncoder(names).encode(12_000_000_345, [0.1, -0.2, 3.0], velocity, effort)
    msg = deserialize_message(data, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.name) == (12, 345, names)
    _same(msg.position, [0.1, -0.2, 3.0])
    _same(msg.velocity, velocity)
    _same(msg.effort, effort)
    fast = cdr.decoder('sensor_msgs/msg/JointState')(data)
    assert (fast.header.stamp.sec, fast.header.stamp.nanosec, fast.name) == (12, 345, names)
    for field in ('position', 'velocity', 'effort'):
        _same(getattr(fast, field), getattr(msg, field))


@pytest.mark.parametrize('label', ['', 'abc', 'joints:joint1,joint2;answers:123456789012'])
@pytest.mark.parametrize('values', [[], [1.0], [1.5, -2.0, 1e-300]])
def test_the_command_and_clock_encoders_make_the_messages_rclpy_reads(label, values):
    """passive_controller's command and robot_sim's /clock bytes, every label length's padding."""
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    msg = deserialize_message(cdr.encode_float64_multi_array(label, values), Float64MultiArray)
    dim = msg.layout.dim[0]
    assert (dim.label, dim.size, dim.stride, msg.layout.data_offset) == (label, len(values),
                                                                         len(values), 0)
    _same(msg.data, values)
    clock = deserialize_message(cdr.encode_clock(2**31 * 1_000_000_000 - 1), Clock).clock
    assert (clock.sec, clock.nanosec) == (2**31 - 1, 999_999_999)


def test_the_marker_encoder_makes_the_bytes_rclpy_makes():
    """
    passive_controller's markers: rclpy's layout (its length), every field read back as meant.

    Strings of every length modulo 4 (the padding before the pose's doubles), an empty marker and
    a long trail. (rclpy leaves its padding unset: the bytes may differ there, nowhere else.)
    """
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    pts = np.random.default_rng(1).normal(size=(1000, 3))
    specs = [
        cdr.MarkerSpec('base_ä', 'passive_controller', 0, 4, 0,
                       (1.0, 2.0, 3.0, 0.0, 0.0, 0.6, 0.8), (0.005, 0.0, 0.0),
                       (0.17, 0.63, 0.17, 1.0), (3, 7), pts[:7]),
        cdr.MarkerSpec('b', 'ns', 1, 2, 2, scale=(0.01, 0.02, 0.03), points=pts),
        cdr.MarkerSpec('ab', 'n', -5, 0, 0),
        cdr.MarkerSpec('abc', '', 2, 0, 0, points=pts[:2]),
    ]
    data = cdr.encode_marker_array(12_000_000_345, specs)
    msg = deserialize_message(data, MarkerArray)
    again = serialize_message(msg)
    assert len(again) == len(data)
    assert all(data[i] == 0 for i in range(len(data)) if again[i] != data[i])  # pads only
    for m, s in zip(msg.markers, specs, strict=True):
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == (12, 345)
        assert (m.header.frame_id, m.ns, m.id, m.type, m.action) == (s.frame_id, s.ns, s.id,
                                                                     s.type, s.action)
        p, o = m.pose.position, m.pose.orientation
        assert (p.x, p.y, p.z, o.x, o.y, o.z, o.w) == s.pose
        assert (m.scale.x, m.scale.y, m.scale.z) == s.scale
        # float32 in the message: the color as rounded to it
        assert (m.color.r, m.color.g, m.color.b, m.color.a) == tuple(
            struct.unpack('<4f', struct.pack('<4f', *s.color)))
        assert (m.lifetime.sec, m.lifetime.nanosec) == s.lifetime
        assert np.array_equal(np.reshape([(q.x, q.y, q.z) for q in m.points], (-1, 3)), s.points)
        assert (list(m.colors), m.text, m.mesh_resource, m.texture_resource, m.frame_locked) == (
            [], '', '', '', False)
