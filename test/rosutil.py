"""In-process ROS helpers for the tests: an isolated context, an executor, spinning until."""

import os
import time

from conftest import ROOT
from passive_compensation_ros.nodes.parameters import parameters_from_dict
from passive_compensation_ros.nodes.runtime import isolated_graph
from passive_compensation_ros.params import scenario
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy


def ros_context():
    """Yield a context of its own on the session's domain id (conftest), shut down after."""
    return isolated_graph(int(os.environ['ROS_DOMAIN_ID']))


def add(executor, nodes, *new):
    """Put nodes on the executor (and in the list that ros_context tears down)."""
    nodes.extend(new)
    for n in new:
        executor.add_node(n)


def spin_until(executor, predicate, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return predicate()


def scenario_parameters(name: str, node: str, **overrides):
    params = scenario.load(ROOT / 'config' / f'{name}.yaml').get(node, {})
    params.update(overrides)
    return parameters_from_dict(params)


#: What a test listens with: reliable and keep-all, so that a test process the scheduler starves
#: for a while (a busy machine) still gets every message, late, instead of the newest 10.
KEEP_EVERY_MESSAGE = QoSProfile(
    history=HistoryPolicy.KEEP_ALL, depth=1000, reliability=ReliabilityPolicy.RELIABLE
)


class Collector(Node):
    """Subscribes to topics and keeps every message."""

    def __init__(self, ctx, topics: dict, name='collector'):
        super().__init__(name, context=ctx)
        self.msgs = {t: [] for t in topics}
        for topic, mtype in topics.items():
            self.create_subscription(
                mtype, topic, lambda m, t=topic: self.msgs[t].append(m), KEEP_EVERY_MESSAGE
            )


def fig6_nodes(ctx, **sim_overrides):
    """Return robot_sim and passive_controller on Fig. 6 (robot_sim's parameters overridden)."""
    from passive_compensation_ros.nodes.passive_controller import PassiveControllerNode
    from passive_compensation_ros.nodes.robot_sim import RobotSim

    sim = RobotSim(
        context=ctx,
        parameter_overrides=scenario_parameters('fig6_lines', 'robot_sim', **sim_overrides),
    )
    ctl = PassiveControllerNode(
        context=ctx, parameter_overrides=scenario_parameters('fig6_lines', 'passive_controller')
    )
    return sim, ctl


def realtime_fig6(ctx, rate_hz=200.0, duration=1.0):
    """robot_sim (realtime) + passive_controller on Fig. 6, and a collector of joint_states."""
    from sensor_msgs.msg import JointState

    sim, ctl = fig6_nodes(ctx, mode='realtime', rate_hz=rate_hz, duration=duration)
    return sim, ctl, Collector(ctx, {'joint_states': JointState})
