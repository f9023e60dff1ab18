"""
Real-time scheduling of a node process as ros2_control's controller manager asks for it (ROS-free).

The controller manager runs its loop at SCHED_FIFO priority 50 with its memory locked, and tells
the user to give their account the right (a ``realtime`` group with ``rtprio`` and ``memlock`` in
/etc/security/limits.conf). Here the whole process gets it, before rclpy starts DDS: a thread
inherits the policy of the thread that creates it, so the DDS receive threads, the executor and a
sim's loop thread all run at the priority asked for. Without the right the node runs on at normal
priority, after one warning that names the fix.

A SCHED_FIFO thread that never sleeps would take its core for good; the kernel's RT throttling
(``/proc/sys/kernel/sched_rt_runtime_us``, 950 ms of every second by default) still leaves the
rest of the machine 5 % of each core. The nodes here block between samples, so they use what a
sample costs and no more (docs/realtime.md).
"""

from __future__ import annotations

from dataclasses import dataclass
import os
import threading

import yaml

#: What limits.conf needs for ``thread_priority`` and ``lock_memory`` (ros2_control's set-up).
FIX = (
    "add your user to a 'realtime' group with '@realtime - rtprio 99' and "
    "'@realtime - memlock unlimited' in /etc/security/limits.conf (log in again), or run the "
    'container with --cap-add=sys_nice --ulimit rtprio=99 --ulimit memlock=-1'
)
NAMES = ('thread_priority', 'lock_memory', 'cpu_affinity')


@dataclass(frozen=True)
class Scheduling:
    """What a process asked for and what it got."""

    priority: int = 0  # the SCHED_FIFO priority obtained (0: the normal scheduler)
    locked: bool = False  # mlockall(MCL_CURRENT | MCL_FUTURE) succeeded
    cpus: tuple = ()  # the affinity set (empty: left as it was)
    problems: tuple = ()  # what was asked for and not obtained, with why
    risks: tuple = ()  # what a SCHED_FIFO process should know of the kernel (kernel_risks)

    def describe(self) -> str:
        got = f'SCHED_FIFO {self.priority}' if self.priority else 'normal scheduling'
        got += ', memory locked' if self.locked else ''
        got += f', cores {list(self.cpus)}' if self.cpus else ''
        return got


def apply(priority: int = 0, lock_memory: bool = False, cpu_affinity=()) -> Scheduling:
    """Ask the kernel for SCHED_FIFO ``priority``, locked memory and a core set; never raise."""
    problems, got_priority, locked, cpus = [], 0, False, ()
    # The calling thread first (the ones it creates inherit), then any the process has already
    # (a BLAS pool started at import).
    threads = [0] + [t for t in _threads() if t != threading.get_native_id()]
    if cpu_affinity:
        try:
            for t in threads:
                os.sched_setaffinity(t, {int(c) for c in cpu_affinity})
            cpus = tuple(sorted(os.sched_getaffinity(0)))
        except (OSError, ValueError) as exc:
            problems.append(f'cpu_affinity {list(cpu_affinity)}: {_why(exc)}')
    if priority:
        try:
            for t in threads:
                os.sched_setscheduler(t, os.SCHED_FIFO, os.sched_param(int(priority)))
            got_priority = os.sched_getparam(0).sched_priority
        except (OSError, AttributeError) as exc:
            problems.append(f'SCHED_FIFO priority {priority}: {_why(exc)}')
    if lock_memory:
        try:
            _mlockall()
            locked = True
        except OSError as exc:
            problems.append(f'lock_memory: {_why(exc)}')
    return Scheduling(got_priority, locked, cpus, tuple(problems),
                      kernel_risks() if got_priority else ())


def kernel_risks(root: str = '/') -> tuple:
    """
    Say what of the kernel's set-up a process at SCHED_FIFO should know; () if nothing.

    - RT throttling off (``kernel.sched_rt_runtime_us`` -1, or the whole of its period): a thread
      that spun at SCHED_FIFO would keep its core from everything else for good;
    - no preemption inside the kernel (``preempt=none`` on a PREEMPT_DYNAMIC kernel's command
      line): a thread woken while kernel code runs on its core waits until that code yields.
    ``root``: where /proc is (a test's own tree).
    """
    out = []
    runtime = _read_int(os.path.join(root, 'proc/sys/kernel/sched_rt_runtime_us'))
    period = _read_int(os.path.join(root, 'proc/sys/kernel/sched_rt_period_us'))
    if runtime is not None and (runtime < 0 or (period is not None and runtime >= period)):
        out.append(
            f"the kernel's RT throttling is off (kernel.sched_rt_runtime_us = {runtime}): a "
            'thread that spun at SCHED_FIFO would keep its core for good; '
            "'sysctl kernel.sched_rt_runtime_us=950000' leaves the rest of the machine 5 % of it"
        )
    try:
        with open(os.path.join(root, 'proc/cmdline')) as f:
            words = f.read().split()
    except OSError:
        words = []
    if 'preempt=none' in words:
        out.append(
            'the kernel runs with preempt=none: a thread woken while kernel code runs on its core '
            'waits until that code returns or yields (boot with preempt=full, or use a PREEMPT_RT '
            'kernel)'
        )
    return tuple(out)


def _read_int(path: str):
    try:
        with open(path) as f:
            return int(f.read().strip())
    except (OSError, ValueError):
        return None


def _threads() -> list:
    """Return the ids of the process's threads (Linux; [] elsewhere)."""
    try:
        return [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        return []


def _why(exc: Exception) -> str:
    return getattr(exc, 'strerror', None) or str(exc) or type(exc).__name__


def _mlockall() -> None:
    import ctypes
    import ctypes.util

    libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)
    MCL_CURRENT, MCL_FUTURE = 1, 2  # <sys/mman.h> on Linux
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        errno = ctypes.get_errno()
        raise OSError(errno, os.strerror(errno))


def requested(argv, node_name: str, defaults: dict) -> dict:
    """
    Return the values of ``defaults``' names a node's command line sets, before rclpy parses it.

    Reads what rcl reads, in its order: each ``--params-file`` (the node's own section, ``/**``,
    or its name under a namespace; dotted names nested or flat), then ``-p name:=value``; the
    node's name may be remapped (``-r __node:=name``). Anything it cannot read keeps its default:
    the node declares the same parameters from the same command line and says what it got.
    """
    out = dict(defaults)
    args = list(argv)
    if '--ros-args' not in args:
        return out
    args = args[args.index('--ros-args') + 1:]
    files, sets = [], []
    i = 0
    while i < len(args):
        a = args[i]
        nxt = args[i + 1] if i + 1 < len(args) else ''
        if a == '--':
            break
        if a == '--params-file':
            files.append(nxt)
            i += 2
        elif a in ('-p', '--param'):
            sets.append(nxt)
            i += 2
        elif a in ('-r', '--remap') and nxt.startswith('__node:='):
            node_name = nxt.split(':=', 1)[1]
            i += 2
        else:
            i += 1
    for path in files:
        try:
            with open(path) as f:
                doc = yaml.safe_load(f) or {}
        except (OSError, yaml.YAMLError):
            continue  # rcl reports it
        for key, section in doc.items() if isinstance(doc, dict) else ():
            name = str(key).rstrip('/').rsplit('/', 1)[-1]
            if name in ('**', node_name) and isinstance(section, dict):
                flat = _flatten(section.get('ros__parameters') or {})
                out.update({k: flat[k] for k in defaults if k in flat})
    for item in sets:
        name, _, text = item.partition(':=')
        if name in defaults:
            try:
                out[name] = yaml.safe_load(text)
            except yaml.YAMLError:
                pass
    return out


def _flatten(tree: dict, prefix: str = '') -> dict:
    flat = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            flat.update(_flatten(v, f'{prefix}{k}.'))
        else:
            flat[f'{prefix}{k}'] = v
    return flat
