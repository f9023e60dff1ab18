"""
What the node shells share.

Parameter declaration, the robot model from parameters, the executor,
QoS, message checks, and the console-script runner. Everything here translates between ROS and the
ROS-free core; no control math.
"""

from __future__ import annotations

from array import array
import contextlib
import gc
import os
import signal
import sys
import time

import numpy as np
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .. import realtime
from ..model.robot import RobotModel
from ..params import build, schema as parameter_schema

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


class ConfigError(Exception):
    """A start-up parameter or file is wrong; the message names it. Nodes exit with status 2."""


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


# ---------------------------------------------------------------------- parameters
_TYPE_OF_DEFAULT = {
    bool: Parameter.Type.BOOL,
    int: Parameter.Type.INTEGER,
    float: Parameter.Type.DOUBLE,
    str: Parameter.Type.STRING,
}


def declare(
    node,
    name: str,
    default,
    description: str,
    *,
    read_only: bool = False,
    constraints: str = '',
    array_of=None,
    value_range=None,
):
    """
    Declare a statically typed parameter.

    An integer in YAML where a double is expected (``beta: 2``, ``w: [1, -2]``) is accepted as
    the double it means; any other type mismatch is a ConfigError that names the parameter.
    ``value_range`` (low, high), inclusive, becomes rclpy's FloatingPointRange or IntegerRange.
    """
    if array_of is not None:
        ptype = {
            float: Parameter.Type.DOUBLE_ARRAY,
            str: Parameter.Type.STRING_ARRAY,
            int: Parameter.Type.INTEGER_ARRAY,
        }[array_of]
    else:
        ptype = _TYPE_OF_DEFAULT[type(default)]
    desc = ParameterDescriptor(
        description=description, read_only=read_only, additional_constraints=constraints
    )
    if value_range is not None:
        _set_range(desc, ptype, *value_range)
    overrides = node._parameter_overrides
    empty = _normalize_override(overrides, name, ptype, array_of is not None) or (
        array_of is not None and name not in overrides and not default
    )
    try:
        if empty:
            # rclpy infers [] as a byte array (`ros2 param get` says "Byte values are: []") and
            # its API declares no typed empty value: declare the type, then give it the value.
            overrides.pop(name, None)
            node.declare_parameter(name, ptype, desc)
            node._parameters[name] = Parameter(name, ptype, [])
        elif name in overrides:
            node.declare_parameter(name, ptype, desc)  # the override's value, of this type
        else:
            node.declare_parameter(name, default, desc)
    except InvalidParameterTypeException:
        got = overrides.get(name)
        raise ConfigError(
            f"parameter '{name}' must be of type {ptype.name.lower()}, got "
            f'{got.type_.name.lower() if got is not None else "?"} '
            f'{got.value if got is not None else ""!r}'
        ) from None
    except InvalidParameterValueException:
        got = overrides.get(name)
        raise ConfigError(
            f"parameter '{name}' must be {constraints}, got {got.value if got else default!r}"
        ) from None


def _normalize_override(overrides: dict, name: str, ptype, is_array: bool) -> bool:
    """
    Make an override of ``name`` the type it means; return whether it is an empty array.

    An integer where a double is expected is that double. ``-p name:=[]`` (or ``name: []`` in
    YAML) arrives untyped (NOT_SET) or as an empty byte array: for an array parameter that is the
    empty list, whatever its default.
    """
    ov = overrides.get(name)
    if ov is None:
        return False
    if ptype == Parameter.Type.DOUBLE and ov.type_ == Parameter.Type.INTEGER:
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(ov.value))
    elif ptype == Parameter.Type.DOUBLE_ARRAY and ov.type_ == Parameter.Type.INTEGER_ARRAY:
        values = [float(x) for x in ov.value]
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE_ARRAY, values)
    return is_array and (
        ov.type_ == Parameter.Type.NOT_SET
        or (isinstance(ov.value, (list, tuple)) or hasattr(ov.value, 'tolist'))
        and len(ov.value) == 0
    )


def _set_range(desc, ptype, low: float, high: float) -> None:
    if ptype == Parameter.Type.DOUBLE:
        desc.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
    elif ptype == Parameter.Type.INTEGER:
        desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]


def declare_from_schema(node, schema: str) -> None:
    """
    Declare every parameter of a node's schema (parameter_schema), in its order.

    The schema's validators are then what check_declared_ranges and guard_declared_ranges
    enforce; ``schema`` names the file set, not the node (a node may be renamed).
    """
    specs = parameter_schema.node_schema(schema)
    node.parameter_schema = specs
    for spec in specs.values():
        declare(
            node,
            spec.name,
            spec.default,
            spec.description,
            read_only=spec.read_only,
            constraints=spec.constraints,
            array_of=spec.element_type if spec.is_array else None,
            value_range=spec.inclusive_range,
        )


def _range_problems(node, params) -> str | None:
    """Say why one of ``params`` breaks the node's schema (declare_from_schema), or return None."""
    schema = node.parameter_schema
    for p in params:
        spec = schema.get(p.name)  # rclpy's own (use_sim_time, ...) have no schema entry
        why = spec.problem(p.value) if spec is not None else None
        if why:
            return why
    return None


def check_declared_ranges(node) -> None:
    """Check every declared parameter against its constraints at start-up (a ConfigError)."""
    why = _range_problems(node, [node.get_parameter(n) for n in node._parameters])
    if why:
        raise ConfigError(why)


def guard_declared_ranges(node) -> None:
    """
    Refuse every later set outside the declared constraints, with the reason.

    The refusal comes before the node's own callback sees the set: rclpy runs the last registered
    callback first, so call this after the node added its own.
    """

    def on_set(params):
        why = _range_problems(node, params)
        return SetParametersResult(successful=why is None, reason=why or '')

    node.add_on_set_parameters_callback(on_set)


def enforce_declared_ranges(node) -> None:
    """Check and guard the declared ranges, for a node without a parameter callback of its own."""
    check_declared_ranges(node)
    guard_declared_ranges(node)


def value(node, name: str):
    """Return a parameter's value, arrays as lists."""
    v = node.get_parameter(name).value
    return list(v) if isinstance(v, (list, tuple)) or hasattr(v, 'tolist') else v


def check_no_unknown_parameters(node) -> None:
    """Refuse overrides of undeclared names (rclpy ignores them; a YAML typo should not be)."""
    overrides = getattr(node, '_parameter_overrides', {})
    unknown = sorted(n for n in overrides if not node.has_parameter(n))
    if unknown:
        raise ConfigError(
            f"unknown parameter(s) for node '{node.get_name()}': {', '.join(unknown)} "
            f'(declared: {", ".join(sorted(node._parameters))})'
        )


#: The robot model's parameters (params/model.yaml), shared by robot_sim and the controllers.
MODEL_PARAMETERS = tuple(parameter_schema.load('model'))


def model_from_parameters(node) -> RobotModel:
    p = {name: value(node, name) for name in MODEL_PARAMETERS}
    try:
        return build.model(p)
    except (ValueError, FileNotFoundError) as exc:
        raise ConfigError(f'robot model: {exc}') from None


def as_float64_array(x: np.ndarray) -> array:
    """
    Return a float64 ndarray as the array.array('d') a float64[] field stores.

    A float64 ndarray as the array.array('d') a message's float64[] field stores (assigning one is
    not checked element by element, as a list is).
    """
    out = array('d')
    out.frombytes(np.ascontiguousarray(x, dtype=float).tobytes())
    return out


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
        getattr(self.logger, level)(text + more)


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
    """Log what scheduling the node got: one info line, or one warning that names the fix."""
    if sched.problems:
        node.get_logger().warning(
            f'real-time scheduling not obtained ({"; ".join(sched.problems)}): running with '
            f'{sched.describe()}. To get it: {realtime.FIX}; or set thread_priority: 0 and '
            'lock_memory: false to run without'
        )
    else:
        node.get_logger().info(f'scheduling: {sched.describe()}')


def thread_priority() -> int:
    """Return the SCHED_FIFO/RR priority of the calling thread (0: a normal policy)."""
    try:
        if os.sched_getscheduler(0) in (os.SCHED_FIFO, os.SCHED_RR):
            return os.sched_getparam(0).sched_priority
    except (OSError, AttributeError):
        pass
    return 0


def parameters_from_dict(params: dict) -> list:
    """
    Return rclpy Parameters from {name: value}.

    Rclpy Parameters from {name: value} (as scenario.load gives). Integers in double arrays and
    doubles written as integers are fixed by declare() at declaration.
    """
    out = []
    for name, v in params.items():
        if isinstance(v, list) and len(v) == 0:
            continue  # an empty array: the parameter keeps its (empty) default
        out.append(Parameter(name, value=v))
    return out
