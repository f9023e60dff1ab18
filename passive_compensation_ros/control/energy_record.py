"""
The energy record (ROS-free): what passive_controller/energy and pvfc_controller/energy hold.

One table per controller, one row per field: its name (the message's label), its unit, how it is
computed (a Python expression over the sample) and what it means. The labels, the values and the
documentation are all made from it, so they cannot drift apart. The expressions are compiled once
into one function that returns the values in table order: no per-field call on the hot path.

The names the expressions use (``sample_values``'s arguments):
  t_ns      header.stamp of the joint_states sample [ns]
  e         the law's ``Energies`` at the sample (U_k, its parts along and across w, U)
  beta0     beta_0(q), eq. (13)
  ctrl      the law (``PassiveController``; PVFC: ``PVFController``)
  out       the energy mode's terms of this sample (``SampledTerms``; PVFC: its terms)
  mode      the energy mode itself (``SampledPassiveController``; PVFC: ``SampledPVFC``)
  qdot      the velocity the law used; ``q`` the position
  distance  the tip to the desired curve or the potential's target [m] (NaN: neither)
  priority  the SCHED_FIFO priority of the node's executor thread (0: normal)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True, kw_only=True)
class EnergyField:
    """One field of an energy message."""

    name: str
    unit: str
    value: str
    meaning: str


def _table(*rows) -> tuple:
    return tuple(EnergyField(name=n, unit=u, value=v, meaning=m) for n, u, v, m in rows)


#: passive_controller/energy. Energies in J, power in W, time in s.
PASSIVE = _table(
    ('t', 's', 't_ns * 1e-9', 'header.stamp of the joint_states sample'),
    ('kinetic', 'J', 'e.kinetic', "U_k = 1/2 <qdot, qdot>, eq. (7), in the controller's model"),
    ('kinetic_w', 'J', 'e.kinetic_w', '1/2 alpha^2 <w, w>: along w (NaN where |w| < w_min)'),
    ('kinetic_p', 'J', 'e.kinetic_p', '1/2 <p, p>: across w (NaN where |w| < w_min)'),
    ('potential', 'J', 'e.potential', 'U'),
    ('total', 'J', 'e.total', 'U_k + U'),
    ('power', 'W', 'float(out.tau @ qdot)', '<tau | qdot> of the published command'),
    ('power_a', 'W', 'float(out.law.tau_a @ out.law.qdot)',
     '<tau_a | qdot> at the state the law was evaluated for (the midpoint with the energy mode): '
     'zero by eq. (12) (power continuity), up to rounding'),
    ('beta0', '1', 'beta0', 'beta_0(q), eq. (13) (inf where |w| < w_min)'),
    ('beta', '1', 'ctrl.beta', 'the beta in use'),
    ('w_norm', 'rad/s', 'out.state.w_norm', '|w|'),
    ('switched_off', '1', 'float(out.law.switched_off)',
     '1 if |w| < w_min (footnote 1) where the law was evaluated: tau_a = 0'),
    ('limited', '1', 'float(out.law.limited)', "1 if the torque limit scaled the law's command"),
    ('enabled', '1', 'float(ctrl.enabled)', '1 if tau_a is on'),
    ('energy_error', 'J', 'out.energy_error',
     'e: energy sampling put in (> 0) or took out of (< 0) the robot so far (the energy mode)'),
    ('tank', 'J', 'out.tank',
     'max(0, -e): energy the loop lost that the correction may give back'),
    ('correction', '1/s', 'out.correction', 'lambda of tau + lambda g qdot'),
    ('steering', '1', 'out.steering', 'scale kept of tau_a by the steering bound (1 = all)'),
    ('clipped', '1', 'float(out.clipped)', '1 if the correction was bounded (part deferred)'),
    ('correcting', '1', 'float(mode.correct)', '1 if energy_correction.enabled'),
    ('fallback', '1', 'float(out.fallback)',
     '1 while the supervisor holds the plain law (the mode is off for now)'),
    ('delay', 'samples', 'float(out.delay)',
     'D: the longest age of an applied command seen; the plan removes e/(D+1)'),
    ('hold', 'samples', 'float(out.hold)',
     'H: the most intervals a command was held after its first'),
    ('skipped', '1', 'float(out.skipped is not None)',
     '1 if the interval that ended at this sample was left out of e as implausible'),
    ('uncertainty', 'J', 'mode.uncertainty',
     'the most energy e may have missed over gaps of lost states since it began'),
    ('distance', 'm', 'distance',
     "the tip to the desired curve or the potential's target (NaN: neither)"),
    ('speed_correction', '1/s', 'out.speed_correction',
     'lambda_s of tau_s = lambda_s g qdot (0: off or not needed; the speed regulator)'),
    ('speed_tank', 'J', 'out.speed_tank', "T: the energy the speed regulator's tank holds"),
    ('thread_priority', '1', 'float(priority)',
     "the SCHED_FIFO priority of the node's executor thread (0: normal)"),
    ('damping_power', 'W', 'out.damping_power',
     '<tau_d | qdot> of the damping in the command (<= 0; 0: damping.gain 0)'),
    ('damped', 'J', 'mode.damped',
     'the energy the damping took out of the robot so far, as the account measured it'),
    ('barrier', 'J', 'ctrl.barrier_energy(q)',
     "U_b: the joint-limit barrier's part of U (0: limits.margin 0)"),
)

#: pvfc_controller/energy.
PVFC = _table(
    ('t', 's', 't_ns * 1e-9', 'header.stamp of the joint_states sample'),
    ('kinetic', 'J', 'out.kinetic', "the robot's 1/2 qdot' M qdot, in the controller's model"),
    ('flywheel', 'J', 'out.flywheel', '1/2 m_r qdot_r^2'),
    ('augmented', 'J', 'out.augmented',
     'K_bar = kinetic + flywheel (constant in the continuous loop)'),
    ('potential', 'J', 'float(ctrl.field.U(ctrl.model, q))',
     'U of a potential field (PVFC does not use it; for comparison)'),
    ('beta', '1', 'out.beta', 'sqrt(K_bar / E_bar): qdot_bar -> beta V_bar'),
    ('beta_error', '1', 'out.beta_error', '|qdot_bar - beta V_bar| / |beta V_bar| in M_bar'),
    ('power', 'W', 'float(out.tau @ qdot)',
     "tau . qdot of the published command (the robot's exchange with the flywheel)"),
    ('power_augmented', 'W', 'out.power',
     "qdot_bar' tau_bar: zero by skew symmetry, up to rounding"),
    ('flywheel_velocity', 'rad/s', 'out.qdot_r', 'qdot_r'),
    ('V_r', 'rad/s', 'out.V_r', "the flywheel's part of the augmented field"),
    ('exchange', 'J', 'mode.exchange',
     'work of the held torque on the robot over the interval that ended here'),
    ('deficit', 'J', 'mode.deficit', 'energy the flywheel owes (K_bar above its balance by it)'),
    ('correction', '1/s', 'mode.correction',
     "lambda of the damping that hands an interval's work to the flywheel"),
    ('saturated', '1', 'float(out.saturated)', "1 if 1/2 V' M V >= E_bar here (V_r = 0)"),
    ('limited', '1', 'float(out.limited)', '1 if the torque limit scaled the command'),
)

#: passive_ds_controller/energy.
PASSIVE_DS = _table(
    ('t', 's', 't_ns * 1e-9', 'header.stamp of the joint_states sample'),
    ('kinetic', 'J', 'ctrl.model.kinetic_energy(q, qdot)',
     "U_k = 1/2 qdot' M qdot, in the controller's model"),
    ('tank', 'J', 'mode.tank', 's: the tank, after it paid the interval that ended here'),
    ('stored', 'J', 'out.stored',
     'lambda_1 V_c(x): what the conservative part of f stores (a target)'),
    ('storage', 'J', 'ctrl.model.kinetic_energy(q, qdot) + out.stored + mode.tank',
     'W = U_k + lambda_1 V_c + s: never rises but by external work (passivity)'),
    ('beta', '1', 'out.beta', "the share of f's non-conservative part commanded (1: all)"),
    ('power', 'W', 'float(out.tau @ qdot)', '<tau | qdot> of the published command'),
    ('damping_power', 'W', 'out.damping_power',
     "<tau_d | qdot> of D's and the null space's damping"),
    ('nonconservative_power', 'W', 'out.nonconservative_power',
     "beta (lambda_1 xdot . f_r + the posture's power): what the tank pays (< 0: it fills)"),
    ('discarded', 'J', 'mode.discarded', 'what a full tank let go so far'),
    ('deficit', 'J', 'mode.deficit',
     'what the tank owes (below 0 by it) after a missed prediction'),
    ('distance', 'm', 'ctrl.field.distance(out.x)', 'the tip to the curve or the target'),
    ('speed', 'm/s', 'float(np.linalg.norm(out.xdot))', "|xdot|: the tip's speed"),
    ('desired_speed', 'm/s', 'float(np.linalg.norm(out.f))', '|f(x)|'),
    ('limited', '1', 'float(out.limited)', '1 if the torque limit scaled the command'),
)

ARGUMENTS = 't_ns, e, beta0, ctrl, out, mode, q, qdot, distance, priority'


def labels(table) -> tuple:
    """Return the field names of a table, in order (the message's ``layout.dim[0].label``)."""
    return tuple(f.name for f in table)


def values_function(table):
    """Return f(t_ns, e, beta0, ctrl, out, mode, q, qdot, distance, priority) -> [values]."""
    body = ', '.join(f'({f.value})' for f in table)
    code = compile(f'lambda {ARGUMENTS}: [{body}]', f'<energy record of {len(table)}>', 'eval')
    return eval(code, {'np': np})  # noqa: S307 - our own table's expressions, not input


def markdown(table) -> str:
    """Return the table as Markdown (docs/interfaces.md)."""
    rows = ['| # | field | unit | computed as | meaning |', '| --- | --- | --- | --- | --- |']
    rows += [
        f'| {i} | `{f.name}` | {f.unit} | `{f.value}` | {f.meaning.replace("|", "&#124;")} |'
        for i, f in enumerate(table)
    ]
    return '\n'.join(rows)


ENERGY_FIELDS = labels(PASSIVE)
PVFC_ENERGY_FIELDS = labels(PVFC)
PASSIVE_DS_ENERGY_FIELDS = labels(PASSIVE_DS)


def document() -> str:
    """Return docs/energy_fields.md: both tables."""
    return '\n'.join([
        '# The energy messages, field by field',
        '',
        'Made from `passive_compensation_ros/control/energy_record.py` by `make docs`;',
        '`data[i]` is field `i` of `layout.dim[0].label`. "Computed as" is the expression the',
        "node evaluates, over the sample's names listed in that module's docstring.",
        '',
        '## passive_controller/energy',
        '',
        markdown(PASSIVE),
        '',
        '## pvfc_controller/energy',
        '',
        markdown(PVFC),
        '',
        '## passive_ds_controller/energy',
        '',
        markdown(PASSIVE_DS),
        '',
    ])


if __name__ == '__main__':
    print(document(), end='')
