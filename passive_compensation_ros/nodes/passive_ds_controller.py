"""
passive_ds_controller: Kronander and Billard's passive DS as a ROS node, the third controller.

The same topics as passive_controller (joint_states in, effort_controller/commands out, one
``~/energy`` message per sample), the same model and field parameters; the field must be a
task-space one (a curve, or a target). The tank lives in the node
(passive_compensation_ros.control.passive_ds.SampledPassiveDS).
"""

from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult

from .effort_controller import EffortControllerNode
from .parameters import ConfigError, guard_declared_ranges, value
from .runtime import run
from ..control import energy_record
from ..control.passive_ds import SampledPassiveDS
from ..params import build, schema as parameter_schema

ENERGY_FIELDS = energy_record.PASSIVE_DS_ENERGY_FIELDS

#: What may change while the node runs: the schema's parameters that are not read_only.
PARAMETERS_LIVE = parameter_schema.live('passive_ds_controller')


class PassiveDSControllerNode(EffortControllerNode):

    ENERGY_FIELDS = ENERGY_FIELDS
    ENERGY_VALUES = staticmethod(energy_record.values_function(energy_record.PASSIVE_DS))

    def __init__(self, **kwargs):
        super().__init__('passive_ds_controller', **kwargs)  # parameters, checks, model, _setup

    def _setup(self) -> None:
        try:
            law, settings = build.passive_ds(self._parameters_with({}), self.model)
            self.sampled = SampledPassiveDS(law, **settings)
        except ValueError as exc:
            raise ConfigError(f'parameter {exc}') from None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        guard_declared_ranges(self)
        self._start_io()
        self.get_logger().info(
            f'{self.model.describe()}; passive DS on {law.field!r}, lambda_1 = {law.lambda1:g}, '
            f'lambda_2 = {law.lambda2:g} N s/m, null-space damping {law.null_damping:g}, tank '
            f'{self.sampled.tank:g} J in [{self.sampled.tank_min:g}, {self.sampled.tank_max:g}]; '
            f'commands in order {self.joints}'
        )

    def _parameters_with(self, changes: dict) -> dict:
        names = PARAMETERS_LIVE + ('ds.tank_initial',)
        return {n: changes[n] if n in changes else value(self, n) for n in names}

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in PARAMETERS_LIVE}
        if not changes:
            return SetParametersResult(successful=True)
        try:  # the tank keeps its level; the next sample uses the new law
            law, settings = build.passive_ds(self._parameters_with(changes), self.model)
            self.sampled.configure(law, settings['tank_max'], settings['tank_min'])
        except ValueError as exc:
            self.get_logger().warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        self.get_logger().info(
            'parameters set: ' + ', '.join(f'{k} = {v}' for k, v in changes.items())
        )
        return SetParametersResult(successful=True)


def main(args=None):
    raise SystemExit(run(PassiveDSControllerNode, args, schema='passive_ds_controller',
                         doc=__doc__))


if __name__ == '__main__':
    main()
