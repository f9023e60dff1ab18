"""
Bench section 10: the controller node's callback, from the JointState to the command published.

The callback's time from the state's arrival (its bytes, before they are decoded) to the command's
publication, p50/p99, in lockstep in one process, for Fig. 6, the two-link circle and the Panda
circle, with and without the energy mode and its topic, against the period.
"""

from __future__ import annotations

import os
import time

import numpy as np

from . import common


class _Timed:
    """Wrap an object; record perf_counter_ns when ``name`` is called (entry or return)."""

    def __init__(self, inner, name: str, marks: list, at_return: bool):
        self._inner, self._name, self._marks, self._ret = inner, name, marks, at_return

    def __getattr__(self, attr):
        f = getattr(self._inner, attr)
        if attr != self._name:
            return f

        def timed(*args, **kw):
            if not self._ret:
                self._marks.append(time.perf_counter_ns())
            out = f(*args, **kw)
            if self._ret:
                self._marks.append(time.perf_counter_ns())
            return out
        return timed

    def __setattr__(self, attr, v):
        if attr.startswith('_'):
            object.__setattr__(self, attr, v)
        else:
            setattr(self._inner, attr, v)


CALLBACK_CASES = (
    ('energy mode + topic', {}, True),
    ('energy mode', {}, False),
    ('plain hold', {'energy_correction.enabled': False}, False),
)


def callback_times(config: str, extra: dict, listened: bool, steps: int = 3000,
                   domain_id: int = 171) -> dict:
    """
    Time passive_controller's callback from the state's reading to the command's publication.

    Lockstep Fig.-6-style loop in one process (robot_sim and the controller on config); the clock
    starts where the callback takes the JointState's bytes (before they are decoded) and stops
    when the command publish returns.
    """
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64MultiArray

    from ...nodes.parameters import parameters_from_dict
    from ...nodes.passive_controller import PassiveControllerNode
    from ...nodes.robot_sim import RobotSim
    from ...nodes.runtime import frozen_heap, isolated_graph
    from ...params import scenario

    params = scenario.load(common.config(config))
    rate = float(params['robot_sim'].get('rate_hz', 1000.0))
    ctl_p = dict(params['passive_controller'], **{'energy_correction.period': 1.0 / rate},
                 **extra)
    sim_p = {k: v for k, v in params['robot_sim'].items() if not k.startswith('disturbance.')}
    sim_p.update(duration=0.0, mode='lockstep')
    with isolated_graph(domain_id) as (ctx, ex, nodes):
        ctl = PassiveControllerNode(context=ctx, parameter_overrides=parameters_from_dict(ctl_p))
        sim = RobotSim(context=ctx, parameter_overrides=parameters_from_dict(sim_p) + [
            Parameter('wait_for_subscribers', value=1)])
        nodes += [ctl, sim]
        if listened:
            sink = ctl.create_subscription(Float64MultiArray, '~/energy', lambda m: None, 10)
            assert sink is not None
        enter, leave = [], []
        numbers = ctl._state_numbers  # the callback's first step, before the bytes are decoded

        def entered(data):
            enter.append(time.perf_counter_ns())
            return numbers(data)

        ctl._state_numbers = entered
        ctl.cmd_pub = _Timed(ctl.cmd_pub, 'publish', leave, at_return=True)
        for nd in nodes:
            ex.add_node(nd)
        end = time.monotonic() + 60
        while sim.k < 50 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.1)
        with frozen_heap():
            enter.clear(), leave.clear()
            while len(leave) < steps and time.monotonic() < end + 120:
                ex.spin_once(timeout_sec=0.1)
    n = min(len(enter), len(leave))
    d = (np.array(leave[:n]) - np.array(enter[:n])) * 1e-3  # us
    period_us = 1e6 / rate
    return {'p50_us': float(np.median(d)), 'p99_us': float(np.percentile(d, 99)),
            'max_us': float(d.max()), 'period_us': period_us, 'samples': n}


def section_10(a) -> None:
    print('\n10. passive_controller callback, JointState bytes -> command published, us (lockstep,'
          " one process; % of the period at the scenario's rate)")
    print(f'   {"scenario":16s} {"configuration":20s} {"p50":>7s} {"p99":>7s} {"p99/period":>10s}')
    domain = int(os.environ.get('ROS_DOMAIN_ID') or 171)
    for config in ('fig6_lines', 'two_link_circle', 'panda_circle'):
        for name, extra, listened in CALLBACK_CASES:
            r = callback_times(config, extra, listened, domain_id=domain)
            print(f'   {config:16s} {name:20s} {r["p50_us"]:7.1f} {r["p99_us"]:7.1f} '
                  f'{100 * r["p99_us"] / r["period_us"]:9.1f}%', flush=True)
