"""
One builder: a node's parameters (names of its schema) -> the core objects (ROS-free).

The nodes, run_scenario, the offline loops and the analysis all build their model, field,
controller, energy mode and simulated robot here, from the same parameter dictionaries, with the
schema's defaults for what a dictionary leaves out (params/*.yaml): nothing is written twice.
"""

from __future__ import annotations

import os

from . import schema as parameter_schema
from ..control.passive import PassiveController
from ..fields.constant import ConstantField
from ..fields.potential import PotentialField


def _with_defaults(node: str, p: dict) -> dict:
    return dict(parameter_schema.defaults(node), **p)


def model(p: dict):
    """Return the RobotModel of a node's ``model.*`` parameters ('' urdf: the built-in arm)."""
    from ..model.robot import RobotModel

    p = dict(parameter_schema.defaults_of('model'), **p)
    urdf, gravity, tip = p['model.urdf'], bool(p['model.gravity']), p['model.tip_frame']
    text = p['model.robot_description']
    lock = {'locked_joints': list(p['model.locked_joints']),
            'locked_positions': list(p['model.locked_positions'])}
    if urdf and text:
        raise ValueError('give model.urdf or model.robot_description, not both')
    if text:
        return RobotModel.from_urdf_string(text, tip or None, gravity=gravity, **lock)
    if urdf:
        return RobotModel.from_urdf(urdf_file(urdf), tip or None, gravity=gravity, **lock)
    if lock['locked_joints'] or lock['locked_positions']:
        raise ValueError('model.locked_joints: the built-in arm has no joints to lock')
    lengths = [float(x) for x in p['model.link_lengths']]
    masses = [float(x) for x in p['model.link_masses']]
    if len(lengths) == 2 and len(masses) == 2:
        arm = RobotModel.two_link(*lengths, *masses, gravity=gravity)
    else:
        arm = RobotModel.planar(lengths, masses, gravity=gravity)
    if tip and tip != arm.tip_frame:
        raise ValueError(
            f"model.tip_frame '{tip}' is not in the built-in arm (its tip frame is 'tip')"
        )
    return arm


def urdf_file(urdf: str) -> str:
    """Return the file of model.urdf: a path, package://pkg/..., or one in this package."""
    from ..model.resources import resolve_urdf, share_path

    if urdf.startswith('package://') or os.path.exists(urdf):
        return resolve_urdf(urdf)
    return resolve_urdf(share_path(urdf))


def controller(p: dict, own=None, metric=None, changed=()) -> PassiveController:
    """
    Return the PassiveController of passive_controller parameters.

    ``own``: the controller's model (built from ``p`` if None); the field (w = g^-1 dU for a
    potential) is always defined with it. ``metric``: another model to evaluate the law with (the
    true arm, for analysis). ``changed``: the names being set live: field.w is always checked, the
    potential when it is in use or being changed, so a value is refused when it is set, not later
    when field.type switches to it. Every ValueError names the parameter it is about.
    """
    p = _with_defaults('passive_controller', p)
    own = own if own is not None else model(p)
    limits = p['torque_limit'] or own.default_torque_limits
    return PassiveController(
        metric if metric is not None else own,
        field(p, own, changed),
        p['beta'],
        w_min=p['w_min'],
        torque_limit=limits,
        enabled=p['enabled'],
        barrier=barrier(p, own, limits),
    )


def barrier(p: dict, own, torque_limit):
    """Return the JointBarrier of ``limits.*`` on the model ``own``, or None (margin 0)."""
    from ..control.barrier import JointBarrier
    from ..control.passive import per_joint_limits

    if not p['limits.margin']:
        return None
    return JointBarrier(own, p['limits.margin'], p['limits.stiffness'],
                        per_joint_limits(torque_limit, own.n))


def field(p: dict, own, changed=()):
    """
    Return the CurveField of the ``field.*`` / ``potential.*`` parameters on the model ``own``.

    ``changed``: as for controller().
    """
    kind = p['field.type']
    if kind not in ('constant', 'potential', 'task_curve'):
        raise ValueError(
            f"field.type must be 'constant', 'potential' or 'task_curve', got '{kind}'"
        )
    if kind == 'task_curve' or any(k.startswith('curve.') for k in changed):
        curve = _task_curve(p, own)
        if kind == 'task_curve':
            return curve
    w = ConstantField(p['field.w'])
    # field.w of another robot (the default's 2 entries on a 6-DOF arm) waits while a potential
    # field is in use and field.w is not being set.
    if kind == 'constant' or 'field.w' in changed or len(p['field.w']) == own.n:
        w.check(own)
    if kind == 'potential' or any(k.startswith('potential.') for k in changed):
        potential = _potential(p, own)
        if kind == 'potential':
            return potential
    return w


def _task_curve(p: dict, own):
    from ..fields.task_curve import TaskCurveField

    d = parameter_schema.defaults_of('field')
    return TaskCurveField(own, **_group(dict(d, **p), 'curve.'))


def _group(p: dict, prefix: str) -> dict:
    """Return the parameters named ``prefix``* as keyword arguments (the prefix stripped)."""
    return {k[len(prefix):]: v for k, v in p.items() if k.startswith(prefix)}


def _potential(p: dict, own):
    space = p.get('potential.space', 'task')
    if space == 'joint':
        q_star = list(p.get('potential.q_star') or [0.0] * own.n)
        return PotentialField.joint_space_quadratic(own, q_star, p['potential.mu'])
    if space != 'task':
        raise ValueError(f"potential.space must be 'task' or 'joint', got '{space}'")
    return PotentialField.task_space_quadratic(own, p['potential.target'], p['potential.mu'])


def pvfc(p: dict, own=None, check_E_bar=None):
    """Return (PVFController, SampledPVFC settings) of pvfc_controller parameters."""
    from ..control.pvfc import PVFController

    p = _with_defaults('pvfc_controller', p)
    own = own if own is not None else model(p)
    law = PVFController(
        own,
        field(p, own),
        p['E_bar'],
        p['gamma'],
        p['flywheel_inertia'],
        torque_limit=p['torque_limit'] or own.default_torque_limits,
        check_E_bar=p['E_bar_check'] if check_E_bar is None else check_E_bar,
    )
    settings = {
        'qdot_r': p['flywheel_velocity'],
        'update': p['flywheel_update'],
        'max_speed_change': p['max_speed_change'],
        'period': p['period'] or None,
    }
    return law, settings


def passive_ds(p: dict, own=None):
    """
    Return (PassiveDS, SampledPassiveDS settings) of passive_ds_controller parameters.

    The field must be a task-space one: field.type task_curve (f = ds.speed v(x)) or potential
    with potential.space task (f = -ds.target_gain (x - potential.target)).
    """
    from ..control.passive_ds import DSField, PassiveDS

    p = _with_defaults('passive_ds_controller', p)
    own = own if own is not None else model(p)
    kind = p['field.type']
    if kind == 'task_curve':
        f = DSField(curve=_task_curve(p, own), speed=p['ds.speed'])
    elif kind == 'potential' and p['potential.space'] == 'task':
        _potential(p, own)  # the target checked as passive_controller checks it (reach)
        f = DSField(target=p['potential.target'], gamma=p['ds.target_gain'])
    else:
        raise ValueError(
            'field.type: passive DS needs a task-space field (task_curve, or potential with '
            f'potential.space task), got {kind!r}'
            + (f" with potential.space {p['potential.space']!r}" if kind == 'potential' else ''))
    law = PassiveDS(own, f, p['ds.lambda1'], p['ds.lambda2'], p['ds.null_damping'],
                    torque_limit=p['torque_limit'] or own.default_torque_limits,
                    posture_stiffness=p['ds.posture_stiffness'], q_rest=p['curve.q_rest'])
    return law, {'tank_max': p['ds.tank_max'], 'tank_min': p['ds.tank_min'],
                 'tank_initial': p['ds.tank_initial']}


def correction_settings(p: dict) -> dict:
    """Return SampledPassiveController's settings from the ``energy_correction.*`` parameters."""
    p = _with_defaults('passive_controller', p)
    prefix = 'energy_correction.'
    out = {k[len(prefix):]: v for k, v in p.items() if k.startswith(prefix)}
    out['correct'] = out.pop('enabled')
    out['period'] = out['period'] or None  # 0: learned from the stamps
    return out


def sampled(p: dict, law=None, *, speed_regulator=None, **settings):
    """
    Return the energy mode (SampledPassiveController) of passive_controller parameters.

    The law (``controller(p)`` if None), ``energy_correction.*``, ``speed.*``, ``damping.*``,
    ``beta_auto.*`` and ``state_timeout``, as the node builds it; ``settings`` override (e.g.
    ``period=1 / rate`` of an offline loop, ``correct=False`` for plain hold).
    """
    from ..control.energy_mode import SampledPassiveController

    p = _with_defaults('passive_controller', p)
    return SampledPassiveController(
        law if law is not None else controller(p),
        max_gap=p['state_timeout'],
        speed=speed_regulator if speed_regulator is not None else speed(p),
        damping=damping(p),
        beta_auto=beta_auto(p),
        **dict(correction_settings(p), **settings),
    )


def beta_auto(p: dict):
    """Return the BetaAuto of the ``beta_auto.*`` parameters (enabled false: off, but ready)."""
    from ..control.beta_auto import BetaAuto

    p = _with_defaults('passive_controller', p)
    return BetaAuto(**_group(p, 'beta_auto.'))


def damping(p: dict):
    """Return the Damping of the ``damping.*`` parameters (gain 0: off, but ready)."""
    from ..control.damping import Damping

    p = _with_defaults('passive_controller', p)
    return Damping(**_group(p, 'damping.'))


def speed(p: dict):
    """Return the SpeedRegulator of the ``speed.*`` parameters (target 0: off, but ready)."""
    from ..control.speed import SpeedRegulator

    p = _with_defaults('passive_controller', p)
    return SpeedRegulator(**_group(p, 'speed.'))


def simulated_robot(p: dict, arm=None):
    """
    Return the SimulatedRobot of robot_sim parameters (initial state, rate, limits, pulses).

    ``arm``: the plant's model (built from ``p`` if None). Every ValueError names the parameter.
    """
    from ..sim.robot import SimulatedRobot

    p = _with_defaults('robot_sim', p)
    arm = arm if arm is not None else model(p)
    n = arm.n
    q0 = _vector('initial.q', p['initial.q'] or [0.0] * n, n)
    qdot0 = _vector('initial.qdot', p['initial.qdot'] or [0.0] * n, n)
    pulses = pulse_steps(pulses_from_params(p, n), p['rate_hz'])
    return SimulatedRobot(
        arm,
        p['rate_hz'],
        q0,
        qdot0,
        substeps=p['substeps'],
        max_command=p['max_command'],
        max_disturbance=p['max_disturbance'],
        pulses=pulses,
        sensor=sensor(p, n),
        integrator=plant(p, arm),
    )


def plant(p: dict, arm):
    """Return the integrator of robot_sim's ``plant.*`` parameters: ours (RK4) or MuJoCo's."""
    from ..sim.plants import Environment, JointFriction, JointStops, MujocoIntegrator
    from ..sim.robot import RK4Integrator

    p = _with_defaults('robot_sim', p)
    friction = JointFriction(arm.n, p['plant.joint_damping'], p['plant.joint_friction'],
                             p['plant.friction_velocity'])
    env = Environment(p['environment.box_center'], p['environment.box_size'],
                      p['environment.timeconst'], p['environment.dampratio'],
                      p['environment.friction'], p['environment.tip_radius'])
    dt = 1.0 / p['rate_hz']
    if p['plant.type'] == 'rk4':
        if p['plant.urdf_dynamics'] or p['plant.mjcf'] or env.on:
            raise ValueError('plant.urdf_dynamics, plant.mjcf and environment.* need plant.type: '
                             'mujoco (our RK4 plant has no contact)')
        stops = (JointStops(arm, dt / p['substeps'], list(p['initial.q']) or [0.0] * arm.n)
                 if p['plant.joint_limits'] else None)
        return RK4Integrator(arm, dt, p['substeps'], friction, stops)
    if p['plant.type'] != 'mujoco':
        raise ValueError(f"plant.type must be 'rk4' or 'mujoco', not {p['plant.type']!r}")
    try:
        import mujoco  # noqa: F401 - only to say how to get it
    except ImportError:
        raise ValueError(
            'plant.type: mujoco needs MuJoCo: pip install mujoco==4.0.1 (Python 3.11 or newer)'
        ) from None
    return MujocoIntegrator(arm, dt, p['substeps'], friction=friction,
                            urdf_dynamics=p['plant.urdf_dynamics'], mjcf=p['plant.mjcf'],
                            environment=env, joint_limits=p['plant.joint_limits'])


def sensor(p: dict, n: int):
    """Return robot_sim's Sensor (what joint_states reports) from its ``sensor.*`` parameters."""
    from ..sim.sensors import Sensor

    p = _with_defaults('robot_sim', p)
    return Sensor(n, p['rate_hz'], **_group(p, 'sensor.'))


def channel(p: dict, n: int):
    """Return robot_sim's CommandChannel (its lockstep timing) from its parameters."""
    from ..sim.channel import CommandChannel

    p = _with_defaults('robot_sim', p)
    return CommandChannel(
        n, p['command_delay'], p['late_probability'], p['late_burst'], p['late_seed']
    )


def _vector(name: str, values, n: int):
    import numpy as np

    v = np.asarray(values, dtype=float)
    if v.shape != (n,):
        raise ValueError(f'{name} must have {n} entries, got {v.size}')
    if not np.all(np.isfinite(v)):
        raise ValueError(f'{name} must be finite, got {v.tolist()}')
    return v


def pulses_from_params(p: dict, n: int):
    """
    [(start, duration, torque)] from robot_sim's parallel disturbance arrays (n torques per pulse).

    ValueError naming the parameters if they do not fit together or are not finite.
    """
    import numpy as np

    start = p.get('disturbance.start', []) or []
    dur = p.get('disturbance.duration', []) or []
    torque = p.get('disturbance.torque', []) or []
    if len(dur) != len(start) or len(torque) != n * len(start):
        raise ValueError(
            f"disturbance pulses: 'disturbance.start' ({len(start)}), 'disturbance.duration' "
            f"({len(dur)}) and 'disturbance.torque' ({len(torque)} = {n} per pulse expected) do "
            'not fit together'
        )
    pulses = []
    for i, (s, d) in enumerate(zip(start, dur)):
        tau = np.array(torque[i * n:][:n], dtype=float)
        if not (np.isfinite(s) and np.isfinite(d) and d > 0 and np.all(np.isfinite(tau))):
            raise ValueError(
                f'disturbance pulse {i}: start {s}, duration {d} (> 0), torque {tau.tolist()} '
                'must be finite'
            )
        pulses.append((float(s), float(d), tau))
    return pulses


def pulse_steps(pulses, rate_hz: float):
    """
    Return the steps each disturbance pulse acts on, [(k0, k1, torque)].

    [(k0, k1, torque)]: a pulse acts on the steps k0 <= k < k1 whose start t_k = k / rate_hz lies
    in [start, start + duration) (robot_sim's rule; 1e-6 of a step forgives rounding in the YAML).
    """
    import numpy as np

    return [
        (int(np.ceil(s * rate_hz - 1e-6)), int(np.ceil((s + d) * rate_hz - 1e-6)), tau)
        for s, d, tau in pulses
    ]
