"""
A clean stop.

A clean stop: SIGINT (Ctrl-C) or SIGTERM at any moment of either node, in either mode, ends the
process with status 0, no FATAL line and no traceback.
"""

import os
import random
import signal
import subprocess
import sys
import time

from conftest import claim_domain, release_domain, ROOT
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FIG6 = str(ROOT / 'config' / 'fig6_lines.yaml')
TRIALS = 20  # per mode: each a fresh pair of processes, one of them signalled


def _node(name, mode, domain):
    args = [
        sys.executable,
        '-m',
        f'passive_compensation_ros.nodes.{name}',
        '--ros-args',
        '--params-file',
        FIG6,
    ]
    if name == 'robot_sim':
        args += ['-p', f'mode:={mode}', '-p', 'duration:=0.0']  # runs until stopped
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1')
    return subprocess.Popen(
        args,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def _wait_running(proc, word, timeout=30.0):
    """Read the node's log until ``word`` (the loop is running), so the signal lands mid-loop."""
    end = time.monotonic() + timeout
    lines = []
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if word in line:
            return lines
    raise AssertionError(f'node did not start: {"".join(lines)}')


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_sigint_and_sigterm_at_any_moment_exit_cleanly(mode):
    rng = random.Random(f'shutdown-{mode}')
    failures = []
    # Two pairs at a time (2 cores); each trial signals one node of its pair at a random moment of
    # its loop.
    trials = [
        (
            i,
            rng.choice(['robot_sim', 'passive_controller']),
            rng.choice([signal.SIGINT, signal.SIGTERM]),
            rng.uniform(0.0, 1.5),
        )
        for i in range(TRIALS)
    ]
    for batch in range(0, TRIALS, 2):
        running = []
        for i, target, sig, delay in trials[batch:][:2]:
            domain = claim_domain()  # own graph per trial
            sim, ctl = _node('robot_sim', mode, domain), _node('passive_controller', mode, domain)
            running.append((i, target, sig, delay, sim, ctl, domain))
        try:
            _signal_each(running, failures)
        finally:  # also when a node did not start: no process outlives the test
            _stop_all(running)
    assert not failures, failures


def _signal_each(running, failures) -> None:
    """Signal each pair's chosen node at its moment; record what did not end cleanly."""
    for i, target, sig, delay, sim, ctl, _ in running:
        log = _wait_running(sim, 'starting')
        time.sleep(delay)
        victim = sim if target == 'robot_sim' else ctl
        victim.send_signal(sig)
        try:
            out, _ = victim.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            victim.kill()
            out, _ = victim.communicate()
            failures.append((i, target, sig.name, 'did not exit within 15 s'))
            continue
        if target == 'robot_sim':
            out = ''.join(log) + out
        if victim.returncode != 0 or 'Traceback' in out or 'FATAL' in out:
            failures.append((i, target, sig.name, victim.returncode, out[-1500:]))


def _stop_all(running) -> None:
    for *_, sim, ctl, domain in running:
        for p in (sim, ctl):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.communicate(timeout=15)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.communicate()
        release_domain(domain)


def test_run_scenario_stopped_at_random_moments_leaves_complete_files(tmp_path):
    """
    run_scenario stopped at random moments leaves complete files.

    SIGTERM or SIGINT to run_scenario at 10 random moments of its loop: each time it exits 0
    without a traceback and leaves an MCAP file that the official reader opens whole (summary and
    end magic) and rosbags reads. Before: SIGTERM left "File end magic is invalid"; SIGINT a
    traceback and -2.
    """
    from mcap.reader import make_reader

    rosbags = pytest.importorskip(
        'rosbags.rosbag2', reason='rosbags (pip install rosbags==0.11.9) cross-checks'
    )
    rng = random.Random('run_scenario-stop')
    for batch in range(5):
        runs = []
        for j in range(2):
            i = 2 * batch + j
            out = tmp_path / f'run{i}'
            domain = claim_domain()  # own graph per run
            env = dict(os.environ, PYTHONUNBUFFERED='1')
            p = subprocess.Popen(
                [
                    sys.executable,
                    '-m',
                    'passive_compensation_ros.studies.run_scenario',
                    FIG6,
                    '--out',
                    str(out),
                    '--no-figures',
                    '--domain-id',
                    str(domain),
                ],
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
            runs.append(
                (i, out, p, rng.choice([signal.SIGTERM, signal.SIGINT]), rng.uniform(0.0, 2.0),
                 domain)
            )
        for i, out, p, sig, delay, domain in runs:
            _wait_running(p, 't = ')  # the first progress line: the loop is running
            time.sleep(delay)
            p.send_signal(sig)
            text, _ = p.communicate(timeout=30)
            assert p.returncode == 0 and 'Traceback' not in text, (
                i,
                sig.name,
                p.returncode,
                text[-2000:],
            )
            assert 'stopped' in text and 'is complete' in text, text[-1000:]
            path = out / 'run.mcap'
            with open(path, 'rb') as f:
                reader = make_reader(f)
                summary = reader.get_summary()  # raises on a file without its end
                assert summary is not None and summary.statistics.message_count > 0
            with rosbags.Reader(path) as bag:
                assert bag.message_count == summary.statistics.message_count
            release_domain(domain)
