"""The nodes' parameters: declared from their schema, checked, read; the model they describe."""

from __future__ import annotations


from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from ..model.robot import RobotModel
from ..params import build, schema as parameter_schema


class ConfigError(Exception):
    """A start-up parameter or file is wrong; the message names it. Nodes exit with status 2."""


_TYPE_OF_DEFAULT = {
    bool: Parameter.Type.BOOL,
    int: Parameter.Type.INTEGER,
    float: Parameter.Type.DOUBLE,
    str: Parameter.Type.STRING,
}


# rclpy (Jazzy) has no public way to see an override before declaring it, nor to declare a
# statically typed empty array ([] is inferred as a byte array): declare() and
# check_no_unknown_parameters are the only places that use its private ``_parameter_overrides``
# and ``_parameters``.
def declare(
    node,
    name: str,
    default,
    description: str,
    *,
    read_only: bool = False,
    constraints: str = '',
    array_of=None,
    value_range=None,
):
    """
    Declare a statically typed parameter.

    An integer in YAML where a double is expected (``beta: 2``, ``w: [1, -2]``) is accepted as
    the double it means; any other type mismatch is a ConfigError that names the parameter.
    ``value_range`` (low, high), inclusive, becomes rclpy's FloatingPointRange or IntegerRange.
    """
    if array_of is not None:
        ptype = {
            float: Parameter.Type.DOUBLE_ARRAY,
            str: Parameter.Type.STRING_ARRAY,
            int: Parameter.Type.INTEGER_ARRAY,
        }[array_of]
    else:
        ptype = _TYPE_OF_DEFAULT[type(default)]
    desc = ParameterDescriptor(
        description=description, read_only=read_only, additional_constraints=constraints
    )
    if value_range is not None:
        _set_range(desc, ptype, *value_range)
    overrides = node._parameter_overrides
    empty = _normalize_override(overrides, name, ptype, array_of is not None) or (
        array_of is not None and name not in overrides and not default
    )
    try:
        if empty:
            # rclpy infers [] as a byte array (`ros2 param get` says "Byte values are: []") and
            # its API declares no typed empty value: declare the type, then give it the value.
            overrides.pop(name, None)
            node.declare_parameter(name, ptype, desc)
            node._parameters[name] = Parameter(name, ptype, [])
        elif name in overrides:
            node.declare_parameter(name, ptype, desc)  # the override's value, of this type
        else:
            node.declare_parameter(name, default, desc)
    except InvalidParameterTypeException:
        got = overrides.get(name)
        raise ConfigError(
            f"parameter '{name}' must be of type {ptype.name.lower()}, got "
            f'{got.type_.name.lower() if got is not None else "?"} '
            f'{got.value if got is not None else ""!r}'
        ) from None
    except InvalidParameterValueException:
        got = overrides.get(name)
        raise ConfigError(
            f"parameter '{name}' must be {constraints}, got {got.value if got else default!r}"
        ) from None


def _normalize_override(overrides: dict, name: str, ptype, is_array: bool) -> bool:
    """
    Make an override of ``name`` the type it means; return whether it is an empty array.

    An integer where a double is expected is that double. ``-p name:=[]`` (or ``name: []`` in
    YAML) arrives untyped (NOT_SET) or as an empty byte array: for an array parameter that is the
    empty list, whatever its default.
    """
    ov = overrides.get(name)
    if ov is None:
        return False
    if ptype == Parameter.Type.DOUBLE and ov.type_ == Parameter.Type.INTEGER:
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(ov.value))
    elif ptype == Parameter.Type.DOUBLE_ARRAY and ov.type_ == Parameter.Type.INTEGER_ARRAY:
        values = [float(x) for x in ov.value]
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE_ARRAY, values)
    return is_array and (
        ov.type_ == Parameter.Type.NOT_SET
        or (isinstance(ov.value, (list, tuple)) or hasattr(ov.value, 'tolist'))
        and len(ov.value) == 0
    )


def _set_range(desc, ptype, low: float, high: float) -> None:
    if ptype == Parameter.Type.DOUBLE:
        desc.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
    elif ptype == Parameter.Type.INTEGER:
        desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]


def declare_from_schema(node, schema: str) -> None:
    """
    Declare every parameter of a node's schema (parameter_schema), in its order.

    The schema's validators are then what check_declared_ranges and guard_declared_ranges
    enforce; ``schema`` names the file set, not the node (a node may be renamed).
    """
    specs = parameter_schema.node_schema(schema)
    node.parameter_schema = specs
    for spec in specs.values():
        declare(
            node,
            spec.name,
            spec.default,
            spec.description,
            read_only=spec.read_only,
            constraints=spec.constraints,
            array_of=spec.element_type if spec.is_array else None,
            value_range=spec.inclusive_range,
        )


def _range_problems(node, params) -> str | None:
    """Say why one of ``params`` breaks the node's schema (declare_from_schema), or return None."""
    schema = node.parameter_schema
    for p in params:
        spec = schema.get(p.name)  # rclpy's own (use_sim_time, ...) have no schema entry
        why = spec.problem(p.value) if spec is not None else None
        if why:
            return why
    return None


def check_declared_ranges(node) -> None:
    """Check every declared parameter against its constraints at start-up (a ConfigError)."""
    why = _range_problems(node, node.get_parameters(_declared(node)))
    if why:
        raise ConfigError(why)


def guard_declared_ranges(node) -> None:
    """
    Refuse every later set outside the declared constraints, with the reason.

    The refusal comes before the node's own callback sees the set: rclpy runs the last registered
    callback first, so call this after the node added its own.
    """

    def on_set(params):
        why = _range_problems(node, params)
        return SetParametersResult(successful=why is None, reason=why or '')

    node.add_on_set_parameters_callback(on_set)


def enforce_declared_ranges(node) -> None:
    """Check and guard the declared ranges, for a node without a parameter callback of its own."""
    check_declared_ranges(node)
    guard_declared_ranges(node)


def value(node, name: str):
    """Return a parameter's value, arrays as lists."""
    v = node.get_parameter(name).value
    return list(v) if isinstance(v, (list, tuple)) or hasattr(v, 'tolist') else v


def _declared(node) -> list:
    """Return the names the node declared (rclpy's public listing, every depth)."""
    return list(node.list_parameters([], 0).names)


def check_no_unknown_parameters(node) -> None:
    """Refuse overrides of undeclared names (rclpy ignores them; a YAML typo should not be)."""
    overrides = getattr(node, '_parameter_overrides', {})
    unknown = sorted(n for n in overrides if not node.has_parameter(n))
    if unknown:
        raise ConfigError(
            f"unknown parameter(s) for node '{node.get_name()}': {', '.join(unknown)} "
            f'(declared: {", ".join(sorted(_declared(node)))})'
        )


#: The robot model's parameters (params/model.yaml), shared by robot_sim and the controllers.
MODEL_PARAMETERS = tuple(parameter_schema.load('model'))


def model_from_parameters(node) -> RobotModel:
    p = {name: value(node, name) for name in MODEL_PARAMETERS}
    try:
        return build.model(p)
    except (ValueError, FileNotFoundError) as exc:
        raise ConfigError(f'robot model: {exc}') from None


def parameters_from_dict(params: dict) -> list:
    """
    Return rclpy Parameters from {name: value}.

    The values as scenario.load gives them. Integers in double arrays and doubles written as
    integers are fixed by declare() at declaration.
    """
    out = []
    for name, v in params.items():
        if isinstance(v, list) and len(v) == 0:
            continue  # an empty array: the parameter keeps its (empty) default
        out.append(Parameter(name, value=v))
    return out
