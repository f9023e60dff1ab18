"""
mcap_replay: publish the messages of an MCAP file back on their topics.

The recorded timing (log_time) is scaled by ``rate``; messages go out raw (the recorded CDR
bytes, nothing re-encoded).

Options: ``topics`` selects (default: all but /parameter_events), ``remap`` renames ("from:=to";
the standard ``-r`` remapping works too), ``publish_clock`` publishes /clock from the recording's
time (and then does not replay the recorded /clock), ``loop`` starts over at the end. A truncated
or corrupt file replays what is readable, after a warning.
"""

from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
import yaml

from .mcap_recorder import message_class
from .parameters import (
    check_no_unknown_parameters,
    ConfigError,
    declare_from_schema,
    enforce_declared_ranges,
    value,
)
from .runtime import print_help, run, wants_help
from .wire import ns_to_stamp
from ..recording.mcap import Recording

MAX_BURST = 8


def _offered_qos(metadata: dict) -> QoSProfile:
    """Return the first recorded offer (reliability, durability, depth), else reliable/volatile."""
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
    try:
        offers = yaml.safe_load(metadata.get('offered_qos_profiles', '') or '[]') or []
        if offers:
            o = offers[0]
            qos.depth = max(int(o.get('depth', 10)), 10)
            if o.get('reliability') == 'best_effort':
                qos.reliability = ReliabilityPolicy.BEST_EFFORT
            if o.get('durability') == 'transient_local':
                qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    except (yaml.YAMLError, AttributeError, TypeError, ValueError):
        pass
    return qos


class McapReplay(Node):

    def __init__(self, **kwargs):
        super().__init__('mcap_replay', **kwargs)
        declare_from_schema(self, 'mcap_replay')
        check_no_unknown_parameters(self)
        enforce_declared_ranges(self)
        self.rate = value(self, 'rate')
        try:
            rec = Recording(value(self, 'path'))
        except FileNotFoundError as exc:
            raise ConfigError(str(exc)) from None
        if not rec.complete:
            lost = f', {rec.lost} message(s) lost' if rec.lost else ''
            self.get_logger().warning(
                f'{rec.path} is truncated or corrupt ({rec.problem}{lost}): replaying the '
                f'{len(rec.messages)} readable messages'
            )
        self.publish_clock = value(self, 'publish_clock')
        self.publishers_by_channel = self._replay_publishers(rec)
        self.messages = [m for m in rec.messages if m.channel_id in self.publishers_by_channel]
        if not self.messages:
            raise ConfigError(
                f'{rec.path}: nothing to replay (topics '
                f'{sorted(c.topic for c in rec.channels.values())})'
            )
        self.clock_pub = self.create_publisher(Clock, '/clock', 10) if self.publish_clock else None
        self.clock = Clock()
        self.times = self._replay_times()  # log times with the gaps no one would wait for cut
        self.t0_log = self.times[0]
        self.index = 0
        self.published = 0
        self.loops = 0
        self.finished = Future()
        self.t0_wall = time.monotonic() + value(self, 'start_delay')
        self.create_timer(0.001, self._tick)
        self.get_logger().info(
            f'replaying {len(self.messages)} messages on '
            f'{sorted(p.topic_name for p in self.publishers_by_channel.values())} at rate '
            f'{self.rate:g}'
        )

    def _replay_publishers(self, rec) -> dict:
        """Return {channel id: publisher} of the recording's topics to replay (remapped)."""
        remap = {}
        for rule in value(self, 'remap'):
            src, sep, dst = rule.partition(':=')
            if not sep or not src or not dst:
                raise ConfigError(f"parameter 'remap': '{rule}' is not 'from:=to'")
            remap[src if src.startswith('/') else '/' + src] = dst
        wanted = value(self, 'topics')
        wanted = {t if t.startswith('/') else '/' + t for t in wanted}
        publishers = {}
        for cid, ch in rec.channels.items():
            topic = ch.topic
            if (wanted and topic not in wanted) or (not wanted and topic == '/parameter_events'):
                continue
            if self.publish_clock and topic == '/clock':
                continue
            try:
                cls = message_class(rec.type_name(cid))
            except LookupError as exc:
                self.get_logger().warning(f'not replaying {topic!r}: {exc}')
                continue
            publishers[cid] = self.create_publisher(
                cls, remap.get(topic, topic), _offered_qos(ch.metadata)
            )
        return publishers

    def _replay_times(self) -> list:
        """
        Return when each message is due [ns of the log], gaps over MAX_GAP_NS cut to one period.

        A recording with a 2^63 ns gap made the replay wait silently for ever; such gaps are now
        said once and replayed without the wait (the /clock stamps stay as recorded).
        """
        times, cut, longest, at = [], 0, 0, 0
        prev = self.messages[0].log_time
        for m in self.messages:
            gap = m.log_time - prev
            if gap > MAX_GAP_NS:
                cut, longest, at = cut + gap - 1_000_000, max(longest, gap), at or prev
            times.append(m.log_time - cut)
            prev = m.log_time
        if cut:
            self.get_logger().warning(
                f'the recording has gaps longer than {MAX_GAP_NS * 1e-9:g} s (the longest '
                f'{longest * 1e-9:.6g} s, the first at t = {at * 1e-9:.6f} s): replayed without '
                'waiting for them'
            )
        return times

    def _tick(self):
        if self.finished.done():
            return
        now = time.monotonic()
        if now < self.t0_wall:
            return
        due = self.t0_log + (now - self.t0_wall) * self.rate * 1e9
        # Publish what is due, in recorded order, at most MAX_BURST per tick: a late tick must not
        # flood subscribers past their queue depth (10 is common). A replay that cannot keep up
        # runs late.
        burst = 0
        while (
            self.index < len(self.messages)
            and self.times[self.index] <= due
            and burst < MAX_BURST
        ):
            burst += 1
            m = self.messages[self.index]
            if self.clock_pub is not None:
                ns_to_stamp(m.log_time, self.clock.clock)
                self.clock_pub.publish(self.clock)
            self.publishers_by_channel[m.channel_id].publish(m.data)
            self.index += 1
            self.published += 1
        if self.index >= len(self.messages):
            if value(self, 'loop'):
                self.loops += 1
                self.index = 0
                self.t0_wall = now
            else:
                self.get_logger().info(f'replayed {self.published} messages')
                self.finished.set_result(True)


#: A gap in a recording longer than this [ns of the log] is replayed without the wait.
MAX_GAP_NS = 60_000_000_000

RECOVER_USAGE = (
    'usage: mcap_replay --recover IN.mcap OUT.mcap  (write the readable part of IN as a complete '
    'file OUT; no ROS)'
)


def recover_main(argv) -> int:
    """
    Write the readable part of a recording as a complete file (mcap_replay --recover).

    ``mcap_replay --recover IN OUT``: write the readable part of IN as a complete file OUT (no
    ROS).
    """
    from ..recording.mcap import recover

    if len(argv) != 2:
        print(RECOVER_USAGE, file=sys.stderr)
        return 2
    src, dst = argv
    try:
        n, problem = recover(src, dst)
    except (OSError, ValueError) as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    print(
        f'{dst}: {n} messages recovered from {src}'
        + (f' ({problem})' if problem else ' (it was complete)')
    )
    return 0


def main(args=None):
    argv = sys.argv[1:] if args is None else list(args)
    if wants_help(['mcap_replay', *argv]):
        raise SystemExit(print_help('mcap_replay', __doc__, RECOVER_USAGE))
    if '--recover' in argv:
        i = argv.index('--recover')
        raise SystemExit(recover_main(argv[i:][1:]))
    raise SystemExit(run(McapReplay, args))


if __name__ == '__main__':
    main()
