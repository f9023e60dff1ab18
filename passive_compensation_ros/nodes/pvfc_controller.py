"""
pvfc_controller: Li and Horowitz's passive velocity field control as a ROS node, the baseline.

The same topics as passive_controller (joint_states in, effort_controller/commands out, one
``~/energy`` message per sample), the same model and field parameters; V(q) is the field's w. The
fictitious flywheel's state lives in the node (passive_compensation_ros.control.pvfc.SampledPVFC).
"""

from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult

from .effort_controller import EffortControllerNode
from .parameters import ConfigError, guard_declared_ranges, value
from .runtime import run
from ..control import energy_record
from ..control.pvfc import SampledPVFC
from ..params import build, schema as parameter_schema

ENERGY_FIELDS = energy_record.PVFC_ENERGY_FIELDS

#: What may change while the node runs: the schema's parameters that are not read_only.
PARAMETERS_LIVE = parameter_schema.live('pvfc_controller')


class PVFCControllerNode(EffortControllerNode):

    ENERGY_FIELDS = ENERGY_FIELDS
    ENERGY_VALUES = staticmethod(energy_record.values_function(energy_record.PVFC))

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
            'flywheel_inertia', 'flywheel_velocity', 'flywheel_update', 'period', 'E_bar_check'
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


def main(args=None):
    raise SystemExit(run(PVFCControllerNode, args, schema='pvfc_controller', doc=__doc__))


if __name__ == '__main__':
    main()
