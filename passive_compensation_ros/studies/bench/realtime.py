"""Sections 3 and 6: real time across processes, against a bare echo and under load."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

from .common import (
    busy_loops,
    config,
    controller_process,
    kept_energy_deviation,
    realtime_sim_parameters,
)
from ...params import scenario
from ...recording import runs


def echo_main(priority: int = 0):
    """
    Answer each joint_states with a zero command at once (the baseline of sections 3 and 9).

    ``priority`` > 0: SCHED_FIFO at that priority and memory locked first, as the nodes' defaults
    ask (before rclpy starts DDS, so that its threads inherit it). The command has the state's
    own joints, so it serves any arm.
    """
    from ... import realtime

    if priority:
        realtime.apply(priority, lock_memory=True)
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from std_msgs.msg import MultiArrayDimension

    from ...nodes.runtime import make_executor
    from ...nodes.wire import command_label, COMMAND_QOS, STATE_QOS

    rclpy.init()
    node = Node('passive_controller')
    pub = node.create_publisher(Float64MultiArray, 'effort_controller/commands', COMMAND_QOS)
    cmd = Float64MultiArray()
    cmd.layout.dim = [MultiArrayDimension(label='')]
    label = [None, '']  # (the joints answered, their label)

    def answer(m):  # labelled with the state it answers, as robot_sim requires by default
        if m.name != label[0]:
            label[0], label[1] = list(m.name), command_label(m.name)
            cmd.data = [0.0] * len(m.name)
        cmd.layout.dim[0].label = label[1] + str(m.header.stamp.sec * 1_000_000_000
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
        cfg = config('fig6_lines')
        if controller == 'echo':
            ctl_cmd = [sys.executable, '-m', 'passive_compensation_ros.studies.bench', '--echo']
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


def spin_for(ex, seconds: float) -> None:
    """Spin the executor for ``seconds``."""
    stop = time.monotonic() + seconds
    while time.monotonic() < stop:
        ex.spin_once(timeout_sec=0.01)


def bench_realtime(seconds: float = 20.0):
    domain = int(os.environ.get('ROS_DOMAIN_ID') or 151)
    return {kind: _realtime_run(kind, seconds, domain) for kind in ('echo', 'passive_controller')}


def _realtime_run_recorded(
    name: str, rate: float, correction: bool, seconds: float, domain_id: int
) -> dict:
    """
    Run a scenario in realtime across two processes and measure its energy.

    Fig. 6's push moved to half time; robot_sim and a recorder here, passive_controller in its own
    process; the kept energy (U_k, or U_k + U) of every state against E_0 plus the push's work.
    """
    from rclpy.parameter import Parameter

    from ...nodes.mcap_recorder import McapRecorder
    from ...nodes.parameters import parameters_from_dict
    from ...nodes.robot_sim import RobotSim
    from ...nodes.runtime import isolated_graph

    cfg = config(name)
    ctl = controller_process(cfg, rate, correction, domain_id)
    params = scenario.load(cfg)
    sim_p, pulses = realtime_sim_parameters(params, rate, seconds)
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
            spin_for(ex, 0.5)  # the recorder takes the last states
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
    out, n_states = kept_energy_deviation(params, sim.model, pulses, rate, t, Q, V,
                                          push_work=report['disturbance_work_j'])
    return dict(
        out,
        states=n_states,
        steps=report['steps'],
        timeouts=report['timeouts'],
        on_time_fraction=report.get('on_time_fraction', float('nan')),
    )


def bench_realtime_load(seconds: float = 20.0, rates=(100.0, 500.0, 1000.0), load: int = 2):
    """
    Run Fig. 6 and Fig. 7 in realtime beside busy loops.

    At each rate, energy mode and plain hold, ``load`` busy loops beside.
    """
    domain = int(os.environ.get('ROS_DOMAIN_ID') or 152)
    busy = busy_loops(load)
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


def section_3(a) -> None:
    """Run and print section 3: real time across processes."""
    print(
        '\n3. real time across processes: robot_sim realtime 1 kHz for '
        f'{a.realtime_seconds:g} s'
    )
    print(
        f'   {"answerer":20s} {"on time":>9s} {"p50 ms":>7s} {"p99 ms":>7s} {"max ms":>7s} '
        f'{"timeouts":>8s} {"sim on time":>11s} {"on time then":>12s}'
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
        'next tick; on time then: the answers among those)'
    )


def section_6(a) -> None:
    """Run and print section 6: real time under load."""
    print(
        f'\n6. real time under load: {a.realtime_seconds:g} s across processes, two busy loops '
        'beside; max |E - E_0 - W_push| / E_0 (Fig. 6: U_k before / after the push at half '
        'time; Fig. 7: U_k + U)'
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
