r"""
rosbag2-compatible MCAP files, the ROS-free part.

What rosbag2 Jazzy's MCAP storage plugin writes:

- Header profile ``ros2``; one Schema per type: name ``pkg/msg/Type``, encoding ``ros2msg``, data =
  the root .msg text verbatim, then each dependency once, depth-first in sorted order, each
  preceded by "\\n" + 80 "=" + "\\nMSG: pkg/Type\\n" (rosbag2_cpp
  LocalMessageDefinitionSource::get_full_text).
- Channels: message encoding ``cdr``, metadata ``offered_qos_profiles`` (YAML list with every key,
  policies as strings, rosbag2 metadata version >= 9) and ``topic_type_hash`` where known.
- Messages: CDR bytes as received, ``log_time`` / ``publish_time`` in ns.
- Chunked, zstd-compressed, Statistics + indexes + summary on finish (``ros2 bag info`` needs
  Statistics).
- Written unbuffered, so that after a hard kill every completed chunk is on disk.
"""

from __future__ import annotations

import os
import re

from mcap.writer import CompressionType, Writer

from .. import __version__
from ..model.resources import msg_share_directories

SEPARATOR = '=' * 80
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = {
    'bool',
    'byte',
    'char',
    'float32',
    'float64',
    'int8',
    'uint8',
    'int16',
    'uint16',
    'int32',
    'uint32',
    'int64',
    'uint64',
    'string',
    'wstring',
}
#: rmw's RMW_DURATION_INFINITE as rosbag2 serializes it (sec, nsec).
INFINITE = {'sec': 9223372036, 'nsec': 854775807}


#: Definitions of types no PyPI wheel ships, as ROS 2 Jazzy defines them (tf2_msgs TFMessage.msg).
KNOWN_DEFINITIONS = {'tf2_msgs/TFMessage': 'geometry_msgs/TransformStamped[] transforms\n'}


def _msg_text(type_name: str) -> str:
    pkg, _, name = type_name.replace('/msg/', '/').partition('/')
    for share in msg_share_directories():
        path = os.path.join(share, pkg, 'msg', f'{name}.msg')
        if os.path.isfile(path):
            with open(path, encoding='utf-8') as f:
                return f.read()
    if f'{pkg}/{name}' in KNOWN_DEFINITIONS:
        return KNOWN_DEFINITIONS[f'{pkg}/{name}']
    raise FileNotFoundError(f'no .msg definition for {type_name} under {msg_share_directories()}')


def _dependencies(text: str, package: str):
    deps = set()
    for m in _MSG_FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in _PRIMITIVES:
            continue
        deps.add(t if '/' in t else f'{package}/{t}')
    return sorted(deps)


def message_definition(type_name: str) -> str:
    """Full ros2msg definition text of ``pkg/msg/Type`` as rosbag2 Jazzy stores it."""
    seen = set()

    def text_of(t: str) -> str:
        body = _msg_text(t)
        out = body
        for dep in _dependencies(body, t.partition('/')[0]):
            if dep not in seen:
                seen.add(dep)
                out += f'\n{SEPARATOR}\nMSG: {dep}\n' + text_of(dep)
        return out

    return text_of(type_name)


def _duration(ns: int) -> dict:
    if ns >= 2**63 - 1 or ns < 0:
        return dict(INFINITE)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_yaml(profiles) -> str:
    """Return ``offered_qos_profiles`` of rclpy QoSProfiles: each key rosbag2 parses, as text."""
    import yaml

    def name(policy):
        return policy.name.lower()

    out = []
    for p in profiles:
        out.append(
            {
                'history': name(p.history),
                'depth': int(p.depth),
                'reliability': name(p.reliability),
                'durability': name(p.durability),
                'deadline': _duration(p.deadline.nanoseconds),
                'lifespan': _duration(p.lifespan.nanoseconds),
                'liveliness': name(p.liveliness),
                'liveliness_lease_duration': _duration(p.liveliness_lease_duration.nanoseconds),
                'avoid_ros_namespace_conventions': bool(p.avoid_ros_namespace_conventions),
            }
        )
    return yaml.safe_dump(out, sort_keys=False)


class _Sink:
    """
    A file that hands every write to the OS at once.

    No user-space buffer: after a SIGKILL the file holds every record written so far. (mcap's
    Writer would wrap a raw file in a BufferedWriter.)
    """

    def __init__(self, path: str):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self._fd >= 0:
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = -1


class BagWriter:
    """An MCAP file in the layout above. Not thread-safe; one writer per file."""

    def __init__(self, path: str, *, chunk_size: int = 256 * 1024, compression: str = 'zstd'):
        comp = {
            'zstd': CompressionType.ZSTD,
            'lz4': CompressionType.LZ4,
            'none': CompressionType.NONE,
        }
        if compression not in comp:
            raise ValueError(f"compression must be one of {sorted(comp)}, got '{compression}'")
        directory = os.path.dirname(os.path.abspath(path))
        try:
            os.makedirs(directory, exist_ok=True)
            # Unbuffered: each record goes to the OS as it is written, so a SIGKILL loses at most
            # the chunk being filled, never a completed one.
            self._file = _Sink(path)
        except OSError as exc:
            raise OSError(f'cannot write MCAP file {path}: {exc.strerror or exc}') from None
        self.path = path
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=comp[compression])
        self._writer.start(
            profile='ros2', library=f'passive_compensation_ros {__version__} (mcap-python)'
        )
        self._schemas = {}
        self._channels = {}
        self._sequence = {}
        self.count = 0
        self.closed = False

    def channel(self, topic: str, type_name: str, offered_qos=(), type_hash: str = '') -> int:
        key = (topic, type_name)
        if key in self._channels:
            return self._channels[key]
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg', data=message_definition(type_name).encode()
            )
        metadata = {'offered_qos_profiles': qos_yaml(offered_qos) if offered_qos else ''}
        if type_hash:
            metadata['topic_type_hash'] = type_hash
        cid = self._writer.register_channel(
            topic=topic,
            message_encoding='cdr',
            schema_id=self._schemas[type_name],
            metadata=metadata,
        )
        self._channels[key] = cid
        self._sequence[cid] = 0
        return cid

    def write(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        self._sequence[channel_id] += 1
        self._writer.add_message(
            channel_id=channel_id,
            log_time=int(log_time_ns),
            data=bytes(data),
            publish_time=int(publish_time_ns),
            sequence=self._sequence[channel_id],
        )
        self.count += 1

    def messages_on(self, topic: str) -> int:
        return sum(self._sequence[cid] for (t, _), cid in self._channels.items() if t == topic)

    def metadata(self, name: str, data: dict) -> None:
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def close(self) -> None:
        """Write the summary (Statistics, indexes) and close; safe to call twice."""
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()


def recover(src: str, dst: str) -> tuple[int, str]:
    """
    Rewrite what is readable of ``src`` into ``dst``, a complete MCAP file.

    ``src``: a recording cut short by SIGKILL or a full disk, or a damaged one. ``dst`` has a
    summary, statistics and end magic, so that the official reader and rosbags open it: schemas,
    channels, metadata and every readable message, in log-time order. Returns (messages written,
    what was wrong with ``src``, '' if nothing).
    """
    rec = Recording(src)
    if os.path.abspath(src) == os.path.abspath(dst):
        raise ValueError('recover writes a new file: give another output path')
    try:
        return _rewrite(rec, dst)
    except OSError as exc:  # a full disk: name the file (the bare error named none)
        raise OSError(f'cannot write {dst}: {exc.strerror or exc}') from None


def _rewrite(rec, dst: str) -> tuple[int, str]:
    with open(dst, 'wb') as f:
        writer = Writer(f, compression=CompressionType.ZSTD)
        writer.start(
            profile='ros2',
            library=f'passive_compensation_ros {__version__} (mcap-python, recovered)',
        )
        schema_ids = {
            sid: writer.register_schema(s.name, s.encoding, s.data)
            for sid, s in rec.schemas.items()
        }
        channel_ids = {}
        for cid, ch in rec.channels.items():
            channel_ids[cid] = writer.register_channel(
                ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0), dict(ch.metadata)
            )
        n = 0
        for m in rec.messages:
            if m.channel_id in channel_ids:
                writer.add_message(
                    channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence
                )
                n += 1
        for name, data in rec.metadata.items():
            writer.add_metadata(name, data)
        writer.finish()
    return n, rec.problem


class Recording:
    """
    Yield every record of an MCAP file, read front to back.

    Every record of an MCAP file, read front to back, so that a truncated file (hard kill) or a
    corrupt one yields what precedes the damage: ``complete`` False and ``problem`` the reason.
    """

    def __init__(self, path: str):
        from mcap.records import Chunk
        from mcap.stream_reader import StreamReader

        if not os.path.isfile(path):
            raise FileNotFoundError(f'recording not found: {path}')
        self.path = path
        self.schemas = {}  # id -> Schema
        self.channels = {}  # id -> Channel
        self.messages = []  # Message records in file order
        self.metadata = {}  # name -> dict
        self.complete = False
        self.problem = ''
        # (chunk start time [ns], end time [ns], why) of the chunks that did not decode
        self.skipped = []
        self.expected = None  # the message count the file's statistics give, if they could be read
        try:
            with open(path, 'rb') as f:
                size = os.fstat(f.fileno()).st_size
                # record_size_limit: a flipped length field must not ask for more bytes than the
                # file has.
                for record in StreamReader(
                    f,
                    skip_magic=False,
                    emit_chunks=True,
                    validate_crcs=True,
                    record_size_limit=size,
                ).records:
                    if isinstance(record, Chunk):
                        self._chunk(record)
                    else:
                        self._record(record)
            self.complete = not self.skipped
            if self.skipped:
                self.problem = (
                    f'{len(self.skipped)} corrupt chunk(s) skipped: {self.skipped[0][2]}'
                )
        except Exception as exc:  # noqa: BLE001 - whatever a damaged file makes the reader raise
            # (McapError, EOFError, struct.error, zstd/lz4 errors, MemoryError, OverflowError,
            # ...): the records before the damage are kept, and the file is reported incomplete,
            # never a crash.
            self.problem = f'{type(exc).__name__}: {exc}' if str(exc) else type(exc).__name__
        # A chunk that was only partly written is dropped whole by the reader: messages are in
        # completed chunks only. Keep log-time order (chunks are, records inside may not be).
        self.messages.sort(key=lambda m: m.log_time)

    @property
    def lost(self) -> int | None:
        """Return the messages the file says it holds that could not be read (None: unknown)."""
        return None if self.expected is None else max(0, self.expected - len(self.messages))

    def _chunk(self, chunk) -> None:
        from mcap.stream_reader import breakup_chunk

        try:
            records = list(breakup_chunk(chunk, validate_crc=True))
        except Exception as exc:  # noqa: BLE001 - a corrupt chunk: skip it, say so, read on
            self.skipped.append(
                (
                    chunk.message_start_time,
                    chunk.message_end_time,
                    f'{type(exc).__name__}: {exc}' if str(exc) else type(exc).__name__,
                )
            )
            return
        for r in records:
            self._record(r)

    def _record(self, record) -> None:
        from mcap.records import Channel, Message, Metadata, Schema, Statistics

        if isinstance(record, Message):
            self.messages.append(record)
        elif isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
        elif isinstance(record, Metadata):
            self.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Statistics):
            self.expected = record.message_count

    def topic(self, channel_id: int) -> str:
        return self.channels[channel_id].topic

    def type_name(self, channel_id: int) -> str:
        ch = self.channels[channel_id]
        return self.schemas[ch.schema_id].name if ch.schema_id in self.schemas else ''
