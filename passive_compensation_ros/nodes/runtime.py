"""Running a node: the executor, an isolated graph, the console-script runner, scheduling."""

from __future__ import annotations

import contextlib
import gc
import os
import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException

from .parameters import ConfigError
from .. import realtime
from ..params import schema as parameter_schema


def make_executor(context=None):
    """
    Make the executor (the one place it is chosen).

    EventsExecutor ran a two-node ping-pong ~7x faster than SingleThreadedExecutor here; set
    PCR_EXECUTOR=single to compare.
    """
    if os.environ.get('PCR_EXECUTOR', 'events') == 'single':
        return rclpy.executors.SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


@contextlib.contextmanager
def isolated_graph(domain_id: int):
    """
    Yield an rclpy context of its own on ``domain_id`` and its executor.

    Yields (context, executor, nodes): the nodes appended to the list are closed (a recorder
    finalises its file, also after an error), removed and destroyed on exit, then the context
    is shut down.
    """
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    executor = make_executor(ctx)
    nodes = []
    try:
        yield ctx, executor, nodes
    finally:
        for n in nodes:
            close = getattr(n, 'close', None)
            if close is not None:
                close()
            executor.remove_node(n)
            n.destroy_node()
        executor.shutdown()
        ctx.try_shutdown()


def freeze_heap() -> None:
    """
    Move everything built so far out of the garbage collector's view.

    Everything built before a loop (modules, models, nodes) outlives it: move it out of the garbage
    collector's view, so that a full collection during the loop scans only what the loop allocates
    (~7 ms for the ~34 000 objects of a node process here otherwise: the latency tail of a 1 kHz
    loop).
    """
    gc.collect()
    gc.freeze()


@contextlib.contextmanager
def frozen_heap():
    """freeze_heap() for the duration of a loop in a longer-lived process."""
    freeze_heap()
    try:
        yield
    finally:
        gc.unfreeze()


class LogSummary:
    """
    Log a repeated event at most once per ``period`` seconds per kind, counting the rest.

    rclpy's own throttled logger cost 0.5-0.7 ms per call here even when the line is suppressed: a
    rogue publishing junk at 1 kHz stalled robot_sim for seconds. This costs a dict lookup and a
    clock read per event; the line that is logged says how many it stands for.
    """

    def __init__(self, logger, period: float = 1.0):
        self.logger, self.period = logger, period
        self._next, self._count = {}, {}

    def __call__(self, level: str, kind: str, text: str) -> None:
        now = time.monotonic()
        count = self._count.get(kind, 0) + 1
        if now < self._next.get(kind, 0.0):
            self._count[kind] = count
            return
        self._next[kind], self._count[kind] = now + self.period, 0
        more = f' ({count - 1} more like it in the last {self.period:g} s)' if count > 1 else ''
        # One call line per severity: rclpy keys its logger's state by the calling line and
        # raises 'Logger severity cannot be changed between calls' if one line logs two levels.
        if level == 'error':
            self.logger.error(text + more)
        elif level == 'warning':
            self.logger.warning(text + more)
        else:
            self.logger.info(text + more)


def short(text: str, limit: int = 500) -> str:
    """
    Keep a log line a line.

    A refused message's contents are cut (a 1e6-name message was echoed into one 10.9 MB line).
    """
    return (
        text if len(text) <= limit else f'{text[:limit]}... ({len(text) - limit} more characters)'
    )


# ---------------------------------------------------------------------- console scripts
@contextlib.contextmanager
def stop_signals():
    """
    Stop on SIGINT and SIGTERM cleanly.

    SIGINT and SIGTERM only set a flag (the yielded list gets the signal's name) while the block
    runs: the loop that checks it ends, then everything is closed in order. rclpy's own handler
    shuts the context down from the signal, under callbacks still running: 'publisher's context is
    invalid', FATAL 'Exception in timers callback', 'Unable to convert call argument' on Ctrl-C.
    """
    stop = []
    handler = lambda signum, _frame: stop.append(signal.Signals(signum).name)  # noqa: E731
    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def wants_help(argv) -> bool:
    """Tell whether a command line asks for help (-h or --help, also after --ros-args)."""
    return any(a in ('-h', '--help') for a in list(argv)[1:])


def print_help(schema: str, doc: str | None, extra: str = '') -> int:
    """Print a node's --help from its module docstring and parameter schema; return 0."""
    summary = (doc or '').strip().split('\n\n')
    text = '\n\n'.join(p for p in summary[:2] if p) + (f'\n\n{extra}' if extra else '')
    print(parameter_schema.help_text(schema, text))
    return 0


def run(node_factory, args=None, schema: str | None = None, doc: str | None = None) -> int:
    """
    Start a node from its console script and spin until it is done, SIGINT/SIGTERM, or shutdown.

    A ConfigError prints one clear line and exits 2 (no traceback); a stop signal exits 0.
    ``-h``/``--help`` prints the node's parameters from ``schema`` and starts nothing.
    """
    if schema is not None and wants_help(sys.argv if args is None else args):
        return print_help(schema, doc)
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.signals import SignalHandlerOptions

    # Before rclpy.init: DDS's threads, the executor's and a sim's loop thread inherit it.
    sched = scheduling_from_command_line(schema, sys.argv if args is None else args)
    with stop_signals() as stop:
        try:
            rclpy.init(
                args=args if args is not None else sys.argv,
                signal_handler_options=SignalHandlerOptions.NO,
            )
        except _rclpy.RCLError as exc:  # e.g. a --params-file that is missing or not valid YAML
            print(
                f'[ERROR] cannot start: {str(exc).replace("failed to initialize rcl: ", "")}',
                file=sys.stderr,
            )
            return 2
        node = None
        try:
            try:
                node = node_factory()
            except ConfigError as exc:
                print(f'[ERROR] {exc}', file=sys.stderr)
                return 2
            if sched is not None:
                report_scheduling(node, sched)
            executor = make_executor()
            executor.add_node(node)
            freeze_heap()  # for the life of the process
            done = getattr(node, 'finished', None)
            # spin_once in a loop rather than spin_until_future_complete: the latter hung with the
            # EventsExecutor across processes here, and a short timeout keeps the stop flag
            # responsive.
            while rclpy.ok() and not stop and not (done is not None and done.done()):
                executor.spin_once(timeout_sec=0.1)
            if stop and node is not None:
                node.get_logger().info(f'{stop[0]}: stopping')
            return 1 if getattr(node, 'failed', None) else 0
        except ExternalShutdownException:
            return 0
        finally:
            if node is not None:
                close = getattr(node, 'close', None)
                if close is not None:
                    close()
                node.destroy_node()
            if rclpy.ok():
                rclpy.shutdown()


def scheduling_from_command_line(schema: str | None, argv) -> realtime.Scheduling | None:
    """
    Apply the real-time scheduling a node's command line asks for (thread_priority, ...).

    None where the node has no such parameters, where a value is not one the node will accept
    (it then refuses it itself, naming it), or for robot_sim in lockstep (no deadline to keep).
    """
    specs = parameter_schema.node_schema(schema) if schema else {}
    if 'thread_priority' not in specs:
        return None
    names = realtime.NAMES + (('mode',) if 'mode' in specs else ())
    wanted = realtime.requested(argv, schema, {n: specs[n].default for n in names})
    prio, lock, cpus = (wanted[n] for n in realtime.NAMES)
    typed = (
        isinstance(prio, int) and not isinstance(prio, bool) and isinstance(lock, bool)
        and isinstance(cpus, list) and all(type(c) is int for c in cpus)
    )
    if not typed or any(specs[n].problem(wanted[n]) for n in realtime.NAMES):
        return None
    if wanted.get('mode') == 'lockstep':
        return None
    return realtime.apply(wanted['thread_priority'], wanted['lock_memory'], wanted['cpu_affinity'])


def report_scheduling(node, sched: realtime.Scheduling) -> None:
    """
    Log what scheduling the node got: one info line, or one warning that names the fix.

    At SCHED_FIFO, a warning for each kernel setting that works against it (kernel_risks).
    """
    if sched.problems:
        node.get_logger().warning(
            f'real-time scheduling not obtained ({"; ".join(sched.problems)}): running with '
            f'{sched.describe()}. To get it: {realtime.FIX}; or set thread_priority: 0 and '
            'lock_memory: false to run without'
        )
    else:
        node.get_logger().info(f'scheduling: {sched.describe()}')
    for risk in sched.risks:
        node.get_logger().warning(risk)


def thread_priority() -> int:
    """Return the SCHED_FIFO/RR priority of the calling thread (0: a normal policy)."""
    try:
        if os.sched_getscheduler(0) in (os.SCHED_FIFO, os.SCHED_RR):
            return os.sched_getparam(0).sched_priority
    except (OSError, AttributeError):
        pass
    return 0
