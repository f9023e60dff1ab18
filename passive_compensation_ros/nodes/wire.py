"""What goes on the wire: QoS, the command's label of the state it answers, stamps, arrays."""

from __future__ import annotations

import struct

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from ..recording import cdr


#: Reliable, keep-last: what ros2_control's joint_state_broadcaster and effort controllers use
#: (SystemDefaultsQoS), and what lockstep needs (a lost state would cost a timeout).
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


COMMAND_QOS = STATE_QOS


#: robot_description, as robot_state_publisher and ros2_control offer it: the last one, latched.
DESCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


#: A command names the state it answers in its layout label: "joints:joint1,joint2;answers:<stamp
#: ns>".
ANSWERS = ';answers:'


def command_label(joints) -> str:
    """Return the label of a command up to the answered stamp (append str(stamp_ns))."""
    return 'joints:' + ','.join(joints) + ANSWERS


def answered_stamp(msg) -> int | None:
    """Return the stamp [ns] of the state a command answers (from its label), or None."""
    dims = msg.layout.dim
    if not dims:
        return None
    label = dims[0].label
    i = label.rfind(ANSWERS)
    if i < 0:
        return None
    try:
        return int(label[i:].removeprefix(ANSWERS))
    except ValueError:
        return None


def stamp_to_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_stamp(ns: int, stamp) -> None:
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def bytes_decoder(msg_type, type_name: str):
    """
    Return decode(data) of a raw subscription's CDR bytes: a record with the message's fields.

    recording/cdr.py reads the fields straight from the bytes (a JointState in ~3.5 us against
    ~23 us for rclpy's message object); another encoding goes to rclpy's own decoder. Bytes no
    decoder takes raise ValueError, with the reason, for the node to refuse.
    """
    fast = cdr.decoder(type_name)

    def decode(data):
        try:
            return fast(data)
        except (ValueError, struct.error):  # not little-endian XCDR1: rclpy's own decoder
            pass
        try:
            return deserialize_message(data, msg_type)
        except Exception as exc:  # noqa: BLE001 - whatever the bytes were, a reason, not a crash
            raise ValueError(f'{type_name} could not be decoded ({type(exc).__name__}: {exc}; '
                             f'{len(data)} bytes)') from None

    # A JointState's numbers where the layout is the last one's (cdr), else None: decode it.
    decode.numbers = getattr(fast, 'numbers', lambda data: None)
    return decode
