"""Section 2: the closed loop in lockstep, one process, against the messaging ceiling."""

from __future__ import annotations

import os
import tempfile
import time

from .common import config
from ...params import scenario


def _ceiling_nodes(ctx, n, energy_fields):
    """Return the echo nodes of the messaging ceiling: robot_sim's and the controller's topics."""
    return _echo_sim(ctx, n), _echo_controller(ctx, n, energy_fields)


def _echo_sim(ctx, n):
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from ...nodes.wire import COMMAND_QOS, STATE_QOS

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

    from ...control.energy_record import ENERGY_FIELDS
    from ...nodes.wire import COMMAND_QOS, STATE_QOS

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

    from ...control.energy_record import ENERGY_FIELDS
    from ...nodes.runtime import frozen_heap, isolated_graph

    with tempfile.TemporaryDirectory() as tmp, isolated_graph(domain_id) as (ctx, ex, nodes):
        if kind == 'ceiling':
            sim, ctl = _ceiling_nodes(ctx, 2, len(ENERGY_FIELDS))
        else:
            sim, ctl = _closed_loop_nodes(ctx, recorder, controller)
        nodes += [ctl, sim]
        rec = None
        if recorder:
            from ...nodes.mcap_recorder import McapRecorder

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

    from ...nodes.parameters import parameters_from_dict
    from ...nodes.passive_controller import PassiveControllerNode
    from ...nodes.robot_sim import RobotSim
    params = scenario.load(config('fig6_lines'))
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


def section_2(a) -> None:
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
        f'   without the recorder, by controller configuration (ceiling {ceiling:.0f} steps/s, '
        f'{1e6 / ceiling:.0f} us/step):'
    )
    print(f'   {"configuration":38s} {"steps/s":>8s} {"us/step":>8s} {"fraction":>9s}')
    for r in rows:
        print(
            f'   {r["config"]:38s} {r["steps_per_s"]:8.0f} {r["us_per_step"]:8.0f} '
            f'{100 * r["fraction"]:8.0f}%',
            flush=True,
        )
