"""A clean stop: SIGINT (Ctrl-C) or SIGTERM at any moment of either node, in either mode, ends the
process with status 0, no FATAL line and no traceback."""

import os
import random
import signal
import subprocess
import sys
import time

import pytest

from conftest import ROOT

FIG6 = str(ROOT / "config" / "fig6_lines.yaml")
TRIALS = 20          # per mode: each a fresh pair of processes, one of them signalled


def _node(name, mode, domain):
    args = [sys.executable, "-m", f"passive_compensation_ros.nodes.{name}", "--ros-args", "--params-file", FIG6]
    if name == "robot_sim":
        args += ["-p", f"mode:={mode}", "-p", "duration:=0.0"]      # runs until stopped
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    return subprocess.Popen(args, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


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
    raise AssertionError(f"node did not start: {''.join(lines)}")


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_sigint_and_sigterm_at_any_moment_exit_cleanly(mode):
    rng = random.Random(f"shutdown-{mode}")
    base = int(os.environ["ROS_DOMAIN_ID"])
    failures = []
    # Two pairs at a time (2 cores); each trial signals one node of its pair at a random moment of its loop.
    trials = [(i, rng.choice(["robot_sim", "passive_controller"]), rng.choice([signal.SIGINT, signal.SIGTERM]),
               rng.uniform(0.0, 1.5)) for i in range(TRIALS)]
    for batch in range(0, TRIALS, 2):
        running = []
        for i, target, sig, delay in trials[batch:batch + 2]:
            domain = (base + 1 + i) % 100 + 1        # own graph per trial
            sim, ctl = _node("robot_sim", mode, domain), _node("passive_controller", mode, domain)
            running.append((i, target, sig, delay, sim, ctl))
        for i, target, sig, delay, sim, ctl in running:
            log = _wait_running(sim, "starting")
            time.sleep(delay)
            victim = sim if target == "robot_sim" else ctl
            victim.send_signal(sig)
            try:
                out, _ = victim.communicate(timeout=15)
            except subprocess.TimeoutExpired:
                victim.kill()
                out, _ = victim.communicate()
                failures.append((i, target, sig.name, "did not exit within 15 s"))
                continue
            if target == "robot_sim":
                out = "".join(log) + out
            if victim.returncode != 0 or "Traceback" in out or "FATAL" in out:
                failures.append((i, target, sig.name, victim.returncode, out[-1500:]))
        for *_, sim, ctl in running:
            for p in (sim, ctl):
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
                    try:
                        p.communicate(timeout=15)
                    except subprocess.TimeoutExpired:
                        p.kill()
                        p.communicate()
    assert not failures, failures
