"""What the benchmark sections share: configurations, robots, timing, busy loops, energy."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time

import numpy as np

from ...model.resources import share_directories, share_path
from ...params import build


def config(name):
    return share_path(os.path.join('config', f'{name}.yaml'))


def machine() -> str:
    return (
        f'{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python '
        f'{platform.python_version()}, {platform.system()} {platform.release()}'
    )


def robots():
    import pinocchio as pin

    from ...model.robot import RobotModel

    out = [
        ('two-link arm', RobotModel.two_link()),
        ('planar 4-link', RobotModel.planar([0.5] * 4, [1.0] * 4)),
    ]
    robots = next(iter(share_directories('example-robot-data')), None)
    if robots:
        robots = os.path.join(robots, 'robots')
        ur5 = os.path.join(robots, 'ur_description', 'urdf', 'ur5_robot.urdf')
        panda = os.path.join(robots, 'panda_description', 'urdf', 'panda.urdf')
        if os.path.exists(ur5):
            out.append(('UR5 (URDF)', RobotModel.from_urdf(ur5)))
        if os.path.exists(panda):
            fingers = [n for n in pin.buildModelFromUrdf(panda).names if 'finger' in n]
            arm = RobotModel.from_urdf(panda, locked_joints=fingers)
            out.append(('Panda (URDF, fingers locked)', arm))
    return out


def time_pair(f, g, states, repeat):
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


def busy_loops(n=2):
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]


def realtime_sim_parameters(params: dict, rate: float, seconds: float):
    """Return robot_sim's parameters for a realtime run and its pulses, the push at half time."""
    sim_p = dict(
        params['robot_sim'],
        mode='realtime',
        rate_hz=rate,
        duration=seconds,
        wait_for_subscribers=2,
    )
    pulses = build.pulses_from_params(sim_p, build.model(sim_p).n)
    if pulses:
        sim_p['disturbance.start'] = [seconds / 2]
        pulses = [(seconds / 2, pulses[0][1], pulses[0][2])]
    return sim_p, pulses


def controller_process(cfg: str, rate: float, correction: bool, domain_id: int):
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


def kept_energy_deviation(params, model, pulses, rate, t, Q, V, push_work=None) -> dict:
    """
    Return (max |E - E_0 - W_push| / E_0 of the energy the law keeps, states counted).

    W_push from the recorded states' steps, or after the push the sim's exact ``push_work``
    (robot_sim's report: disturbance_work_j) if given. From the recorded states alone a state lost
    at a push's edge makes one interval span steps with and without the push, and its tau_e . dq
    is off by up to tau_e . qdot h per lost step: ~1e-3 of Fig. 6's energy, more than the energy
    mode's own drift (section 6's starved runs read as worse than plain hold after the push).
    """
    from ...analysis.metrics import energy_deviation
    start = int(np.argmax(t > 0)) - 1  # the handshake repeats the initial state
    t, Q, V = t[start:], Q[start:], V[start:]
    law = build.controller(params.get('passive_controller', {}), metric=model)
    potential = law.field.has_potential or law.barrier is not None  # U_k + U (+ U_b) is kept
    E = np.array([(lambda e: e.total if potential else e.kinetic)(law.energies(q, v))
                  for q, v in zip(Q, V)])
    # The push's steps k0 <= k < k1, by the states' stamps (a realtime sim's overrun leaves states
    # out: positions in the arrays are not steps).
    k = np.round(t * rate).astype(int)[:-1]
    tau_e = np.zeros((len(t) - 1, model.n))
    for k0, k1, tau in build.pulse_steps(pulses, rate):
        tau_e[(k >= k0) & (k < k1)] = tau
    w = np.concatenate([[0.0], np.cumsum(np.einsum('ij,ij->i', tau_e, np.diff(Q, axis=0)))])
    if push_work is not None and pulses:
        w[t > max(s0 + d for s0, d, _ in pulses) + 1e-9] = push_work
    return energy_deviation(t, E, w, [(s0, d) for s0, d, _ in pulses]), len(t)
