"""
The nodes' parameters, one schema file each (ROS-free).

``params/<node>.yaml`` describes every parameter of a node in generate_parameter_library's
form (ros2_controllers' ``pid_controller.yaml`` is the model): type, default, description,
read-only, validators. The nodes declare from it (``nodes.parameters.declare_from_schema``), their
``--help`` and the README's parameter reference are made from it, and the validators are what
the nodes enforce, at start-up and on every live set: the text ``ros2 param describe`` shows as
additional constraints is made from them too.

Names with dots (``field.w``) are written flat; a nested mapping (gpl's other form) is read as
the same names. Validators: gpl's ``gt<>``, ``gt_eq<>``, ``lt<>``, ``lt_eq<>`` (scalars),
``lower_element_bounds<>``, ``upper_element_bounds<>`` (every element, inclusive) and
``one_of<>``; ``element_gt<>`` (a strict lower bound on every element) is ours. Numbers must be
finite whatever the validators.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
import operator
from pathlib import Path

import yaml

#: The schema files each node declares, in order (model.yaml: the robot model; field.yaml: the
#: curve field; effort_controller.yaml: what both controller nodes share).
NODE_FILES = {
    'robot_sim': ('model', 'robot_sim'),
    'passive_controller': ('model', 'field', 'passive_controller', 'effort_controller'),
    'pvfc_controller': ('model', 'field', 'pvfc_controller', 'effort_controller'),
    'passive_ds_controller': ('model', 'field', 'passive_ds_controller', 'effort_controller'),
    'mcap_recorder': ('mcap_recorder',),
    'mcap_replay': ('mcap_replay',),
    'viewer': ('viewer',),
}
TYPES = {
    'bool': bool,
    'int': int,
    'double': float,
    'string': str,
    'double_array': float,
    'string_array': str,
    'int_array': int,
}
#: validator -> (comparison, the text of the constraint, per element)
_BOUNDS = {
    'gt': (operator.gt, '>', False),
    'gt_eq': (operator.ge, '>=', False),
    'lt': (operator.lt, '<', False),
    'lt_eq': (operator.le, '<=', False),
    'element_gt': (operator.gt, '>', True),
    'lower_element_bounds': (operator.ge, '>=', True),
    'upper_element_bounds': (operator.le, '<=', True),
}
_DIR = Path(__file__).resolve().parent


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter as its schema file describes it."""

    name: str
    kind: str  # the schema's type: bool, int, double, string, and _array of double, string, int
    default: object
    description: str
    read_only: bool = False
    bounds: tuple = ()  # ((validator, limit), ...) of _BOUNDS
    one_of: tuple = ()

    @property
    def is_array(self) -> bool:
        return self.kind.endswith('_array')

    @property
    def element_type(self) -> type:
        return TYPES[self.kind]

    @property
    def constraints(self) -> str:
        """Return the constraints as text ('> 0, <= 1e4'): what `ros2 param describe` shows."""
        parts = [f'{_BOUNDS[v][1]} {_number(x, self.kind)}' for v, x in self.bounds]
        if self.one_of:
            parts.append(' or '.join(repr(x) for x in self.one_of))
        return ', '.join(parts)

    @property
    def inclusive_range(self):
        """Return (low, high) if both bounds are inclusive scalar ones (rclpy ranges), or None."""
        if self.is_array or self.kind not in ('int', 'double') or not self.bounds:
            return None
        lo, hi = -math.inf, math.inf
        for v, x in self.bounds:
            if v == 'gt_eq':
                lo = x
            elif v == 'lt_eq':
                hi = x
            else:
                return None
        # rclpy ranges have two ends; an open one (inf, the int64 limit) would show as a bound.
        return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else None

    def problem(self, value) -> str | None:
        """Say why ``value`` breaks this parameter's validators, or return None."""
        items = list(value) if self.is_array else [value]
        for x in items:
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                if self.one_of and x not in self.one_of:
                    return f"parameter '{self.name}' must be {self.constraints}, got {x!r}"
                continue
            if not math.isfinite(x):
                return f"parameter '{self.name}' must be finite, got {x}"
            for v, limit in self.bounds:
                if not _BOUNDS[v][0](x, limit):
                    return f"parameter '{self.name}' must be {self.constraints}, got {x:g}"
        return None


def _number(x: float, kind: str) -> str:
    """Write a bound as a person would: 1e4 for a power of ten from 1e3 on, else as %g."""
    if kind == 'int':
        return str(int(x))
    e = math.log10(abs(x)) if x else 0.0
    if e >= 3 and e == int(e):
        return f'{"-" if x < 0 else ""}1e{int(e)}'
    return f'{x:g}'


def _leaves(tree: dict, prefix: str = ''):
    for key, node in tree.items():
        name = f'{prefix}{key}'
        if isinstance(node, dict) and isinstance(node.get('type'), str):
            yield name, node
        elif isinstance(node, dict):
            yield from _leaves(node, name + '.')
        else:
            raise ValueError(f'schema entry {name!r} is neither a parameter nor a group')


def _spec(name: str, entry: dict) -> ParameterSpec:
    t = entry['type']
    if t not in TYPES:
        raise ValueError(f'parameter {name!r}: unknown type {t!r} (one of {sorted(TYPES)})')
    default = entry['default_value']
    if t == 'double':
        default = float(default)
    elif t == 'double_array':
        default = [float(x) for x in default]
    bounds, one_of = [], ()
    for key, args in (entry.get('validation') or {}).items():
        v = key.removesuffix('<>')
        if v in _BOUNDS:
            bounds.append((v, float(args[0])))
        elif v == 'one_of':
            one_of = tuple(args[0])
        else:
            raise ValueError(f'parameter {name!r}: unknown validator {key!r}')
    spec = ParameterSpec(
        name, t, default, entry['description'],
        read_only=bool(entry.get('read_only')), bounds=tuple(bounds), one_of=one_of,
    )
    why = spec.problem(default)
    if why:
        raise ValueError(f'schema default breaks its validators: {why}')
    return spec


@functools.lru_cache(maxsize=None)
def load(group: str) -> dict[str, ParameterSpec]:
    """Read ``params/<group>.yaml``: {name: ParameterSpec} in file order."""
    doc = yaml.safe_load((_DIR / f'{group}.yaml').read_text())
    (root, tree), = doc.items()
    return {name: _spec(name, entry) for name, entry in _leaves(tree)}


def node_schema(node: str) -> dict[str, ParameterSpec]:
    """Return every parameter the node declares: {name: ParameterSpec}, in declaration order."""
    out = {}
    for group in NODE_FILES[node]:
        out.update(load(group))
    return out


def defaults(node: str) -> dict:
    """Return {name: default} of a node's parameters."""
    return {name: spec.default for name, spec in node_schema(node).items()}


def defaults_of(group: str) -> dict:
    """Return {name: default} of one schema file ('model': the robot model's parameters)."""
    return {name: spec.default for name, spec in load(group).items()}


def live(node: str, prefix: str = '') -> tuple:
    """Return the names a node lets change while it runs (not ``read_only``), in schema order."""
    return tuple(
        n for n, spec in node_schema(node).items() if not spec.read_only and n.startswith(prefix)
    )


def help_text(node: str, summary: str = '') -> str:
    """Return the node's ``--help``: how to run it and every parameter from its schema."""
    lines = [
        f'usage: ros2 run passive_compensation_ros {node} [--ros-args -p NAME:=VALUE ...'
        ' | --params-file FILE]',
        '',
    ]
    if summary:
        lines += [summary, '']
    lines.append('parameters (name: type = default; read-only ones only at start-up):')
    for spec in node_schema(node).values():
        ro = ', read-only' if spec.read_only else ''
        lines.append(f'  {spec.name}: {spec.kind} = {spec.default!r}{ro}')
        lines.append(f'      {spec.description}')
        if spec.constraints:
            lines.append(f'      valid: {spec.constraints}')
    return '\n'.join(lines)


def markdown_reference(node: str) -> str:
    """Return the node's parameters as a Markdown table (docs/parameters.md)."""
    rows = [
        '| parameter | type | default | live | valid | description |',
        '|---|---|---|---|---|---|',
    ]
    for spec in node_schema(node).values():
        valid = spec.constraints.replace('|', '\\|') or ' '
        desc = spec.description.replace('|', '\\|')
        live = 'no' if spec.read_only else 'yes'
        rows.append(
            f'| `{spec.name}` | {spec.kind} | `{spec.default!r}` | {live} | {valid} | {desc} |'
        )
    return '\n'.join(rows)


#: One line per node for the reference (the nodes' own modules need rclpy; this one must not).
NODE_SUMMARIES = {
    'robot_sim': 'The simulated arm (eqs. 8-9): integrates, publishes joint_states',
    'passive_controller': 'The law of eq. (12) or (14) and the discrete-time energy mode',
    'pvfc_controller': 'Li-Horowitz passive velocity field control, the baseline (same topics)',
    'passive_ds_controller': 'Kronander-Billard passive DS on the task-space fields, with its '
                             'tank (same topics)',
    'mcap_recorder': 'Records topics to a rosbag2-compatible MCAP file',
    'mcap_replay': 'Publishes a recording back on its topics',
    'viewer': 'The robot live in a browser (MeshCat), from robot_description and joint_states',
}


def reference_document() -> str:
    """Return docs/parameters.md: every node's parameters, from the schema files."""
    parts = [
        '# Parameters',
        '',
        'Made from the schema files `passive_compensation_ros/params/*.yaml` by `make docs`',
        '(a test fails when this page is stale). "live" parameters can be changed while the node',
        'runs (`ros2 param set`); a refused value comes back with the reason. "valid" is what the',
        'node enforces, at start-up and on every set; numbers must also be finite.',
    ]
    for node in NODE_FILES:
        parts += ['', f'## {node}', '', NODE_SUMMARIES[node] + '.', '', markdown_reference(node)]
    return '\n'.join(parts) + '\n'


if __name__ == '__main__':
    print(reference_document(), end='')
