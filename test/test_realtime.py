"""realtime: the scheduling a node's command line asks for, read before rclpy, applied to all."""

import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from conftest import ROOT
from passive_compensation_ros import realtime
import pytest

DEFAULTS = {'thread_priority': 50, 'lock_memory': True, 'cpu_affinity': []}


def test_the_command_line_is_read_as_rcl_reads_it(tmp_path):
    """Params files in order (own section, /**, namespaced, nested names), then -p, remaps."""
    a = tmp_path / 'a.yaml'
    a.write_text('/**:\n  ros__parameters:\n    thread_priority: 10\n'
                 'other_node:\n  ros__parameters:\n    thread_priority: 99\n')
    b = tmp_path / 'b.yaml'
    b.write_text('/ns/passive_controller:\n  ros__parameters:\n    lock_memory: false\n'
                 '    cpu_affinity: [1]\n')
    args = ['prog', '--ros-args', '--params-file', str(a), '--params-file', str(b)]
    got = realtime.requested(args, 'passive_controller', DEFAULTS)
    assert got == {'thread_priority': 10, 'lock_memory': False, 'cpu_affinity': [1]}
    got = realtime.requested(args + ['-p', 'thread_priority:=0'], 'passive_controller', DEFAULTS)
    assert got['thread_priority'] == 0
    # a renamed node takes its own section, not the old name's
    got = realtime.requested(args + ['-r', '__node:=other_node'], 'passive_controller', DEFAULTS)
    assert got['thread_priority'] == 99 and got['lock_memory'] is True
    # nested groups, as the scenario files write them
    c = tmp_path / 'c.yaml'
    c.write_text('robot_sim:\n  ros__parameters:\n    mode: realtime\n    thread_priority: 7\n')
    got = realtime.requested(['p', '--ros-args', '--params-file', str(c)], 'robot_sim',
                             dict(DEFAULTS, mode='lockstep'))
    assert got['mode'] == 'realtime' and got['thread_priority'] == 7
    # nothing asked: the defaults; a missing file is rcl's to report
    assert realtime.requested(['p'], 'robot_sim', DEFAULTS) == DEFAULTS
    assert realtime.requested(['p', '--ros-args', '--params-file', str(tmp_path / 'x.yaml')],
                              'robot_sim', DEFAULTS) == DEFAULTS


def test_what_cannot_be_had_is_reported_not_raised():
    """An impossible core set is a problem in the result; the process goes on as it was."""
    before = os.sched_getaffinity(0)
    got = realtime.apply(0, False, [100000])
    assert got.priority == 0 and not got.locked and got.cpus == ()
    assert len(got.problems) == 1 and 'cpu_affinity' in got.problems[0]
    assert os.sched_getaffinity(0) == before
    assert realtime.Scheduling().describe() == 'normal scheduling'


def _kernel(tmp_path, runtime: str, period: str = '1000000', cmdline: str = 'quiet') -> str:
    """Write a /proc tree with the RT throttling and the command line given; return its root."""
    sysk = tmp_path / 'proc' / 'sys' / 'kernel'
    sysk.mkdir(parents=True, exist_ok=True)
    (sysk / 'sched_rt_runtime_us').write_text(runtime + '\n')
    (sysk / 'sched_rt_period_us').write_text(period + '\n')
    (tmp_path / 'proc' / 'cmdline').write_text(cmdline + '\n')
    return str(tmp_path)


def test_a_kernel_that_would_let_a_spinning_fifo_thread_keep_its_core_is_named(tmp_path):
    """RT throttling off (-1, or the whole period) and preempt=none: one line each; else none."""
    assert realtime.kernel_risks(_kernel(tmp_path, '950000')) == ()  # the kernel's default
    off = realtime.kernel_risks(_kernel(tmp_path, '-1'))
    assert len(off) == 1 and 'sched_rt_runtime_us = -1' in off[0] and '950000' in off[0]
    whole = realtime.kernel_risks(_kernel(tmp_path, '1000000', cmdline='ro preempt=none quiet'))
    assert len(whole) == 2 and 'throttling is off' in whole[0] and 'preempt=none' in whole[1]
    # unreadable or absent files: nothing is claimed
    assert realtime.kernel_risks(str(tmp_path / 'nowhere')) == ()
    # only a process that got SCHED_FIFO is told (at normal priority throttling is no matter)
    assert realtime.apply(0, False, []).risks == ()


def _node_threads(pid: int) -> dict:
    """Return {thread id: (policy, priority)} of every thread of a process (Linux)."""
    out = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            t = int(tid)
            out[t] = (os.sched_getscheduler(t), os.sched_getparam(t).sched_priority)
        except OSError:  # the thread ended meanwhile
            pass
    return out


def _start(cmd, **kw):
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT,
                            **kw)


def _wait_for_line(proc, text: str, timeout: float) -> str:
    """Return what the process wrote to stderr until ``text`` (or the timeout, or its end)."""
    seen, end, fd = b'', time.monotonic() + timeout, proc.stderr.fileno()
    while time.monotonic() < end and text.encode() not in seen:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            chunk = os.read(fd, 65536)
            if not chunk:
                break
            seen += chunk
    return seen.decode(errors='replace')


@pytest.mark.ros
@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='SCHED_FIFO is Linux')
def test_every_thread_of_a_node_runs_at_the_priority_asked_for():
    """
    thread_priority is set before DDS starts: every thread of the process inherits it.

    A controller started as its console script with thread_priority 10: all its threads (the
    executor's, DDS's receive and event threads) are SCHED_FIFO 10, it says so in one line, and
    SIGINT still ends it with status 0. Where the process may not have real-time priority, it
    says which fix is needed and runs on at normal priority.
    """
    proc = _start([sys.executable, '-m', 'passive_compensation_ros.nodes.passive_controller',
                   '--ros-args', '-p', 'thread_priority:=10', '-p', 'lock_memory:=false'])
    try:
        log = _wait_for_line(proc, 'scheduling', 30)
        time.sleep(0.5)  # DDS's threads are up
        threads = _node_threads(proc.pid)
    finally:
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(20)
    assert rc == 0
    if 'real-time scheduling not obtained' in log:  # no rtprio here: the warning names the fix
        assert 'limits.conf' in log and 'rtprio' in log
        assert all(p == os.SCHED_OTHER for p, _ in threads.values())
        return
    assert 'scheduling: SCHED_FIFO 10' in log, log
    assert len(threads) >= 4, threads  # the executor and DDS's own threads
    assert set(threads.values()) == {(os.SCHED_FIFO, 10)}, threads


@pytest.mark.ros
@pytest.mark.skipif(shutil.which('setpriv') is None or os.geteuid() != 0,
                    reason='needs setpriv and root to run a node as a user without rtprio')
def test_without_the_right_one_warning_names_the_fix_and_the_node_runs_on():
    """As a user with RLIMIT_RTPRIO 0, the default request fails: one warning, then it runs."""
    home = tempfile.mkdtemp(prefix='pcr-nobody-')  # a folder nobody may write to
    os.chmod(home, 0o777)
    # nobody cannot write the package's numba cache, so it would compile every kernel anew before
    # its first line (17 s here, 29 s beside two busy loops, more under the whole suite: the 30 s
    # wait ran out once). Uncompiled, the kernels are the same Python (test/uncompiled.py).
    env = dict(os.environ, HOME=home, ROS_LOG_DIR=home, NUMBA_DISABLE_JIT='1')
    proc = _start(['setpriv', '--reuid=65534', '--regid=65534', '--clear-groups', sys.executable,
                   '-m', 'passive_compensation_ros.nodes.passive_controller'], env=env)
    try:
        log = _wait_for_line(proc, 'scheduling', 60)
    finally:
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(20)
    if 'Permission denied' in log or 'No module named' in log:
        pytest.skip(f'the venv is not readable by nobody here: {log[-300:]}')
    assert rc == 0, log
    assert log.count('real-time scheduling not obtained') == 1, log
    assert 'SCHED_FIFO priority 50' in log and '/etc/security/limits.conf' in log
    assert 'commands in order' in log  # it runs on
