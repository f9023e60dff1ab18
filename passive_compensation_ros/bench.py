"""
Benchmarks: each figure a ratio against a baseline run side by side.

The baseline runs in the same process, so a figure means something on a noisy shared machine.

  python -m passive_compensation_ros.bench [--only 1,2,3,4] [--steps N] [--realtime-seconds S]

  1  control-law cost: PassiveController.torque vs a plain impedance law -dU - D qdot, per DOF
  2  closed loop in lockstep, one process: sim + controller (+ recorder) vs the messaging ceiling
  3  real time across processes: robot_sim (realtime, 1 kHz) + passive_controller vs a bare echo
  4  energy accuracy vs rate: the Fig. 6 run (no push) in lockstep vs the continuous reference
  5  energy under delay and jitter: Fig. 6 and Fig. 7 (20 s, 1 kHz) through robot_sim's lockstep
     command_delay / late_probability / late_burst, the energy mode vs plain hold
  6  real time under load: Fig. 6 across processes (robot_sim realtime + passive_controller) at
     100 Hz, 500 Hz and 1 kHz while two busy loops keep both cores busy
  7  the PVFC baseline's law per call beside ours
  8  one plant step: our RK4 against MuJoCo's
  9  the deadline: the nodes' console scripts in realtime with their default scheduling and
     without, beside a recorder, an energy subscriber and two busy loops (bench_deadline)
 10  the controller callback from the JointState to the command, against the period
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _config(name):
    from . import scenario

    return scenario.share_path(os.path.join('config', f'{name}.yaml'))


def machine() -> str:
    return (
        f'{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python '
        f'{platform.python_version()}, {platform.system()} {platform.release()}'
    )


# ---------------------------------------------------------------------- 1. control law
def _robots():
    import pinocchio as pin

    from .model import RobotModel

    out = [
        ('two-link arm', RobotModel.two_link()),
        ('planar 4-link', RobotModel.planar([0.5] * 4, [1.0] * 4)),
    ]
    import site

    robots = None
    for sp in site.getsitepackages() + [site.getusersitepackages()]:
        d = os.path.join(sp, 'cmeel.prefix', 'share', 'example-robot-data', 'robots')
        if os.path.isdir(d):
            robots = d
            break
    if robots:
        ur5 = os.path.join(robots, 'ur_description', 'urdf', 'ur5_robot.urdf')
        panda = os.path.join(robots, 'panda_description', 'urdf', 'panda.urdf')
        if os.path.exists(ur5):
            out.append(('UR5 (URDF)', RobotModel.from_urdf(ur5)))
        if os.path.exists(panda):
            fingers = [n for n in pin.buildModelFromUrdf(panda).names if 'finger' in n]
            arm = RobotModel.from_urdf(panda, locked_joints=fingers)
            out.append(('Panda (URDF, fingers locked)', arm))
    return out


def _time_pair(f, g, states, repeat):
    """Per-call wall times [us] of f and g, interleaved call by call on the same states."""
    tf = np.empty(len(states) * repeat)
    tg = np.empty_like(tf)
    clock = time.perf_counter_ns
    i = 0
    for _ in range(repeat):
        for q, v in states:
            t0 = clock()
            f(q, v)
            t1 = clock()
            g(q, v)
            t2 = clock()
            tf[i], tg[i] = t1 - t0, t2 - t1
            i += 1
    return tf / 1e3, tg / 1e3


def _bench_curve(name: str, model):
    """Return the task-curve field of a benchmark robot: a circle (planar or in space)."""
    from .task_curve import TaskCurveField

    if model.n == 2:
        return TaskCurveField.circle(model, [0.0, 1.2], 0.4, gain=3.0)
    if name.startswith('planar'):
        return TaskCurveField.circle(model, [0.0, 1.0], 0.3, gain=3.0, posture_gain=1.0)
    return TaskCurveField.circle(model, [0.45, 0.0, 0.45], 0.1, gain=5.0, posture_gain=1.0)


def bench_control_law(repeat: int = 20):
    from .control import PassiveController
    from .fields import ConstantField, PotentialField

    rng = np.random.default_rng(7)
    rows = []
    for name, model in _robots():
        n = model.n
        if n == 2:
            pot = PotentialField.task_space_quadratic(model, [0.0, 1.0], 1.0)
        else:
            pot = PotentialField.joint_space_quadratic(model, np.full(n, 0.3), 1.0)
        D = 2.0 * np.eye(n)

        def impedance(q, v, pot=pot, model=model, D=D):
            return -pot.dU(model, q) - D @ v

        lo = np.where(np.isfinite(model.lower_limits), model.lower_limits, -2.0)
        hi = np.where(np.isfinite(model.upper_limits), model.upper_limits, 2.0)
        states = [(rng.uniform(lo, hi), rng.uniform(-1, 1, n)) for _ in range(200)]
        w = np.ones(n)
        w[1::2] = -2.0
        for field_name, field in (('constant', ConstantField(w)), ('potential', pot),
                                  ('task_curve', _bench_curve(name, model))):
            if field is None:
                continue
            ctrl = PassiveController(model, field, 1.5)
            for q, v in states[:5]:
                ctrl.torque(q, v), impedance(q, v)
            tc, ti = _time_pair(ctrl.torque, impedance, states, repeat)
            rows.append(
                {
                    'robot': name,
                    'dof': n,
                    'field': field_name,
                    'median_us': float(np.median(tc)),
                    'p99_us': float(np.percentile(tc, 99)),
                    'impedance_median_us': float(np.median(ti)),
                    'ratio': float(np.median(tc) / np.median(ti)),
                }
            )
    return rows


def bench_pvfc(repeat: int = 20):
    """Return PVFC's law beside ours per call on the same states (two-link arm and Panda)."""
    from .control import PassiveController
    from .fields import ConstantField, PotentialField
    from .pvfc import PVFController

    rng = np.random.default_rng(7)
    rows = []
    for name, model in _robots():
        if model.n not in (2, 7):  # the benchmark arm and the largest one
            continue
        n = model.n
        w = np.ones(n)
        w[1::2] = -2.0
        pot = (
            PotentialField.task_space_quadratic(model, [0.0, 1.0], 1.0)
            if n == 2
            else PotentialField.joint_space_quadratic(model, np.full(n, 0.3), 1.0)
        )
        lo = np.where(np.isfinite(model.lower_limits), model.lower_limits, -2.0)
        hi = np.where(np.isfinite(model.upper_limits), model.upper_limits, 2.0)
        states = [(rng.uniform(lo, hi), rng.uniform(-1, 1, n)) for _ in range(200)]
        for field_name, field in (('constant', ConstantField(w)), ('potential', pot)):
            ours = PassiveController(model, field, 1.5)
            pvfc = PVFController(model, field, 1e6, check_E_bar=False)  # E_bar: any V fits

            def law(q, v, pvfc=pvfc):
                return pvfc.evaluate(q, v, 0.3).tau

            tp, to = _time_pair(law, ours.torque, states, repeat)
            rows.append({'robot': name, 'dof': n, 'field': field_name,
                         'pvfc_median_us': float(np.median(tp)),
                         'ours_median_us': float(np.median(to)),
                         'ratio': float(np.median(tp) / np.median(to))})
    return rows


# ---------------------------------------------------------------------- 2. closed loop
def _ceiling_nodes(ctx, n, energy_fields):
    """Return the echo nodes of the messaging ceiling: robot_sim's and the controller's topics."""
    return _echo_sim(ctx, n), _echo_controller(ctx, n, energy_fields)


def _echo_sim(ctx, n):
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from .nodes.common import COMMAND_QOS, STATE_QOS

    class EchoSim(Node):
        """Offer robot_sim's topics with an empty step: a command gets the next state + /clock."""

        def __init__(self):
            super().__init__('robot_sim', context=ctx)
            self.state_pub = self.create_publisher(JointState, 'joint_states', STATE_QOS)
            self.clock_pub = self.create_publisher(Clock, '/clock', 10)
            self.cmd_sub = self.create_subscription(
                Float64MultiArray, 'effort_controller/commands', self.on_cmd, COMMAND_QOS
            )
            self.msg = JointState()
            self.msg.name = [f'joint{i + 1}' for i in range(n)]
            self.clock = Clock()
            self.k = 0

        def on_cmd(self, msg):
            self.k += 1
            self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(
                self.k * 1_000_000, 1_000_000_000
            )
            self.msg.position = self.msg.velocity = self.msg.effort = msg.data
            self.clock.clock = self.msg.header.stamp
            self.clock_pub.publish(self.clock)
            self.state_pub.publish(self.msg)

    return EchoSim()


def _echo_controller(ctx, n, energy_fields):
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from .nodes.common import COMMAND_QOS, STATE_QOS
    from .nodes.passive_controller import ENERGY_FIELDS

    class EchoController(Node):
        """Offer passive_controller's topics with an empty law: a state gets a command + energy."""

        def __init__(self):
            super().__init__('passive_controller', context=ctx)
            self.cmd_pub = self.create_publisher(
                Float64MultiArray, 'effort_controller/commands', COMMAND_QOS
            )
            self.energy_pub = self.create_publisher(
                Float64MultiArray, 'passive_controller/energy', 10
            )
            self.create_subscription(JointState, 'joint_states', self.on_state, STATE_QOS)
            # The same messages as passive_controller's: the layouts carry the field and joint
            # names.
            self.cmd = Float64MultiArray()
            self.cmd.layout.dim = [
                MultiArrayDimension(
                    label='joints:' + ','.join(f'joint{i + 1}' for i in range(n)), size=n, stride=n
                )
            ]
            self.energy = Float64MultiArray()
            self.energy.layout.dim = [
                MultiArrayDimension(
                    label=','.join(ENERGY_FIELDS), size=energy_fields, stride=energy_fields
                )
            ]
            self.energy.data = [0.0] * energy_fields

        def on_state(self, msg):
            self.cmd.data = msg.position
            self.cmd_pub.publish(self.cmd)
            self.energy_pub.publish(self.energy)

    return EchoController()


def _loop_rate(
    kind: str, steps: int, recorder: bool, domain_id: int, controller: dict | None = None
) -> float:
    """Measure lockstep steps per second: 'ceiling' (empty callbacks) or 'closed' (the nodes)."""
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64MultiArray

    from .nodes.common import frozen_heap, isolated_graph
    from .nodes.passive_controller import ENERGY_FIELDS

    with tempfile.TemporaryDirectory() as tmp, isolated_graph(domain_id) as (ctx, ex, nodes):
        if kind == 'ceiling':
            sim, ctl = _ceiling_nodes(ctx, 2, len(ENERGY_FIELDS))
        else:
            sim, ctl = _closed_loop_nodes(ctx, recorder, controller)
        nodes += [ctl, sim]
        rec = None
        if recorder:
            from .nodes.mcap_recorder import McapRecorder

            rec = McapRecorder(
                context=ctx,
                parameter_overrides=[
                    Parameter('path', value=os.path.join(tmp, 'bench.mcap')),
                    Parameter('use_sim_time', value=True),
                ],
            )
            nodes.append(rec)
        for nd in nodes:
            ex.add_node(nd)
        end = time.monotonic() + 30
        _wait_matched(ex, sim, rec, end)
        if kind == 'ceiling':
            sim.on_cmd(Float64MultiArray(data=[0.0, 0.0]))
        while sim.k < 20 and time.monotonic() < end:  # warm up (the sim starts on its own)
            ex.spin_once(timeout_sec=0.1)
        with frozen_heap():  # as run_scenario runs its loop
            k0, t0 = sim.k, time.perf_counter()
            while sim.k - k0 < steps:
                ex.spin_once(timeout_sec=0.1)
            return (sim.k - k0) / (time.perf_counter() - t0)


def _closed_loop_nodes(ctx, recorder: bool, controller: dict | None):
    """Return robot_sim and passive_controller on Fig. 6 without its push (the steady cost)."""
    from rclpy.parameter import Parameter

    from . import scenario
    from .nodes.common import parameters_from_dict
    from .nodes.passive_controller import PassiveControllerNode
    from .nodes.robot_sim import RobotSim

    params = scenario.load(_config('fig6_lines'))
    ctl_p = dict(params['passive_controller'], **{'energy_correction.period': 1e-3})
    ctl = PassiveControllerNode(
        context=ctx, parameter_overrides=parameters_from_dict(dict(ctl_p, **(controller or {})))
    )
    sim_p = {k: v for k, v in params['robot_sim'].items() if not k.startswith('disturbance.')}
    sim_p['duration'] = 0.0  # no push: the loop's steady cost
    waits = [
        Parameter('wait_for_subscribers', value=2 if recorder else 1),
        Parameter('wait_for_clock_subscribers', value=2 if recorder else 0),
    ]
    sim = RobotSim(context=ctx, parameter_overrides=parameters_from_dict(sim_p) + waits)
    return sim, ctl


def _wait_matched(ex, sim, rec, end: float) -> None:
    """Spin until the sim's topics (and the recorder's, if any) are matched, or until ``end``."""
    need = ['joint_states', 'effort_controller/commands', 'passive_controller/energy', 'clock']
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
        if (
            sim.cmd_sub.get_publisher_count() >= 1
            and sim.state_pub.get_subscription_count() >= 1
            and (rec is None or rec.ready(need))
        ):
            return


def bench_closed_loop(steps: int = 5000, rounds: int = 2):
    domain = int(os.environ.get('ROS_DOMAIN_ID') or 150)
    rows = []
    for recorder in (False, True):
        best = {'ceiling': 0.0, 'closed': 0.0}
        for _ in range(rounds):  # alternate, keep each one's best: the least disturbed run
            for kind in ('ceiling', 'closed'):
                best[kind] = max(best[kind], _loop_rate(kind, steps, recorder, domain))
        rows.append(
            {
                'recorder': recorder,
                'ceiling_steps_per_s': best['ceiling'],
                'closed_steps_per_s': best['closed'],
                'fraction': best['closed'] / best['ceiling'],
            }
        )
    return rows


#: What a closed-loop step spends on the controller's optional work (section 2, second table).
FEATURES = (
    ('default (energy mode, energy topic)', {}),
    ('energy mode, no energy topic', {'publish_energy': False}),
    ('plain hold, energy topic', {'energy_correction.enabled': False}),
    ('plain hold, no energy topic', {'energy_correction.enabled': False, 'publish_energy': False}),
)


def bench_closed_loop_features(steps: int = 5000, rounds: int = 2):
    domain = int(os.environ.get('ROS_DOMAIN_ID') or 150)
    ceiling = max(_loop_rate('ceiling', steps, False, domain) for _ in range(rounds))
    rows = []
    for name, extra in FEATURES:
        rate = max(_loop_rate('closed', steps, False, domain, extra) for _ in range(rounds))
        rows.append(
            {
                'config': name,
                'steps_per_s': rate,
                'us_per_step': 1e6 / rate,
                'fraction': rate / ceiling,
            }
        )
    return ceiling, rows


# ---------------------------------------------------------------------- 3. real time
def _echo_main():
    """Answer each joint_states with a zero command at once (bench section 3's baseline)."""
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from std_msgs.msg import MultiArrayDimension

    from .nodes.common import command_label, COMMAND_QOS, make_executor, STATE_QOS

    rclpy.init()
    node = Node('passive_controller')
    pub = node.create_publisher(Float64MultiArray, 'effort_controller/commands', COMMAND_QOS)
    cmd = Float64MultiArray(data=[0.0, 0.0])
    cmd.layout.dim = [MultiArrayDimension(label='')]
    label = command_label(['joint1', 'joint2'])

    def answer(m):  # labelled with the state it answers, as robot_sim requires by default
        cmd.layout.dim[0].label = label + str(m.header.stamp.sec * 1_000_000_000
                                              + m.header.stamp.nanosec)
        pub.publish(cmd)

    node.create_subscription(JointState, 'joint_states', answer, STATE_QOS)
    ex = make_executor()
    ex.add_node(node)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass


def _realtime_run(controller: str, seconds: float, domain_id: int, extra=()) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with tempfile.TemporaryDirectory() as tmp:
        report = os.path.join(tmp, 'report.json')
        cfg = _config('fig6_lines')
        if controller == 'echo':
            ctl_cmd = [sys.executable, '-m', 'passive_compensation_ros.bench', '--echo']
        else:
            ctl_cmd = [
                sys.executable,
                '-m',
                'passive_compensation_ros.nodes.passive_controller',
                '--ros-args',
                '--params-file',
                cfg,
                '-p',
                'energy_correction.period:=0.001',
                *extra,
            ]
        ctl = subprocess.Popen(
            ctl_cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        try:
            sim = subprocess.run(
                [
                    sys.executable,
                    '-m',
                    'passive_compensation_ros.nodes.robot_sim',
                    '--ros-args',
                    '--params-file',
                    cfg,
                    '-p',
                    'mode:=realtime',
                    '-p',
                    f'duration:={seconds}',
                    '-p',
                    'disturbance.start:=[]',
                    '-p',
                    'disturbance.duration:=[]',
                    '-p',
                    'disturbance.torque:=[]',
                    '-p',
                    f'report_path:={report}',
                ],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                timeout=seconds + 60,
                text=True,
            )
        finally:
            ctl.terminate()
            ctl.wait(10)
        if sim.returncode != 0 or not os.path.exists(report):
            raise RuntimeError(f'robot_sim failed ({sim.returncode}): {sim.stderr[-2000:]}')
        with open(report) as f:
            return json.load(f)


def bench_realtime(seconds: float = 20.0):
    domain = int(os.environ.get('ROS_DOMAIN_ID') or 151)
    return {kind: _realtime_run(kind, seconds, domain) for kind in ('echo', 'passive_controller')}


# ---------------------------------------------------------------------- 4. energy vs rate
def bench_energy(duration: float = 5.0):
    from .integration import simulate
    from .nodes import run_scenario
    from .reference import scenario_reference

    cfg = _config('fig6_lines')
    tr, plant, _ = scenario_reference(cfg, duration=duration, samples_per_second=1000)
    ek = np.array([plant.kinetic_energy(q, v) for q, v in zip(tr.q, tr.qdot)])
    rows = {'continuous': float(np.ptp(ek) / ek[0])}
    with tempfile.TemporaryDirectory() as tmp:
        for rate in (100.0, 1000.0, 10000.0):
            for corr in (False, True):
                m = run_scenario.run(
                    cfg,
                    os.path.join(tmp, f'r{rate:g}{corr}'),
                    rate_hz=rate,
                    duration=duration,
                    figures=False,
                    quiet=True,
                    overrides={'passive_controller': {'energy_correction.enabled': corr}},
                )
                rows[(rate, corr)] = m['kinetic_drift']
                rows[(rate, corr, 'steps/s')] = m['steps_per_second']
    # The sim's integrator alone: free motion (tau = 0) from the Fig. 6 start, 20 s at 1 kHz.
    _, Q, V, _ = simulate(plant, None, tr.q[0], tr.qdot[0], 20.0, 1000.0)
    k = np.array([plant.kinetic_energy(q, v) for q, v in zip(Q, V)])
    rows['free_motion_rk4'] = float(np.ptp(k) / k[0])
    return rows


# ---------------------------------------------------------------------- 5. delay and jitter
DELAY_CASES = (
    ('on time', {}),
    ('command_delay 1', {'command_delay': 1}),
    ('command_delay 2', {'command_delay': 2}),
    ('late 0.2, burst 1', {'late_probability': 0.2, 'late_burst': 1}),
    ('late 0.2, burst 5', {'late_probability': 0.2, 'late_burst': 5}),
    ('late 0.2, burst 20', {'late_probability': 0.2, 'late_burst': 20}),
)


def bench_delays(duration: float = 20.0):
    """
    Run the delay and jitter cases of section 5 offline.

    Rows (case, scenario, metrics of the energy mode, of plain hold): the offline lockstep loop,
    which equals robot_sim's lockstep with the same channel to rounding (test_robot_sim).
    """
    from .reference import scenario_sampled

    rows = []
    for case, channel in DELAY_CASES:
        for name in ('fig6_lines', 'fig7_potential'):
            out = []
            for corr in (True, False):
                try:
                    out.append(
                        scenario_sampled(
                            _config(name),
                            1000.0,
                            correction=corr,
                            duration=duration,
                            channel=channel,
                        )[0]
                    )
                except ValueError as exc:  # the plant's state went non-finite
                    out.append({'diverged': str(exc)})
            rows.append((case, name, out[0], out[1]))
    return rows


def _delay_cell(m: dict, keys) -> str:
    if 'diverged' in m:
        return 'diverged'
    return ' / '.join(f'{m[k]:.1e}' for k in keys) + f', {m["final_misalignment_deg"]:.2g} deg'


# ---------------------------------------------------------------------- 6. real time under load
def _busy_loops(n=2):
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]


def _realtime_run_recorded(
    name: str, rate: float, correction: bool, seconds: float, domain_id: int
) -> dict:
    """
    Run a scenario in realtime across two processes and measure its energy.

    Fig. 6's push moved to half time; robot_sim and a recorder here, passive_controller in its own
    process; the kept energy (U_k, or U_k + U) of every state against E_0 plus the push's work.
    """
    from rclpy.parameter import Parameter

    from . import runs, scenario
    from .nodes.common import isolated_graph, parameters_from_dict
    from .nodes.mcap_recorder import McapRecorder
    from .nodes.robot_sim import RobotSim

    cfg = _config(name)
    ctl = _controller_process(cfg, rate, correction, domain_id)
    params = scenario.load(cfg)
    sim_p, pulses = _realtime_sim_parameters(params, rate, seconds)
    try:
        with tempfile.TemporaryDirectory() as tmp, isolated_graph(domain_id) as (ctx, ex, nodes):
            bag = os.path.join(tmp, 'run.mcap')
            rec = McapRecorder(
                context=ctx,
                parameter_overrides=[
                    Parameter('path', value=bag),
                    Parameter('topics', value=['joint_states']),
                ],
            )
            sim = RobotSim(context=ctx, parameter_overrides=parameters_from_dict(sim_p))
            nodes += [rec, sim]
            ex.add_node(rec)
            ex.add_node(sim)
            end = time.monotonic() + seconds * 3 + 60
            while not sim.finished.done() and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.01)
            stop = time.monotonic() + 0.5
            while time.monotonic() < stop:
                ex.spin_once(timeout_sec=0.01)
            report = sim.report()
            rec.close()
            t, Q, V, _, _ = runs.load(bag).joint_states()
    finally:
        early = ctl.poll()  # the controller's exit status if it ended before the run did
        ctl.terminate()
        ctl.wait(10)
    if len(t) < 2:
        raise RuntimeError(
            f'{name} at {rate:g} Hz: {len(t)} states recorded (the sim never started; the '
            f'controller process {"exited with " + str(early) if early is not None else "ran"})'
        )
    out, n_states = _kept_energy_deviation(params, sim.model, pulses, rate, t, Q, V)
    return dict(
        out,
        states=n_states,
        steps=report['steps'],
        timeouts=report['timeouts'],
        on_time_fraction=report.get('on_time_fraction', float('nan')),
    )


def _realtime_sim_parameters(params: dict, rate: float, seconds: float):
    """Return robot_sim's parameters for a realtime run and its pulses, the push at half time."""
    from . import scenario

    sim_p = dict(
        params['robot_sim'],
        mode='realtime',
        rate_hz=rate,
        duration=seconds,
        wait_for_subscribers=2,
    )
    pulses = scenario.pulses_from_params(sim_p, scenario.model_from_params(sim_p).n)
    if pulses:
        sim_p['disturbance.start'] = [seconds / 2]
        pulses = [(seconds / 2, pulses[0][1], pulses[0][2])]
    return sim_p, pulses


def _controller_process(cfg: str, rate: float, correction: bool, domain_id: int):
    """Start passive_controller in a process of its own on ``cfg``."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    args = [
        '--ros-args',
        '--params-file',
        cfg,
        '-p',
        f'energy_correction.enabled:={str(correction).lower()}',
        '-p',
        f'energy_correction.period:={1.0 / rate}',
    ]
    return subprocess.Popen(
        [sys.executable, '-m', 'passive_compensation_ros.nodes.passive_controller', *args],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _kept_energy_deviation(params, model, pulses, rate, t, Q, V) -> dict:
    """Return (max |E - E_0 - W_push| / E_0 of the energy the law keeps, states counted)."""
    from . import scenario
    from .analysis import energy_deviation

    start = int(np.argmax(t > 0)) - 1  # the handshake repeats the initial state
    t, Q, V = t[start:], Q[start:], V[start:]
    law = scenario.controller_from_params(params.get('passive_controller', {}), model)
    potential = law.field.has_potential
    E = np.array([(lambda e: e.total if potential else e.kinetic)(law.energies(q, v))
                  for q, v in zip(Q, V)])
    # The push's steps k0 <= k < k1, by the states' stamps (a realtime sim's overrun leaves states
    # out: positions in the arrays are not steps).
    k = np.round(t * rate).astype(int)[:-1]
    tau_e = np.zeros((len(t) - 1, model.n))
    for k0, k1, tau in scenario.pulse_steps(pulses, rate):
        tau_e[(k >= k0) & (k < k1)] = tau
    w = np.concatenate([[0.0], np.cumsum(np.einsum('ij,ij->i', tau_e, np.diff(Q, axis=0)))])
    return energy_deviation(t, E, w, [(s0, d) for s0, d, _ in pulses]), len(t)


def bench_realtime_load(seconds: float = 20.0, rates=(100.0, 500.0, 1000.0), load: int = 2):
    """
    Run Fig. 6 and Fig. 7 in realtime beside busy loops.

    Fig. 6 and Fig. 7 in realtime at each rate, energy mode and plain hold, ``load`` busy loops
    beside.
    """
    domain = int(os.environ.get('ROS_DOMAIN_ID') or 152)
    busy = _busy_loops(load)
    try:
        return [
            dict(
                scenario=name,
                rate=rate,
                correction=corr,
                **_realtime_run_recorded(name, rate, corr, seconds, domain),
            )
            for name in ('fig6_lines', 'fig7_potential')
            for rate in rates
            for corr in (True, False)
        ]
    finally:
        for b in busy:
            b.kill()


# ---------------------------------------------------------------------- report
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='passive_compensation_ros.bench',
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument('--only', default=','.join(map(str, SECTIONS)),
                    help='sections to run, e.g. 1,2')
    ap.add_argument('--steps', type=int, default=5000, help='section 2: steps per measurement')
    ap.add_argument(
        '--realtime-seconds', type=float, default=20.0, help='section 3: run length [s]'
    )
    ap.add_argument('--repeat', type=int, default=1, help='section 9: runs of each case')
    ap.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.echo:
        _echo_main()
        return 0
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    only = {int(x) for x in a.only.split(',')}
    unknown = only - set(SECTIONS)
    if unknown:
        ap.error(f'--only: no section(s) {sorted(unknown)} (1 to {len(SECTIONS)})')
    print(
        f'machine: {machine()}; executor: {os.environ.get("PCR_EXECUTOR", "events")}', flush=True
    )
    for k in sorted(only):
        SECTIONS[k](a)
    return 0


def _section_1(a) -> None:
    """Run and print section 1: the control law."""
    print(
        '\n1. control law, us per PassiveController.torque(q, qdot) vs impedance -dU - D qdot '
        '(same run)'
    )
    print(
        f'   {"robot":33s} {"DOF":>3s} {"field":9s} {"median":>7s} {"p99":>7s} '
        f'{"impedance":>9s} {"ratio":>6s}'
    )
    for r in bench_control_law():
        print(
            f'   {r["robot"]:33s} {r["dof"]:3d} {r["field"]:9s} {r["median_us"]:7.1f} '
            f'{r["p99_us"]:7.1f} '
            f'{r["impedance_median_us"]:9.1f} {r["ratio"]:6.2f}',
            flush=True,
        )


def _section_2(a) -> None:
    """Run and print section 2: the closed loop in lockstep."""
    print(
        '\n2. closed loop in lockstep, one process (steps/s; ceiling = the same topics, empty '
        'callbacks)'
    )
    print(f'   {"recorder":9s} {"ceiling":>9s} {"closed loop":>12s} {"fraction":>9s}')
    for r in bench_closed_loop(a.steps):
        print(
            f'   {str(r["recorder"]):9s} {r["ceiling_steps_per_s"]:9.0f} '
            f'{r["closed_steps_per_s"]:12.0f} '
            f'{100 * r["fraction"]:8.0f}%',
            flush=True,
        )
    ceiling, rows = bench_closed_loop_features(a.steps)
    print(
        f'   without the recorder, by controller configuration (ceiling {ceiling:.0f} '
        'steps/s, '
        f'{1e6 / ceiling:.0f} us/step):'
    )
    print(f'   {"configuration":38s} {"steps/s":>8s} {"us/step":>8s} {"fraction":>9s}')
    for r in rows:
        print(
            f'   {r["config"]:38s} {r["steps_per_s"]:8.0f} {r["us_per_step"]:8.0f} '
            f'{100 * r["fraction"]:8.0f}%',
            flush=True,
        )


def _section_3(a) -> None:
    """Run and print section 3: real time across processes."""
    print(
        '\n3. real time across processes: robot_sim realtime 1 kHz for '
        f'{a.realtime_seconds:g} s'
    )
    print(
        f'   {"answerer":20s} {"on time":>9s} {"p50 ms":>7s} {"p99 ms":>7s} {"max ms":>7s} '
        f'{"timeouts":>8s} '
        f'{"sim on time":>11s} {"on time then":>12s}'
    )
    for kind, r in bench_realtime(a.realtime_seconds).items():
        print(
            f'   {kind:20s} {100 * r["on_time_fraction"]:8.2f}% {r["latency_ms_p50"]:7.3f} '
            f'{r["latency_ms_p99"]:7.3f} {r["latency_ms_max"]:7.2f} {r["timeouts"]:8d} '
            f'{100 * r["full_period_fraction"]:10.2f}% '
            f'{100 * r["on_time_fraction_full_period"]:11.2f}%',
            flush=True,
        )
    print(
        '   (sim on time: states the sim published with >= 0.75 of the period left before its '
        'next tick;'
        ' on time then: the answers among those)'
    )


def _section_4(a) -> None:
    """Run and print section 4: energy accuracy against the rate."""
    print(
        '\n4. energy accuracy vs rate: Fig. 6 (no push, 5 s) kinetic drift, lockstep ROS loop'
    )
    r = bench_energy()
    print(f'   continuous reference (DOP853, same law): {r["continuous"]:.1e}')
    print(f'   {"rate":>7s} {"plain hold":>11s} {"energy mode":>12s} {"steps/s":>8s}')
    for rate in (100.0, 1000.0, 10000.0):
        print(
            f'   {rate:7.0f} {r[(rate, False)]:11.1e} {r[(rate, True)]:12.1e} '
            f'{r[(rate, True, "steps/s")]:8.0f}'
        )
    print(
        "   the sim's RK4 alone (free motion, tau = 0, 20 s at 1 kHz): "
        f'{r["free_motion_rk4"]:.1e}',
        flush=True,
    )


def _section_5(a) -> None:
    """Run and print section 5: energy under delay and jitter."""
    print(
        '\n5. energy under delay and jitter (robot_sim lockstep timing), Fig. 6 and Fig. 7, '
        '20 s at 1 kHz:'
    )
    print(
        '   max |E - E_0 - W_push| / E_0 (Fig. 6: before / after the push; Fig. 7: U_k + U), '
        'final angle to w'
    )
    print(f'   {"case":20s} {"scenario":15s} {"energy mode":>34s} {"plain hold":>34s}')
    for case, name, mode, plain in bench_delays():
        keys = (
            ('deviation_before_push', 'deviation_after_push')
            if name == 'fig6_lines'
            else ('deviation',)
        )
        print(
            f'   {case:20s} {name:15s} {_delay_cell(mode, keys):>34s} '
            f'{_delay_cell(plain, keys):>34s}',
            flush=True,
        )


def _section_6(a) -> None:
    """Run and print section 6: real time under load."""
    print(
        f'\n6. real time under load: {a.realtime_seconds:g} s across processes, two busy '
        'loops beside; '
        'max |E - E_0 - W_push| / E_0 (Fig. 6: U_k before / after the push at half time; Fig. '
        '7: U_k + U)'
    )
    print(
        f'   {"scenario":15s} {"rate":>6s} {"controller":12s} {"energy":>19s} {"on time":>8s} '
        f'{"timeouts":>8s}'
    )
    for r in bench_realtime_load(a.realtime_seconds):
        dev = (
            f'{r["deviation_before_push"]:.1e} / {r["deviation_after_push"]:.1e}'
            if 'deviation' not in r
            else f'{r["deviation"]:.1e}'
        )
        print(
            f'   {r["scenario"]:15s} {r["rate"]:6.0f} '
            f'{"energy mode" if r["correction"] else "plain hold":12s} '
            f'{dev:>19s} {100 * r["on_time_fraction"]:7.1f}% {r["timeouts"]:8d}',
            flush=True,
        )


def _section_7(a) -> None:
    """Run and print section 7: the PVFC baseline's law per call beside ours."""
    print('\n7. PVFC (Li-Horowitz) per call vs ours, us, same states (same run)')
    print(f'   {"robot":33s} {"DOF":>3s} {"field":9s} {"PVFC":>7s} {"ours":>7s} {"ratio":>6s}')
    for r in bench_pvfc():
        print(
            f'   {r["robot"]:33s} {r["dof"]:3d} {r["field"]:9s} {r["pvfc_median_us"]:7.1f} '
            f'{r["ours_median_us"]:7.1f} {r["ratio"]:6.2f}',
            flush=True,
        )


def bench_plants(steps: int = 2000):
    """One plant step (1 ms, zero-order hold) of our RK4 and of MuJoCo's, interleaved."""
    from .integration import RK4Integrator
    from .plants import MujocoIntegrator

    out = []
    rng = np.random.default_rng(0)
    for name, model in _robots():
        try:
            mj = MujocoIntegrator(model, 1e-3)
        except ValueError as exc:  # a model MuJoCo reads otherwise: say so, go on
            out.append({'robot': name, 'dof': model.n, 'skipped': str(exc)})
            continue
        rk = RK4Integrator(model, 1e-3)
        states = [(rng.uniform(-1, 1, model.n), rng.uniform(-1, 1, model.n)) for _ in range(50)]
        tau = np.zeros(model.n)
        t_rk, t_mj = _time_pair(lambda q, v: rk.step(q, v, tau), lambda q, v: mj.step(q, v, tau),
                                states, max(1, steps // 50))
        out.append({'robot': name, 'dof': model.n, 'rk4_us': float(np.median(t_rk)),
                    'mujoco_us': float(np.median(t_mj)),
                    'mass_matrix_error': mj.mass_matrix_error})
    return out


def _section_8(a) -> None:
    """Run and print section 8: the plants."""
    print('\n8. plant step (1 ms), us: our RK4 on Pinocchio vs MuJoCo RK4 (same run); '
          "MuJoCo's M(q) against Pinocchio's")
    print(f'   {"robot":33s} {"DOF":>3s} {"RK4":>7s} {"MuJoCo":>7s} {"M error":>9s}')
    for r in bench_plants():
        if 'skipped' in r:
            print(f'   {r["robot"]:33s} {r["dof"]:3d} skipped: {r["skipped"]}', flush=True)
            continue
        print(f'   {r["robot"]:33s} {r["dof"]:3d} {r["rk4_us"]:7.1f} {r["mujoco_us"]:7.1f} '
              f'{r["mass_matrix_error"]:9.1e}', flush=True)


SECTIONS = {
    1: _section_1,
    2: _section_2,
    3: _section_3,
    4: _section_4,
    5: _section_5,
    6: _section_6,
    7: _section_7,
    8: _section_8,
    9: lambda a: _deadline().section_9(a),
    10: lambda a: _deadline().section_10(a),
}


def _deadline():
    from . import bench_deadline

    return bench_deadline


if __name__ == '__main__':
    raise SystemExit(main())
