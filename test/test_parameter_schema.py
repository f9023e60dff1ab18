"""The nodes' parameter schemas (parameter_schema): read, enforced, and the docs made from them."""

import importlib.util

from conftest import ROOT
from passive_compensation_ros.control import energy_mode, passive
from passive_compensation_ros.params import schema as parameter_schema
from passive_compensation_ros.params.schema import node_schema, ParameterSpec
import pytest

NODES = sorted(parameter_schema.NODE_FILES)


def test_every_schema_loads_with_defaults_its_validators_accept():
    for node in NODES:
        specs = node_schema(node)
        assert specs, node
        for spec in specs.values():
            assert spec.problem(spec.default) is None, spec
            assert spec.description, spec.name


def test_the_core_defaults_are_the_schema_defaults():
    """The Python API (SampledPassiveController, PassiveController) and the node agree."""
    from passive_compensation_ros import ConstantField, RobotModel

    d = parameter_schema.defaults('passive_controller')
    law = passive.PassiveController(RobotModel.two_link(), ConstantField([1.0, -2.0]), 1.0)
    assert law.w_min == d['w_min']
    mode = energy_mode.SampledPassiveController(law)
    for key in ('max_speed_change', 'hold_memory', 'steering_tolerance', 'assumed_delay',
                'fallback_error', 'resume_after', 'midpoint', 'position_tolerance'):
        assert getattr(mode, key) == d[f'energy_correction.{key}'], key
    assert mode.correct == d['energy_correction.enabled']
    assert mode.period is None and d['energy_correction.period'] == 0.0  # 0: learned


@pytest.mark.parametrize(
    'spec, value, why',
    [
        (ParameterSpec('b', 'double', 1.5, 'x', bounds=(('gt', 0.0), ('lt_eq', 1e4))), 0.0,
         "parameter 'b' must be > 0, <= 1e4, got 0"),
        (ParameterSpec('b', 'double', 1.5, 'x', bounds=(('gt', 0.0),)), float('nan'),
         "parameter 'b' must be finite, got nan"),
        (ParameterSpec('w', 'double_array', [1.0], 'x',
                       bounds=(('lower_element_bounds', -1e3), ('upper_element_bounds', 1e3))),
         [1.0, 2e3], "parameter 'w' must be >= -1e3, <= 1e3, got 2000"),
        (ParameterSpec('l', 'double_array', [1.0], 'x', bounds=(('element_gt', 0.0),)), [1.0, 0.0],
         "parameter 'l' must be > 0, got 0"),
        (ParameterSpec('m', 'string', 'a', 'x', one_of=('a', 'b')), 'c',
         "parameter 'm' must be 'a' or 'b', got 'c'"),
        (ParameterSpec('k', 'int', 2, 'x', bounds=(('gt_eq', 0.0), ('lt_eq', 1000.0))), -1,
         "parameter 'k' must be >= 0, <= 1000, got -1"),
    ],
)
def test_validators_refuse_with_the_reason(spec, value, why):
    assert spec.problem(value) == why
    assert spec.problem(spec.default) is None


def test_inclusive_scalar_bounds_become_rclpy_ranges():
    pc = node_schema('passive_controller')
    assert pc['w_min'].inclusive_range == (0.0, 1e3)
    assert pc['beta'].inclusive_range == (1e-3, 1e4)
    assert pc['curve.radius'].inclusive_range is None  # > 0 is strict: our check only
    assert pc['field.w'].inclusive_range is None  # arrays: rclpy ranges are for scalars
    assert pc['energy_correction.period'].inclusive_range is None  # >= 0 alone: no upper end


def test_the_parameter_reference_is_made_from_the_schema():
    """docs/parameters.md holds a table per node, as `make docs` writes it."""
    text = (ROOT / 'docs' / 'parameters.md').read_text()
    for node in NODES:
        table = parameter_schema.markdown_reference(node)
        assert table in text, f'docs/parameters.md is stale for {node}: run make docs'


# ---------------------------------------------------------------------- the nodes declare it
@pytest.mark.ros
def test_each_node_declares_exactly_its_schema(tmp_path, fig6_recording):
    from passive_compensation_ros.nodes.mcap_recorder import McapRecorder
    from passive_compensation_ros.nodes.mcap_replay import McapReplay
    from passive_compensation_ros.nodes.passive_controller import PassiveControllerNode
    from passive_compensation_ros.nodes.passive_ds_controller import PassiveDSControllerNode
    from passive_compensation_ros.nodes.pvfc_controller import PVFCControllerNode
    from passive_compensation_ros.nodes.robot_sim import RobotSim
    from rclpy.parameter import Parameter
    from rosutil import add, ros_context

    recording = fig6_recording[0]
    makers = {
        'robot_sim': lambda ctx: RobotSim(context=ctx),
        'passive_controller': lambda ctx: PassiveControllerNode(context=ctx),
        'pvfc_controller': lambda ctx: PVFCControllerNode(context=ctx),
        'passive_ds_controller': lambda ctx: PassiveDSControllerNode(  # needs a task-space field
            context=ctx, parameter_overrides=[Parameter('field.type', value='task_curve')]),
        'mcap_recorder': lambda ctx: McapRecorder(
            context=ctx, parameter_overrides=[Parameter('path', value=str(tmp_path / 'r.mcap'))]
        ),
        'mcap_replay': lambda ctx: McapReplay(
            context=ctx, parameter_overrides=[Parameter('path', value=str(recording))]
        ),
    }
    if importlib.util.find_spec('meshcat') is not None:  # a ROS install may lack MeshCat
        from passive_compensation_ros.nodes.viewer import Viewer

        makers['viewer'] = lambda ctx: Viewer(context=ctx)  # no window until a URDF arrives
    assert set(makers) >= set(parameter_schema.NODE_FILES) - {'viewer'}
    types = {'bool': 1, 'int': 2, 'double': 3, 'string': 4, 'double_array': 8,
             'int_array': 7, 'string_array': 9}  # rcl_interfaces/ParameterType
    with ros_context() as (ctx, ex, nodes):
        for name, make in makers.items():
            node = make(ctx)
            add(ex, nodes, node)
            specs = node_schema(name)
            builtin = {'use_sim_time', 'start_type_description_service'}  # rclpy's own
            declared = set(node._parameters) - builtin
            assert declared == set(specs), name
            for spec in specs.values():
                d = node.describe_parameter(spec.name)
                p = node.get_parameter(spec.name)
                assert d.type == types[spec.kind] == p.to_parameter_msg().value.type, spec.name
                assert d.read_only == spec.read_only and d.description == spec.description
                assert d.additional_constraints == spec.constraints, spec.name
                r = spec.inclusive_range
                fpr, ir = list(d.floating_point_range), list(d.integer_range)
                if r is None:
                    assert not fpr and not ir, spec.name
                elif spec.kind == 'double':
                    assert (fpr[0].from_value, fpr[0].to_value) == r, spec.name
                else:
                    assert (ir[0].from_value, ir[0].to_value) == r, spec.name


@pytest.mark.ros  # imports rclpy (no DDS)
@pytest.mark.parametrize(
    'module, args',
    [
        ('nodes.robot_sim', ['--help']),
        ('nodes.passive_controller', ['-h']),
        ('nodes.pvfc_controller', ['--help']),
        ('studies.compare', ['--help']),
        ('studies.sensor_study', ['--help']),
        ('nodes.mcap_recorder', ['--help']),
        ('nodes.mcap_replay', ['--help']),
        ('nodes.robot_sim', ['--ros-args', '--help']),
        ('studies.run_scenario', ['--help']),
    ],
)
def test_help_names_the_parameters_and_starts_nothing(tmp_path, module, args):
    """Before: robot_sim --help started the sim, mcap_recorder --help started recording."""
    import subprocess
    import sys
    import time

    t0 = time.monotonic()
    out = subprocess.run(
        [sys.executable, '-m', f'passive_compensation_ros.{module}', *args],
        cwd=tmp_path, capture_output=True, text=True, timeout=30,
    )
    elapsed = time.monotonic() - t0
    assert out.returncode == 0 and not out.stderr, out.stderr
    assert elapsed < 10.0
    assert 'usage' in out.stdout
    node = module.rpartition('.')[2]
    if node in parameter_schema.NODE_FILES:
        for name in node_schema(node):
            assert f'  {name}: ' in out.stdout, name
    assert not list(tmp_path.iterdir())  # nothing recorded, nothing written
