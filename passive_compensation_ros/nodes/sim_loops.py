"""
robot_sim's two loops behind one small protocol: lockstep (answer-driven), realtime (deadlines).

The node (RobotSim) owns the plant, the topics and the commander checks; a loop decides when a
step happens and which torque it holds. What a loop asks of the node: ``step(tau, publish)``,
``stamp_ns(k)``, ``k``, ``n``, ``dt``, ``fail(why)``. What the node asks of a loop:
``needs_answer_to_start``, ``reset``, ``start``, ``stop``, ``is_answer(stamp)``, ``take(tau,
stamp)``, ``block``, ``blocked_command``, ``stepped``, ``publishing(last)``, ``published`` and
``report``.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import TYPE_CHECKING

import numpy as np

from .parameters import value

if TYPE_CHECKING:
    from .robot_sim import RobotSim


class Lockstep:
    """Publish the state at t_k, wait for the command that answers it, step (deterministic)."""

    def __init__(self, sim: RobotSim):
        self.sim = sim
        self.timeout = value(sim, 'lockstep_timeout')
        self.waiting_since = None  # wall time the pending state was published
        sim.create_timer(min(0.05, self.timeout / 4), self._watchdog)

    def needs_answer_to_start(self) -> bool:
        return False

    def reset(self) -> None:
        pass

    def block(self) -> None:
        """From now on each pending state is stepped with zero torque when it is answered."""

    def blocked_command(self, answers) -> None:
        sim = self.sim
        if self.is_answer(answers) if answers is not None else self.waiting_since is not None:
            sim.step(np.zeros(sim.n))

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def is_answer(self, answers: int) -> bool:
        """Tell whether a tagged command answers the pending state."""
        sim = self.sim
        return self.waiting_since is not None and answers == sim.stamp_ns(sim.k)

    def take(self, tau, answers) -> None:
        """Step with the answer (through the lockstep channel's delays, if any)."""
        sim = self.sim
        if self.waiting_since is None:
            sim.stats['foreign'] += 1
            sim.log('warning', 'lockstep_foreign', 'lockstep: command without a pending state '
                    '(more than one controller?); ignored')
            return
        if sim.channel.active:
            sim.channel.offer(sim.k, tau)
            tau = sim.channel.take(sim.k)[0]
        sim.step(tau)

    def stepped(self) -> None:
        self.waiting_since = None

    def publishing(self, last: bool) -> None:
        if not last:  # the final state waits for nothing
            self.waiting_since = time.monotonic()

    def published(self) -> None:
        pass

    def report(self) -> dict:
        return {}

    def _watchdog(self):
        sim = self.sim
        if self.waiting_since is not None and time.monotonic() - self.waiting_since > self.timeout:
            sim.stats['timeouts'] += 1
            sim.log('warning', 'lockstep_timeout',
                    f'lockstep: no command within {self.timeout:g} s at t = '
                    f'{sim.k * sim.dt:.3f} s; stepping with zero torque')
            sim.step(np.zeros(sim.n))


#: The longest a thread waits for the GIL when another holds it [s] (sys.setswitchinterval).
GIL_SWITCH = 1e-4


class Realtime:
    """
    robot_sim's own thread steps at absolute deadlines t_0 + k h with the newest command.

    The thread sleeps to the next deadline (an absolute one: a late wake-up never shifts the ones
    after it), steps and publishes the state at once. A wake-up later than a whole period still
    steps the robot through every period it missed, holding the command (a real arm does not stop
    moving because its computer was late), then publishes the state it reached: the overrun is
    counted with its lateness. A command older than ``command_timeout`` is replaced by zero torque.
    The thread inherits the process's scheduling (thread_priority, set before rclpy started).
    """

    def __init__(self, sim: RobotSim):
        self.sim = sim
        self.command_timeout = value(sim, 'command_timeout')
        self.timeout_ns = round(self.command_timeout * 1e9)
        self.latest = None  # (torque, wall time received): set by the executor's thread
        self.previous = None  # the one before it (what a drive held until the latest came)
        self.latest_answer = -1  # the stamp the newest applied command answered [ns]
        self.latency = LatencyStats()  # how fast and how often the answers came
        self._thread = None
        self._stop = threading.Event()
        self.lateness = []  # per tick: how late the thread woke after its deadline [s]
        self.latest_wake = (0.0, math.nan)  # (lateness [s], robot time [s]) of the latest wake-up
        self.overruns = 0  # ticks later than a whole period
        self.missed = 0  # periods stepped without a state published (during overruns)

    def needs_answer_to_start(self) -> bool:
        return self.latest is None

    def block(self) -> None:
        """From now on the ticks apply zero torque."""
        self.latest = self.previous = None

    def blocked_command(self, answers) -> None:
        pass

    def reset(self) -> None:
        self.latency = LatencyStats()  # the handshake's answers do not count

    def start(self) -> None:
        # A thread woken at its deadline waits for the GIL until the running one lets it go:
        # Python asks for it after 5 ms by default, more than a period; ask after GIL_SWITCH.
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, GIL_SWITCH))
        self._thread = threading.Thread(target=self._run, name='robot_sim_loop', daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()

    def join(self, timeout: float = 2.0) -> None:
        """Stop the loop thread and wait for it (before the node is destroyed)."""
        self._stop.set()
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout)
            sys.setswitchinterval(self._switch)

    def is_answer(self, answers: int) -> bool:
        """
        Tell whether a tagged command answers a state published since the last one applied.

        An answer to a state older than command_timeout is stale whenever it arrives (a dead
        controller's last commands, delivered late, were applied for another command_timeout).
        """
        sim = self.sim
        now = sim.stamp_ns(sim.k)
        return self.latest_answer <= answers <= now and now - answers <= self.timeout_ns

    def take(self, tau, answers) -> None:
        """Keep the newest command for the next tick (before the start: the handshake's)."""
        now = time.monotonic()
        self.previous, self.latest = self.latest, (tau, now)
        if answers is not None:
            self.latest_answer = answers
        self.latency.answer(now)

    def stepped(self) -> None:
        pass

    def publishing(self, last: bool) -> None:
        pass

    def published(self) -> None:
        self.latency.published(time.monotonic())

    def report(self) -> dict:
        out = self.latency.summary(self.sim.dt)
        if self.lateness:
            late = np.array(self.lateness) * 1e3
            out.update(
                tick_late_ms_p50=float(np.median(late)),
                tick_late_ms_p99=float(np.percentile(late, 99)),
                tick_late_ms_max=float(late.max()),
                tick_late_max_at_s=self.latest_wake[1],  # when: to find what stalled the loop
                overruns=self.overruns,
                missed_periods=self.missed,
            )
        return out

    def _command(self, now: float) -> np.ndarray:
        """Return what a drive would apply at ``now``: the newest command received by then."""
        sim = self.sim
        latest = self.latest
        if latest is not None and latest[1] > now:  # came after that deadline (a missed period)
            latest = self.previous
        if latest is not None:
            age = now - latest[1]
            if age <= self.command_timeout:
                return latest[0]
            sim.stats['timeouts'] += 1
            # sim.log, not rclpy's throttled logger: ~0.5 ms per call even when suppressed, on
            # every tick of a timeout (inspect reads the caller's source), makes the ticks late
            sim.log('warning', 'realtime_timeout',
                    f'realtime: last command is {age:.3f} s old (> {self.command_timeout:g} s); '
                    'applying zero torque')
        return np.zeros(sim.n)

    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:  # noqa: BLE001 - a fault of ours: say it and stop, never hang
            self.sim.fail(f'internal error in the realtime loop: {type(exc).__name__}: {exc}')

    def _loop(self) -> None:
        sim, h = self.sim, self.sim.dt
        t0, k = time.monotonic(), 0  # the deadline of tick k is t0 + k h
        while not self._stop.is_set():
            k += 1
            delay = t0 + k * h - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            now = time.monotonic()
            due = int((now - t0) / h)  # the periods that have ended by now (>= k)
            late = now - (t0 + k * h)
            self.lateness.append(late)
            if late > self.latest_wake[0]:
                self.latest_wake = (late, sim.k * h)  # the state this tick steps from
            self.latency.tick(now)
            if due > k:  # woke more than a period late: the robot moved on meanwhile, under the
                self.overruns += 1  # command a drive held at each of those deadlines
                for i in range(k, due):
                    self.missed += 1
                    if not sim.step(self._command(t0 + i * h), publish=False):
                        # the run's last step was published (a failed step was not)
                        self.missed -= sim.finished.done() and not sim.failed
                        return
                k = due
            if not sim.step(self._command(now)):
                return


class LatencyStats:
    """
    How fast and how often a realtime loop's answers came (wall clock).

    Per tick: the time the last state had for its answer (from its publication to the tick: the
    period, less what the sim's own timer was late by) and whether it was answered by then.
    """

    def __init__(self):
        self.state_wall = None  # when the last state was published
        self.answered = True
        self.latencies = []  # publication -> answer [s]
        self.budgets = []  # per tick: (time the last state had for its answer [s], answered)

    def published(self, now: float) -> None:
        self.state_wall, self.answered = now, False

    def answer(self, now: float) -> None:
        if not self.answered and self.state_wall is not None:
            self.answered = True
            self.latencies.append(now - self.state_wall)

    def tick(self, now: float) -> None:
        if self.state_wall is not None:
            self.budgets.append((now - self.state_wall, self.answered))

    def summary(self, dt: float) -> dict:
        """Return the on-time fractions and latency percentiles [ms] of the run so far."""
        lat = np.array(self.latencies) * 1e3
        budget = np.array([b for b, _ in self.budgets])
        ok = np.array([a for _, a in self.budgets], dtype=bool)
        full = budget >= 0.75 * dt  # states the sim published on time (its own step ~0.15 ms)
        out = {
            'on_time_fraction': float(ok.mean()),
            'answered': len(lat),
            'budget_ms_p1': float(np.percentile(budget, 1)) * 1e3,
            'full_period_fraction': float(full.mean()),
            'on_time_fraction_full_period': float(ok[full].mean()) if full.any() else math.nan,
        }
        if lat.size:
            out.update(
                latency_ms_p50=float(np.median(lat)),
                latency_ms_p99=float(np.percentile(lat, 99)),
                latency_ms_max=float(lat.max()),
            )
        return out
