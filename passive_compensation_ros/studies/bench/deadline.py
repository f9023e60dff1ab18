"""
Bench section 9 (section 10, the callback's cost, is callback.py).

  9  the deadline as a user runs it: robot_sim (realtime) and passive_controller each in its own
     process as their console scripts start them, a recorder and a Python subscriber on the
     energy topic beside them, two busy loops on the 2 cores; with the nodes' default scheduling
     (thread_priority 50, memory locked) and with thread_priority 0; energy mode and plain hold,
     and on Fig. 6 the bare echo at the same priority (the messaging's floor in the same run);
     at priority 50 the energy mode once more with robot_sim and the controller each on a core of
     its own (cpu_affinity, as docs/realtime.md advises: 'own cores').
     Printed: commands on time, timeouts, the sim's tick lateness and the answers' latency
     (p50/p99/max), the kept-energy drift before / after the push. The recorder takes the states
     and the energy messages. An energy-mode run that misses its mark leaves its recording under
     runs/bench/ (the row says where), to be read with the mode's own account: one that drifts
     more than the plain hold beside it, or more than KEEP_ABOVE at the default scheduling.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

from . import common

#: The monitoring subscriber of section 9: a Python process counting passive_controller/energy.
_MONITOR = """
import rclpy, sys
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import Float64MultiArray
rclpy.init()
n = rclpy.create_node('energy_monitor')
count = [0]
n.create_subscription(Float64MultiArray, 'passive_controller/energy',
                      lambda m: count.__setitem__(0, count[0] + 1), 10)
open(sys.argv[1], 'w').close()  # up: the run may start
try:
    rclpy.spin(n)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""


def _script(module: str, *ros_args) -> list:
    return [sys.executable, '-m', f'passive_compensation_ros.nodes.{module}', '--ros-args',
            *ros_args]


def _p(name: str, v) -> list:
    text = str(v).lower() if isinstance(v, bool) else str(v)
    return ['-p', f'{name}:={text}']


#: energy_rate [Hz] per scenario in section 9 (0: every sample). The Panda circle's energy message
#: costs more than its period (beta_0 of the task curve alone ~0.5 ms): built every sample it would
#: take the controller past 1 kHz whatever the scheduling.
ENERGY_RATE = {'panda_circle': 100.0}


#: At the default scheduling, an energy-mode run that drifts more than this keeps its recording:
#: the target for Fig. 6, and what the Panda's mode held in earlier rounds (~1e-3).
KEEP_ABOVE = {'fig6_lines': 1e-4, 'panda_circle': 3e-3}


def own_cores() -> tuple | None:
    """Return (robot_sim's, the controller's) cpu_affinity: the machine's last two cores."""
    n = os.cpu_count() or 1
    return ([n - 2], [n - 1]) if n >= 2 else None


def deadline_run(config: str, *, correction: bool = True, priority: int = 50,
                 seconds: float = 20.0, load: int = 2, domain_id: int = 170,
                 keep: str | None = None, echo: bool = False, cpus: tuple | None = None) -> dict:
    """
    One realtime run of ``config`` (a file in config/) across processes, measured from outside.

    The push (if the scenario has one) moves to half time. Returns robot_sim's report and the
    kept-energy drift of the recorded states (common.kept_energy_deviation). ``keep``: a path the
    run's recording is copied to. ``echo``: the bare echo (a zero command at once, at the same
    priority) answers instead of the controller: the floor of the messaging in the same set-up.
    ``cpus``: (robot_sim's, the controller's) cpu_affinity, e.g. own_cores(); None: any core.
    """
    from ...params import build, scenario
    from ...recording import runs

    cfg = common.config(config)
    params = scenario.load(cfg)
    sim_p, pulses = common.realtime_sim_parameters(params, params['robot_sim'].get(
        'rate_hz', 1000.0), seconds)
    rate = float(sim_p['rate_hz'])
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with tempfile.TemporaryDirectory() as tmp:
        bag, report = os.path.join(tmp, 'run.mcap'), os.path.join(tmp, 'report.json')
        monitor_up = os.path.join(tmp, 'monitor_up')  # the energy monitor writes it once up
        controller, observers, sim_cmd = _commands(
            cfg, rate, correction, priority, bag, report, monitor_up, seconds, bool(pulses),
            ENERGY_RATE.get(config, 0.0), cpus)
        if echo:
            controller = [sys.executable, '-m', 'passive_compensation_ros.studies.bench',
                          '--echo', '--echo-priority', str(priority)]
        procs = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
                 for _ in range(load)]
        try:
            procs += [subprocess.Popen(c, env=env, stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL) for c in observers]
            _wait_for(bag, monitor_up, timeout=60.0)
            procs.append(subprocess.Popen(controller, env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
            sim = subprocess.run(sim_cmd, env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True, timeout=seconds + 90)
            for p in procs[:load]:
                p.kill()
            time.sleep(1.0)  # the recorder takes the last states
        finally:
            _stop(procs)
        if sim.returncode != 0 or not os.path.exists(report):
            raise RuntimeError(f'robot_sim failed ({sim.returncode}): {_reason(sim.stderr)}')
        with open(report) as f:
            out = json.load(f)
        t, Q, V, _, _ = runs.load(bag).joint_states()
        model = build.model(sim_p)
        drift, n = common.kept_energy_deviation(params, model, pulses, rate, t, Q, V,
                                                out.get('disturbance_work_j'))
        out.update({} if echo else drift, recorded=n)  # the echo has no law to keep energy of
        if keep:
            shutil.copyfile(bag, keep)
    return out


def _reason(stderr: str, limit: int = 240) -> str:
    """Return the start of robot_sim's last error line (else its last line), its log prefix cut."""
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if '[ERROR]' in ln or '[FATAL]' in ln]
    line = (errors or lines or ['(nothing on stderr)'])[-1]
    line = line.split(']: ', 1)[-1]  # '[ERROR] [stamp] [robot_sim]: '
    return line if len(line) <= limit else line[:limit] + ' ...'


def _drift(r: dict) -> float:
    """Return a run's largest kept-energy drift (nan if it has none)."""
    return max((v for k, v in r.items() if k.startswith('deviation')), default=math.nan)


def _kept(mode: dict, plain: dict | None, copy: str) -> str | None:
    """Move the energy mode's recording to runs/bench/ if it missed its mark; return where."""
    worse = plain is not None and 'failed' not in plain and _drift(mode) > _drift(plain)
    mark = KEEP_ABOVE.get(mode['config'], math.inf) if mode['priority'] > 0 else math.inf
    if not (worse or _drift(mode) > mark):
        return None
    os.makedirs(os.path.join('runs', 'bench'), exist_ok=True)
    path = os.path.join('runs', 'bench', f'deadline-{mode["config"]}-prio{mode["priority"]}-'
                        f'{time.strftime("%Y%m%dT%H%M%S")}.mcap')
    shutil.move(copy, path)
    return path


def _commands(cfg, rate, correction, priority, bag, report, monitor_up, seconds, push,
              energy_rate=0.0, cpus=None):
    """
    Return the command lines of the controller, the observers (recorder, monitor), robot_sim.

    ``cpus``: (robot_sim's, the controller's) cpu_affinity, or None (any core).
    """
    sched = [*_p('thread_priority', priority), *_p('lock_memory', priority > 0)]
    pin = ([], []) if cpus is None else [_p('cpu_affinity', list(c)) for c in cpus]
    controller = _script('passive_controller', '--params-file', cfg,
                         *_p('energy_rate', energy_rate),
                         *_p('energy_correction.enabled', correction),
                         *_p('energy_correction.period', 1.0 / rate), *sched, *pin[1])
    observers = [
        _script('mcap_recorder', *_p('path', bag),
                '-p', 'topics:=[joint_states,passive_controller/energy]',
                '-p', 'record_parameters_of:=[]', *_p('record_tf', False)),
        [sys.executable, '-c', _MONITOR, monitor_up],
    ]
    sim = _script('robot_sim', '--params-file', cfg, *_p('mode', 'realtime'),
                  *_p('duration', seconds), *_p('wait_for_subscribers', 2),
                  *_p('report_path', report), *sched, *pin[0],
                  *(['-p', f'disturbance.start:=[{seconds / 2}]'] if push else []))
    return controller, observers, sim


def _wait_for(*paths, timeout: float) -> None:
    """
    Wait until the observers are up (their files exist), then a second for discovery to settle.

    A DDS participant that joins while the loop runs stalls it: robot_sim's and the controller's
    publish blocked together for ~333 ms each time a new rclpy process joined the domain beside
    two busy loops (~100 ms when the newcomer ran at SCHED_FIFO 40; docs/realtime.md). The
    recorder and the monitor start first so that the run measures the loop, not their start.
    """
    end = time.monotonic() + timeout
    while not all(os.path.exists(p) for p in paths):
        if time.monotonic() > end:
            raise RuntimeError(f'the recorder or the energy monitor did not start: {paths}')
        time.sleep(0.05)
    time.sleep(1.0)


def _stop(procs) -> None:
    """SIGINT every process still running (the recorder closes its file), then wait."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(2)
    for p in procs:
        try:
            p.wait(15)
        except subprocess.TimeoutExpired:
            p.kill()


#: The kinds of controller in section 9: the energy mode, plain hold, the bare echo (Fig. 6
#: only: its zero command lets the Panda fall under gravity), and the energy mode with robot_sim
#: and the controller each on a core of its own (own_cores(); with real-time priority only: a
#: process pinned at normal priority cannot move away from the load).
KINDS = ('energy mode', 'plain hold', 'echo', 'own cores')


def _cases(configs, priorities, repeat: int) -> list:
    """Return section 9's runs in order: (config, priority, kind)."""
    pinned = own_cores() is not None
    return [(c, p, k) for c in configs for p in priorities for _ in range(repeat) for k in KINDS
            if (k != 'echo' or c == 'fig6_lines') and (k != 'own cores' or (p > 0 and pinned))]


def bench_deadline(seconds: float = 20.0, configs=('fig6_lines', 'panda_circle'),
                   priorities=(50, 0), repeat: int = 1):
    """Yield one row per run: each scenario, priority and kind (KINDS)."""
    domain = int(os.environ.get('ROS_DOMAIN_ID') or 170)
    cases = _cases(configs, priorities, repeat)
    mode = None
    with tempfile.TemporaryDirectory() as tmp:
        copy = os.path.join(tmp, 'mode.mcap')
        for i, (config, priority, kind) in enumerate(cases):
            correction = kind in ('energy mode', 'own cores')
            try:  # a domain of its own per run: nothing of one run can reach the next
                r = deadline_run(config, correction=correction, priority=priority,
                                 seconds=seconds, domain_id=domain + i % 50,
                                 keep=copy if correction else None, echo=kind == 'echo',
                                 cpus=own_cores() if kind == 'own cores' else None)
            except (RuntimeError, subprocess.TimeoutExpired) as exc:
                r = {'failed': str(exc)}
            r = dict(r, config=config, priority=priority, correction=correction, kind=kind)
            if kind == 'energy mode':  # judged beside the plain hold that follows it
                mode = r
                continue
            if kind == 'own cores':  # judged by its mark alone
                _judge(r, None, copy)
            if kind == 'plain hold':
                _judge(mode, r, copy)
                yield mode
            yield r


def _judge(mode: dict, plain: dict | None, copy: str) -> None:
    """Keep the energy mode's recording if it missed its mark (_kept); then drop the copy."""
    if 'failed' not in mode and os.path.exists(copy):
        mode['kept'] = _kept(mode, plain, copy)
    if os.path.exists(copy):
        os.remove(copy)  # not kept, or its run failed: never read beside the next


def _ms(r: dict, key: str) -> str:
    return '/'.join(f'{r.get(f"{key}_{p}", float("nan")):.2f}' for p in ('p50', 'p99', 'max'))


def section_9(a) -> None:
    print(f"\n9. the deadline: {a.realtime_seconds:g} s realtime at the scenario's rate, "
          'robot_sim and passive_controller each its own process (their console scripts), a '
          'recorder and an energy subscriber beside them, two busy loops; thread_priority 50 '
          '(the default: SCHED_FIFO, memory locked) and 0 (normal scheduling); own cores: the '
          'energy mode with robot_sim and the controller each pinned to a core (cpu_affinity '
          f'{own_cores()})')
    print(f'   {"scenario":13s} {"prio":>4s} {"controller":11s} {"on time":>8s} {"timeouts":>8s} '
          f'{"tick late ms p50/p99/max":>25s} {"at s":>5s} {"answer ms p50/p99/max":>22s} '
          f'{"drift before / after":>20s}')
    for r in bench_deadline(a.realtime_seconds, repeat=a.repeat):
        if 'failed' in r:
            print(f'   {r["config"]:13s} {r["priority"]:4d} {r["kind"]:11s} failed: {r["failed"]}',
                  flush=True)
            continue
        dev = (f'{r["deviation_before_push"]:.1e} / {r["deviation_after_push"]:.1e}'
               if 'deviation_before_push' in r else f'{r.get("deviation", float("nan")):.1e}')
        if r['kind'] == 'echo':
            dev = '-'
        print(f'   {r["config"]:13s} {r["priority"]:4d} {r["kind"]:11s} '
              f'{100 * r["on_time_fraction"]:7.2f}% {r["timeouts"]:8d} '
              f'{_ms(r, "tick_late_ms"):>25s} {r.get("tick_late_max_at_s", math.nan):5.1f} '
              f'{_ms(r, "latency_ms"):>22s} {dev:>20s}', flush=True)
        if r.get('kept'):
            print(f'   {"":13s} kept: {r["kept"]} (the states and the energy messages)',
                  flush=True)
