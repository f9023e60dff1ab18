"""
pvfc_controller: Li and Horowitz's passive velocity field control as a ROS node, the baseline.

The same topics as passive_controller (joint_states in, effort_controller/commands out, one
``~/energy`` message per sample), the same model and field parameters; V(q) is the field's w. The
fictitious flywheel's state lives in the node (passive_compensation_ros.pvfc.SampledPVFC).
"""

from __future__ import annotations

from array import array

from rcl_interfaces.msg import SetParametersResult

from .common import (
    ConfigError,
    guard_declared_ranges,
    run,
    value,
)
from .effort_controller import EffortControllerNode
from .. import build, parameter_schema
from ..pvfc import SampledPVFC

#: The fields of pvfc_controller/energy, in order. Energies in J, power in W, time in s.
ENERGY_FIELDS = (
    't',  # header.stamp of the joint_states sample [s]
    'kinetic',  # the robot's 1/2 qdot' M qdot, in the controller's model
    'flywheel',  # 1/2 m_r qdot_r^2
    'augmented',  # K_bar = kinetic + flywheel (constant in the continuous loop)
    'potential',  # U of a potential field (PVFC does not use it; for comparison)
    'beta',  # sqrt(K_bar / E_bar): qdot_bar -> beta V_bar
    'beta_error',  # |qdot_bar - beta V_bar| / |beta V_bar| in M_bar
    'power',  # tau . qdot of the published command (the robot's exchange with the flywheel)
    'power_augmented',  # qdot_bar' tau_bar: zero by skew symmetry, up to rounding
    'flywheel_velocity',  # qdot_r
    'V_r',  # the flywheel's part of the augmented field
    'exchange',  # work of the held torque on the robot over the interval that ended here [J]
    'deficit',  # energy the flywheel owes (K_bar above its balance by it) [J]
    'correction',  # lambda of the damping that hands an interval's work to the flywheel [1/s]
    'saturated',  # 1 if 1/2 V' M V >= E_bar here (V_r = 0)
    'limited',  # 1 if the torque limit scaled the command
)

#: Every field parameter (parameters/field.yaml) can change while the node runs.
FIELD_LIVE = tuple(parameter_schema.load('field'))
PARAMETERS_LIVE = (
    'E_bar',
    'gamma',
    'max_speed_change',
    *FIELD_LIVE,
    'torque_limit',
)


class PVFCControllerNode(EffortControllerNode):

    ENERGY_FIELDS = ENERGY_FIELDS

    def __init__(self, **kwargs):
        super().__init__('pvfc_controller', **kwargs)  # parameters, checks, model, then _setup

    def _setup(self) -> None:
        try:
            law, settings = build.pvfc(self._parameters_with({}), self.model)
            self.sampled = SampledPVFC(law, **settings)
        except ValueError as exc:
            raise ConfigError(f'parameter {exc}') from None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        guard_declared_ranges(self)
        self._start_io()
        self.get_logger().info(
            f'{self.model.describe()}; PVFC on field {law.field!r}, E_bar = {law.E_bar:g} J, '
            f'gamma = {law.gamma:g}, flywheel {law.m_r:g} kg m^2 ({settings["update"]} update); '
            f'commands in order {self.joints}'
        )

    def _parameters_with(self, changes: dict) -> dict:
        names = PARAMETERS_LIVE + (
            'flywheel_inertia', 'flywheel_velocity', 'flywheel_update', 'period'
        )
        return {n: changes[n] if n in changes else value(self, n) for n in names}

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in PARAMETERS_LIVE}
        if not changes:
            return SetParametersResult(successful=True)
        try:  # the flywheel keeps its state; the next sample uses the new law
            law, settings = build.pvfc(self._parameters_with(changes), self.model)
        except ValueError as exc:
            self.get_logger().warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        self.sampled.law = law
        self.sampled.max_speed_change = settings['max_speed_change']
        self.get_logger().info(
            'parameters set: ' + ', '.join(f'{k} = {v}' for k, v in changes.items())
        )
        return SetParametersResult(successful=True)

    def _command(self, stamp_ns: int, r):
        try:
            self._out = self.sampled.command(stamp_ns * 1e-9, r.q, r.qdot, r.effort)
        except ValueError as exc:
            return self._refuse(str(exc))
        except FloatingPointError as exc:
            return self._internal(str(exc))
        return self._out.tau

    def _publish_energy(self, stamp_ns, r):
        s, o = self.sampled, self._out
        self.energy.data = array(
            'd',
            [
                stamp_ns * 1e-9,
                o.kinetic,
                o.flywheel,
                o.augmented,
                float(s.law.field.U(s.law.model, r.q)),
                o.beta,
                o.beta_error,
                float(o.tau @ r.qdot),
                o.power,
                o.qdot_r,
                o.V_r,
                s.exchange,
                s.deficit,
                s.correction,
                float(o.saturated),
                float(o.limited),
            ],
        )
        self.energy_pub.publish(self.energy)


def main(args=None):
    raise SystemExit(run(PVFCControllerNode, args, schema='pvfc_controller', doc=__doc__))


if __name__ == '__main__':
    main()
