"""
Damaged recordings (recording.Recording, runs.load, mcap_replay).

Damaged recordings (recording.Recording, runs.load, mcap_replay): whatever a file holds, reading it
never crashes and never decides what code runs; what is readable is kept, the rest is reported.
"""

import random
import warnings

from passive_compensation_ros.nodes.mcap_recorder import message_class
from passive_compensation_ros.nodes.mcap_replay import McapReplay
from passive_compensation_ros.nodes.parameters import ConfigError
from passive_compensation_ros.recording import runs
from passive_compensation_ros.recording.mcap import Recording
import pytest
from rclpy.parameter import Parameter
from rosutil import ros_context

COPIES = 300


@pytest.mark.slow
def test_300_bit_flipped_copies_never_crash_a_reader(fig6_recording, tmp_path):
    """
    300 bit-flipped copies never crash a reader.

    Before: 92 of 300 copies ended in a traceback (ZstdError, OverflowError, MemoryError). Each
    copy has one random bit flipped (seeded); reading it, resolving its types, decoding it for the
    analysis and (every 10th) starting mcap_replay on it end in data or a one-line error, nothing
    else.
    """
    good = fig6_recording[0].read_bytes()
    n_good = len(Recording(str(fig6_recording[0])).messages)
    rng = random.Random(20041)
    damaged = kept = 0
    for i in range(COPIES):
        data = bytearray(good)
        bit = rng.randrange(8 * len(data))
        data[bit // 8] ^= 1 << (bit % 8)
        path = tmp_path / f'flip{i}.mcap'
        path.write_bytes(bytes(data))
        rec = Recording(str(path))
        damaged += not rec.complete
        kept += len(rec.messages)
        for cid in rec.channels:
            try:
                message_class(rec.type_name(cid))
            except LookupError:
                pass
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', runs.TruncatedRecording)
            run = runs.load(str(path))
        assert run.complete or run.problem
        if i % 10 == 0:
            with ros_context() as (ctx, ex, nodes):
                try:
                    node = McapReplay(
                        context=ctx, parameter_overrides=[Parameter('path', value=str(path))]
                    )
                    nodes.append(node)
                except ConfigError:
                    pass
    # Most single flips land in message bytes a CRC catches (the chunk is skipped) or change
    # nothing that matters; the readable part is kept: on average most of the messages of each
    # copy.
    assert damaged > 0 and kept > 0.5 * COPIES * n_good


@pytest.mark.parametrize(
    'name',
    [
        'this/msg/X',
        'std_msgs/msg/__name__',
        '',
        'os/msg/System',
        'std_msgs/msg/NoSuchType',
        '../../etc/msg/Passwd',
    ],
)
def test_a_schema_name_never_chooses_what_is_imported(name, capsys):
    """Before: the schema name 'this/msg/X' imported the module 'this' (it printed its Zen)."""
    with pytest.raises(LookupError):
        message_class(name)
    assert 'Zen of Python' not in capsys.readouterr().out


def test_installed_types_resolve():
    from sensor_msgs.msg import JointState

    assert message_class('sensor_msgs/msg/JointState') is JointState


def test_damaged_metadata_is_said_not_a_crash(fig6_recording, tmp_path):
    """
    A metadata value that no longer parses is left out, with the reason.

    Metadata records carry no CRC of their own: a flipped bit in the recorded analysis section (a
    YAML list) ended in a yaml ParserError from runs.load (found by the 300-copy test above).
    """
    data = fig6_recording[0].read_bytes()
    text = b'[5.0, 10.0, 18.0, 20.0]'
    assert data.count(text) == 1
    path = tmp_path / 'damaged.mcap'
    path.write_bytes(data.replace(text, text[:-1] + b' '))
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', runs.TruncatedRecording)
        run = runs.load(str(path))
    assert not run.complete and 'parameters/analysis:spread_windows' in run.problem
    assert 'spread_windows' not in run.analysis and run.parameters['robot_sim']
