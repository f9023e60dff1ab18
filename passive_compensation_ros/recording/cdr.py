"""
CDR at C speed for the few message types a loop sends and records every sample (ROS-free).

mcap_ros2's dynamic (de)serializer walks the message definition in Python for every message:
~4 s of a 21-s Fig. 6 run went to it. The types recorded at every sample have a fixed layout, so
here they are read and written with ``struct`` and ``numpy.frombuffer`` straight from the bytes:

- JointState, Float64MultiArray and Clock are decoded into light records with the same field
  names as the ROS messages (``m.header.stamp.sec``, ``m.position``, ``m.layout.dim[0].label``);
- tf2_msgs/TFMessage is encoded from a template made once per set of frames (their names, and so
  every offset, are fixed per model): a message is the template with the stamps and poses packed
  into it;
- the loop's own messages go out the same way: robot_sim's JointState (a template per model) and
  /clock, passive_controller's command (Float64MultiArray; its label, the state it answers,
  changes every sample). rclpy publishes the bytes as they are (~3 us to encode and ~4 us to
  publish, against ~9 us to publish a message object); rclpy's decoder reads back the message that
  was meant (test_cdr; its own bytes differ only in the padding it leaves unset).

CDR (XCDR1, little endian: encapsulation 00 01 00 00) aligns each primitive to its size, counted
from the end of the 4-byte encapsulation header. Anything else (big endian, another layout)
returns None, and the caller takes the dynamic decoder; test_cdr checks both agree on every
recording's messages.
"""

from __future__ import annotations

import functools
import struct
from types import SimpleNamespace

import numpy as np

_CDR_LE = b'\x00\x01'
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_POSE = struct.Struct('<7d')
_F8 = np.dtype('<f8')  # a dtype object: np.frombuffer parses a string dtype each call (~0.5 us)


class _Reader:
    __slots__ = ('data', 'pos')

    def __init__(self, data):
        self.data, self.pos = data, 4

    def align(self, n: int) -> None:
        self.pos += -(self.pos - 4) % n

    def u32(self) -> int:
        self.align(4)
        (v,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return v

    def time(self) -> SimpleNamespace:
        self.align(4)
        sec, nanosec = _TIME.unpack_from(self.data, self.pos)
        self.pos += 8
        return SimpleNamespace(sec=sec, nanosec=nanosec)

    def string(self) -> str:
        n = self.u32()
        s = bytes(self.data[self.pos:self.pos + n - 1]).decode()
        self.pos += n
        return s

    def doubles(self) -> np.ndarray:
        n = self.u32()
        if n:
            self.align(8)
        a = np.frombuffer(self.data, _F8, n, self.pos)
        self.pos += 8 * n
        return a


class _JointStates:
    """
    JointState decoding that remembers the last message's layout (one per decoder).

    A loop's states differ from one message to the next only in the stamp and the numbers. Where
    the length and every byte between the stamp and the numbers (frame_id, names, the arrays'
    lengths and padding) are the last message's, the numbers are where they were: read there
    (~2 us instead of ~9 for two joints). Anything else is read field by field, and remembered.
    """

    def __init__(self):
        self._layout = None  # (length, [(start, end, bytes)], frame_id, names, [(count, offset)])

    def numbers(self, data):
        """
        Return (stamp [ns], names, position, velocity, effort) of a state laid out as the last.

        None where the layout differs or no state was decoded yet (decode it whole). The names
        are the last message's tuple, the arrays views of ``data``: a controller's path with no
        message object at all.
        """
        lay = self._layout
        if lay is None or len(data) != lay[0] or bytes(data[:2]) != _CDR_LE:
            return None
        for a, b, key in lay[1]:
            if data[a:b] != key:
                return None
        sec, nanosec = _TIME.unpack_from(data, 4)
        (n_p, o_p), (n_v, o_v), (n_e, o_e) = lay[4]
        return (sec * 1_000_000_000 + nanosec, lay[3], np.frombuffer(data, _F8, n_p, o_p),
                np.frombuffer(data, _F8, n_v, o_v), np.frombuffer(data, _F8, n_e, o_e))

    def __call__(self, data) -> SimpleNamespace:
        if (known := self.numbers(data)) is not None:
            sec, nanosec = _TIME.unpack_from(data, 4)
            _, names, position, velocity, effort = known
            return SimpleNamespace(
                header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec),
                                       frame_id=self._layout[2]),
                name=list(names), position=position, velocity=velocity, effort=effort)
        r = _Reader(memoryview(data))
        stamp = r.time()
        start = r.pos  # from here to the numbers: frame_id, names, the first array's length
        header = SimpleNamespace(stamp=stamp, frame_id=r.string())
        names = [r.string() for _ in range(r.u32())]
        spans, arrays = [], []
        for _ in range(3):
            a = r.doubles()
            off = r.pos - 8 * a.size
            spans.append((start, off, bytes(data[start:off])))
            arrays.append(a)
            start = r.pos
        if r.pos > len(data):
            raise ValueError('message shorter than its fields')
        self._layout = (len(data), spans, header.frame_id, tuple(names),
                        [(a.size, s[1]) for a, s in zip(arrays, spans)])
        return SimpleNamespace(header=header, name=names, position=arrays[0],
                               velocity=arrays[1], effort=arrays[2])


def _float64_multi_array(r: _Reader) -> SimpleNamespace:
    dims = []
    for _ in range(r.u32()):
        label = r.string()
        size, stride = r.u32(), r.u32()
        dims.append(SimpleNamespace(label=label, size=size, stride=stride))
    layout = SimpleNamespace(dim=dims, data_offset=r.u32())
    return SimpleNamespace(layout=layout, data=r.doubles())


def _one_dim_array(data) -> SimpleNamespace | None:
    """Read a Float64MultiArray of one dimension (every command) at once; None: another shape."""
    if len(data) < 12 or _U32.unpack_from(data, 4)[0] != 1:
        return None
    (length,) = _U32.unpack_from(data, 8)
    pos = 12 + length
    label = bytes(data[12:pos - 1]).decode()
    pos += -(pos - 4) % 4
    size, stride, offset, n = _SIZES.unpack_from(data, pos)
    pos += 16
    if n:
        pos += -(pos - 4) % 8
    values = np.frombuffer(data, _F8, n, pos)  # raises ValueError if the bytes are too few
    dim = SimpleNamespace(label=label, size=size, stride=stride)
    return SimpleNamespace(layout=SimpleNamespace(dim=[dim], data_offset=offset), data=values)


def _clock(r: _Reader) -> SimpleNamespace:
    return SimpleNamespace(clock=r.time())


DECODERS = {
    'sensor_msgs/msg/JointState': _JointStates,  # one per decoder: it keeps a layout
    'std_msgs/msg/Float64MultiArray': _float64_multi_array,
    'rosgraph_msgs/msg/Clock': _clock,
}


def decoder(type_name: str):
    """Return a fast decoder of ``type_name``'s CDR (None if there is none), see the module doc."""
    read = DECODERS.get(type_name)
    if read is None:
        return None
    if read is _JointStates:
        states = _JointStates()

        def decode_state(data):
            if bytes(data[:2]) != _CDR_LE:
                raise ValueError('not little-endian CDR')
            return states(data)

        decode_state.numbers = states.numbers  # the layout-cached numbers alone
        return decode_state

    def decode(data):
        if bytes(data[:2]) != _CDR_LE:
            raise ValueError('not little-endian CDR')
        r = _Reader(memoryview(data))
        msg = read(r)
        if r.pos > len(data):
            raise ValueError('message shorter than its fields')
        return msg

    if read is _float64_multi_array:

        def decode_array(data):
            msg = _one_dim_array(data) if bytes(data[:2]) == _CDR_LE else None
            return decode(data) if msg is None else msg

        return decode_array
    return decode


class TfEncoder:
    """
    tf2_msgs/msg/TFMessage of a fixed list of (parent, child) frames, as CDR bytes.

    ``encode(stamp_ns, poses)``: poses is one (x, y, z, qx, qy, qz, qw) per frame pair, in order.
    """

    def __init__(self, pairs):
        t = _Template()
        t.u32(len(pairs))
        self._stamps, self._poses = [], []
        for parent, child in pairs:
            self._stamps.append(t.hole(8, 4))  # header.stamp
            t.string(parent)
            t.string(child)
            self._poses.append(t.hole(56, 8))  # translation, rotation
        self._template = bytes(t.out)

    def encode(self, stamp_ns: int, poses) -> bytes:
        buf = bytearray(self._template)
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        for at in self._stamps:
            _TIME.pack_into(buf, at, sec, nanosec)
        for at, pose in zip(self._poses, poses):
            _POSE.pack_into(buf, at, *pose)
        return bytes(buf)


class _Template:
    """CDR bytes laid out once: fixed parts written, the places of the variable ones kept."""

    def __init__(self):
        self.out = bytearray(_CDR_LE + b'\x00\x00')

    def align(self, n: int) -> None:
        self.out.extend(b'\x00' * (-(len(self.out) - 4) % n))

    def u32(self, v: int) -> None:
        self.align(4)
        self.out.extend(_U32.pack(v))

    def string(self, s: str) -> None:
        b = s.encode() + b'\x00'
        self.u32(len(b))
        self.out.extend(b)

    def hole(self, size: int, align: int) -> int:
        """Leave ``size`` zero bytes aligned to ``align``; return where they start."""
        self.align(align)
        at = len(self.out)
        self.out.extend(b'\x00' * size)
        return at

    def doubles(self, n: int) -> int:
        """Write a sequence of n doubles' length and leave room for them; return where."""
        self.u32(n)
        return self.hole(8 * n, 8) if n else len(self.out)


class JointStateEncoder:
    """
    sensor_msgs/msg/JointState of fixed joint names, as CDR bytes (one template per field size).

    ``encode(stamp_ns, position, velocity, effort)``: float arrays (velocity or effort may be
    empty); the bytes rclpy's serializer makes of the same message (test_cdr).
    """

    def __init__(self, names, frame_id: str = ''):
        self._names, self._frame_id = list(names), frame_id
        self._layouts = {}

    def _layout(self, sizes):
        t = _Template()
        stamp = t.hole(8, 4)
        t.string(self._frame_id)
        t.u32(len(self._names))
        for name in self._names:
            t.string(name)
        at = [t.doubles(n) for n in sizes]
        layout = self._layouts[sizes] = (bytes(t.out), stamp, at, [_doubles(n) for n in sizes])
        return layout

    def encode(self, stamp_ns: int, position, velocity, effort) -> bytes:
        sizes = (len(position), len(velocity), len(effort))
        template, stamp, at, packs = self._layouts.get(sizes) or self._layout(sizes)
        buf = bytearray(template)
        _TIME.pack_into(buf, stamp, *divmod(int(stamp_ns), 1_000_000_000))
        (p, v, e), (sp, sv, se) = at, packs
        sp.pack_into(buf, p, *position)  # an empty one packs nothing
        sv.pack_into(buf, v, *velocity)
        se.pack_into(buf, e, *effort)
        return bytes(buf)


def encode_clock(stamp_ns: int) -> bytes:
    """Return rosgraph_msgs/msg/Clock at stamp_ns as CDR bytes."""
    return _CDR_LE + b'\x00\x00' + _TIME.pack(*divmod(int(stamp_ns), 1_000_000_000))


def encode_float64_multi_array(label: str, data) -> bytes:
    """Return std_msgs/msg/Float64MultiArray of one dimension (label, size = stride = n)."""
    text = label.encode()
    n = len(data)
    # dim count 1, the label (length with its NUL), padding to 4, size, stride, data_offset 0,
    # the data's length, padding to 8 (only before data), the data
    head = _CDR_LE + b'\x00\x00' + _U32.pack(1) + _U32.pack(len(text) + 1) + text + b'\x00'
    pad4 = -(len(head) - 4) % 4
    pad8 = -(len(head) + pad4 + 16 - 4) % 8 if n else 0
    return b''.join((head, _ZEROS[:pad4], _SIZES.pack(n, n, 0, n), _ZEROS[:pad8],
                     _doubles(n).pack(*data)))


_ZEROS = bytes(8)
_SIZES = struct.Struct('<4I')


class MarkerSpec(SimpleNamespace):
    """
    One visualization_msgs/Marker as encode_marker_array writes it: the fields a controller sets.

    ``pose``: (x, y, z, qx, qy, qz, qw); ``scale``: (x, y, z); ``color``: (r, g, b, a);
    ``lifetime``: (sec, nanosec); ``points``: an (n, 3) float array. Everything else a Marker has
    (per-point colors, texture, text, mesh) is empty.
    """

    def __init__(self, frame_id='', ns='', id=0, type=0, action=0,  # noqa: A002 - Marker's
                 pose=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0), scale=(1.0, 1.0, 1.0),
                 color=(0.0, 0.0, 0.0, 0.0), lifetime=(0, 0), points=None):
        super().__init__(frame_id=frame_id, ns=ns, id=id, type=type, action=action, pose=pose,
                         scale=scale, color=color, lifetime=lifetime,
                         points=np.empty((0, 3)) if points is None else points)


_MARKER_INTS = struct.Struct('<3i')  # id, type, action
_MARKER_SHAPE = struct.Struct('<10d4f')  # pose (position, orientation), scale; color (float32)
# After the points, a Marker's empty fields: colors [], texture_resource '', texture (stamp 0,
# frame_id '', format '', data []), uv_coordinates [], text '', mesh_resource '', mesh_file
# (filename '', data []), mesh_use_embedded_materials false. Nothing among them is aligned to 8,
# so from a 4-aligned offset they are always these bytes.
_MARKER_TAIL = (_U32.pack(0) + _U32.pack(1) + b'\x00\x00\x00\x00' + bytes(8)
                + (_U32.pack(1) + b'\x00\x00\x00\x00') * 2 + _U32.pack(0) + _U32.pack(0)
                + (_U32.pack(1) + b'\x00\x00\x00\x00') * 3 + _U32.pack(0) + b'\x00')


def encode_marker_array(stamp_ns: int, markers) -> bytes:
    """
    Return visualization_msgs/msg/MarkerArray of MarkerSpecs, all stamped stamp_ns, as CDR bytes.

    1 000 points take ~30 us here, ~2 ms as Point objects through rclpy.
    """
    out = bytearray(_CDR_LE + b'\x00\x00')

    def align(n):
        out.extend(_ZEROS[:-(len(out) - 4) % n])

    def string(s):
        b = s.encode() + b'\x00'
        align(4)
        out.extend(_U32.pack(len(b)))
        out.extend(b)

    stamp = _TIME.pack(*divmod(int(stamp_ns), 1_000_000_000))
    align(4)
    out.extend(_U32.pack(len(markers)))
    for m in markers:
        align(4)
        out.extend(stamp)
        string(m.frame_id)
        string(m.ns)
        align(4)
        out.extend(_MARKER_INTS.pack(m.id, m.type, m.action))
        align(8)
        out.extend(_MARKER_SHAPE.pack(*m.pose, *m.scale, *m.color))
        out.extend(_TIME.pack(*m.lifetime))
        out.extend(b'\x00')  # frame_locked
        points = np.ascontiguousarray(m.points, dtype=_F8)
        align(4)
        out.extend(_U32.pack(len(points)))
        if len(points):
            align(8)
            out.extend(points.tobytes())
        align(4)
        out.extend(_MARKER_TAIL)
    return bytes(out)


@functools.lru_cache(maxsize=64)
def _doubles(n: int) -> struct.Struct:
    return struct.Struct(f'<{n}d')
