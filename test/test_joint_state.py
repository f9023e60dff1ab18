"""JointStateReader: a JointState's fields in the model's joint order, or the reason to refuse."""

import math

from conftest import ROOT
import numpy as np
from passive_compensation_ros import RobotModel
from passive_compensation_ros.control.joint_state import (
    JointReading,
    JointStateReader,
    MAX_JOINT_NAMES,
)
from passive_compensation_ros.recording import cdr
import pytest


@pytest.fixture
def reader():
    return JointStateReader(RobotModel.two_link(), limit_tolerance=0.1)


def test_names_decide_the_order_and_extra_joints_are_ignored(reader):
    r = reader.read(['gripper', 'joint2', 'joint1'], [9.0, 2.0, 1.0], [9.0, 0.2, 0.1], [9, 4, 3])
    assert isinstance(r, JointReading)
    assert r.q.tolist() == [1.0, 2.0] and r.qdot.tolist() == [0.1, 0.2]
    assert r.effort.tolist() == [3.0, 4.0] and r.effort_problem is None
    again = reader.read(['gripper', 'joint2', 'joint1'], [9.0, 2.5, 1.5], [0, 0, 0])
    assert again.q.tolist() == [1.5, 2.5] and again.effort is None  # no effort given


@pytest.mark.parametrize(
    'names, position, velocity, why',
    [
        (['joint1'], [0.0], [0.0], "lacks joint(s) ['joint2']"),
        (['joint1', 'joint2', 'joint1'], [0, 0, 0], [0, 0, 0], 'duplicate names'),
        (['joint1', 'joint2'], [0.0, 0.0], [], '2 names but 2 positions and 0 velocities'),
        (['joint1', 'joint2'], [0.0], [0.0, 0.0], '2 names but 1 positions'),
        (['joint1', 'joint2'], [math.nan, 0.0], [0.0, 0.0], 'non-finite state'),
        (['joint1', 'joint2'], [0.0, 0.0], [0.0, math.inf], 'non-finite state'),
        ([f'j{i}' for i in range(MAX_JOINT_NAMES + 1)], [], [], 'more than 10000'),
    ],
)
def test_a_state_that_is_not_the_robots_is_refused_with_the_reason(
    reader, names, position, velocity, why
):
    r = reader.read(names, position, velocity)
    assert isinstance(r, str) and why in r, r


def test_a_non_finite_effort_is_dropped_with_the_reason_and_the_state_kept(reader):
    r = reader.read(['joint1', 'joint2'], [0.1, 0.2], [0.0, 0.0], [0.0, math.nan])
    assert isinstance(r, JointReading) and r.effort is None
    assert 'effort is not finite' in r.effort_problem
    np.testing.assert_array_equal(r.q, [0.1, 0.2])


def test_a_position_beyond_the_urdf_limits_is_read_and_said(tmp_path):
    """Beyond a stop the state is still the robot's: read, with which joint and by how much."""
    text = (ROOT / 'urdf' / 'two_link.urdf').read_text()
    urdf = tmp_path / 'limited.urdf'  # the shipped arm has no stops: give it +-1 rad
    urdf.write_text(text.replace('lower="-10000" upper="10000"', 'lower="-1" upper="1"'))
    model = RobotModel.from_urdf(urdf)
    reader = JointStateReader(model, limit_tolerance=0.1)
    names = model.joint_names
    inside = reader.read(names, [1.05, 0.0], [0.0, 0.0])
    assert isinstance(inside, JointReading) and inside.outside is None  # within the tolerance
    r = reader.read(names, [1.2, 0.0], [0.0, 0.0])
    assert isinstance(r, JointReading) and r.q.tolist() == [1.2, 0.0]
    assert "beyond the model's joint limits" in r.outside and 'joint1 = 1.2' in r.outside
    assert 'joint1 = -1.2' in reader.read(names, [-1.2, 0.0], [0.0, 0.0]).outside  # the other stop
    reader.limit_tolerance = 0.5  # a new tolerance is the one the next state is checked against
    assert reader.read(names, [1.2, 0.0], [0.0, 0.0]).outside is None
    assert 'joint1 = 1.6' in reader.read(names, [1.6, 0.0], [0.0, 0.0]).outside


@pytest.mark.parametrize('speed', [1.0e4 * (1 + 1e-12), 1e100, 1e155, 1e308])
def test_a_velocity_no_robot_can_reach_is_refused_naming_the_joint(reader, speed):
    """Finite but absurd: 1e100 rad/s was answered with a full-torque command; now refused."""
    why = reader.read(['joint1', 'joint2'], [0.1, 0.2], [0.5, -speed])
    assert isinstance(why, str), why
    assert 'joint2 = ' in why and 'joint1 = ' not in why and '> 10000 rad/s' in why
    ok = reader.read(['joint1', 'joint2'], [0.1, 0.2], [0.5, -1.0e4])  # the bound itself: a state
    assert isinstance(ok, JointReading)


# ---------------------------------------------------------------------- the compiled path
NAMES = ('gripper', 'joint2', 'joint1')  # another order than the model's, and a joint it lacks


@pytest.fixture
def limited(tmp_path):
    """Return a reader of the two-link arm with stops at +-1 rad and a 0.1 rad tolerance."""
    text = (ROOT / 'urdf' / 'two_link.urdf').read_text()
    urdf = tmp_path / 'limited.urdf'
    urdf.write_text(text.replace('lower="-10000" upper="10000"', 'lower="-1" upper="1"'))
    return JointStateReader(RobotModel.from_urdf(urdf), limit_tolerance=0.1)


def _known(decode, data):
    """decode.numbers(data), after decoding the first state of a new layout whole (None)."""
    known = decode.numbers(data)
    if known is None:
        decode(data)
        known = decode.numbers(data)
    return known


def test_the_compiled_path_reads_what_read_reads_bit_for_bit(limited):
    """read_known on a state's CDR bytes = read() on its message, with and without efforts."""
    encode, decode = cdr.JointStateEncoder(NAMES), cdr.decoder('sensor_msgs/msg/JointState')
    first = decode(encode.encode(0, [0.0] * 3, [0.0] * 3, []))
    assert decode.numbers(encode.encode(1, [0.0] * 3, [0.0] * 3, [0.0] * 3)) is None  # new layout
    assert isinstance(limited.read(first.name, first.position, first.velocity), JointReading)
    rng = np.random.default_rng(7)
    for k in range(400):
        effort = rng.normal(0.0, 5.0, 3) if k % 2 else []
        data = encode.encode(k, rng.uniform(-1.1, 1.1, 3), rng.normal(0.0, 10.0, 3), effort)
        stamp, names, p, v, e = _known(decode, data)
        fast = limited.read_known(names, p, v, e)
        msg = decode(data)
        slow = limited.read(msg.name, msg.position, msg.velocity, msg.effort)
        assert stamp == k and fast is not None and slow.outside is None
        assert fast.q.tobytes() == slow.q.tobytes() and fast.qdot.tobytes() == slow.qdot.tobytes()
        if k % 2:
            assert fast.effort.tobytes() == slow.effort.tobytes()
        else:
            assert fast.effort is None and slow.effort is None
        assert fast.effort_problem is None and fast.outside is None


@pytest.mark.parametrize(
    'position, velocity, effort',
    [
        ([0.0, math.nan, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),  # not finite
        ([0.0, 0.2, 0.5], [0.0, 0.0, -math.inf], [0.0, 0.0, 0.0]),
        ([0.0, 0.2, 0.5], [0.0, 1.0e5, 0.0], [0.0, 0.0, 0.0]),  # faster than MAX_SPEED
        ([0.0, 0.2, 1.2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),  # beyond the stop + tolerance
        ([0.0, -1.2, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ([0.0, 0.2, 0.5], [0.0, 0.0, 0.0], [0.0, math.nan, 0.0]),  # a non-finite effort
    ],
)
def test_the_compiled_path_leaves_to_read_whatever_read_has_to_say(
    limited, position, velocity, effort
):
    """Where read() refuses, drops the effort or says a joint is outside, read_known is None."""
    encode, decode = cdr.JointStateEncoder(NAMES), cdr.decoder('sensor_msgs/msg/JointState')
    good = decode(encode.encode(0, [0.0] * 3, [0.0] * 3, [0.0] * 3))
    limited.read(good.name, good.position, good.velocity, good.effort)
    _, names, p, v, e = _known(decode, encode.encode(1, position, velocity, effort))
    assert limited.read_known(names, p, v, e) is None
    slow = limited.read(names, p, v, e)
    assert isinstance(slow, str) or slow.outside or slow.effort_problem, slow


def test_the_compiled_path_reads_only_the_names_read_last(limited):
    """Other names (or the joint it lacks alone being bad) are read()'s to judge."""
    q, z = np.array([0.0, 0.2, 0.5]), np.zeros(3)
    limited.read(list(NAMES), q, z, z)
    assert limited.read_known(('joint1', 'joint2', 'gripper'), q, z, z) is None
    bad_gripper = np.array([math.nan, 0.2, 0.5])  # not a model joint: neither path looks at it
    r = limited.read_known(NAMES, bad_gripper, z, z)
    assert r is not None and r.q.tolist() == [0.5, 0.2]
