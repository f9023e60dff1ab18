"""
Scenario files (ROS-free, PyYAML only).

Scenario files: one YAML per scenario in the standard ``node_name: ros__parameters:`` form, usable
as ``--ros-args --params-file`` for each node. ROS-free (PyYAML only).
"""

from __future__ import annotations

import math
import os
import re

import yaml


class ScenarioError(ValueError):
    pass


class _Yaml12Numbers(yaml.SafeLoader):
    """
    PyYAML's safe loader with YAML 1.2's floats, as ROS reads a params file (yaml-cpp).

    PyYAML follows YAML 1.1, whose floats need a dot and a signed exponent: `2e0`, `1e300` and
    `1.0e300` came out as strings, so a scenario ran otherwise than the same file given to a node
    with --params-file (or stopped on a TypeError).
    """


_FLOAT = 'tag:yaml.org,2002:float'
_Yaml12Numbers.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != _FLOAT]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Yaml12Numbers.add_implicit_resolver(
    _FLOAT,
    re.compile(r'^(?:[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?'
               r'|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$'),
    list('-+0123456789.'),
)


#: The loader scenario and study files are read with.
Yaml12Loader = _Yaml12Numbers


def load(path: str | os.PathLike) -> dict:
    """{node_name: {dotted.parameter.name: value}} from a params file."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ScenarioError(f'scenario file not found: {path}')
    try:
        with open(path) as f:
            doc = yaml.load(f, Loader=_Yaml12Numbers)  # a SafeLoader with YAML 1.2's floats
    except yaml.YAMLError as exc:
        raise ScenarioError(f'{path} is not valid YAML: {exc}') from None
    if not isinstance(doc, dict):
        raise ScenarioError(f"{path}: expected 'node_name: ros__parameters: ...' at the top level")
    out = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or 'ros__parameters' not in body:
            raise ScenarioError(f"{path}: '{node}' has no 'ros__parameters' section")
        outside = sorted(set(body) - {'ros__parameters'})
        if outside:
            raise ScenarioError(
                f"{path}: '{node}' has {', '.join(repr(k) for k in outside)} beside "
                "'ros__parameters' (indent it under 'ros__parameters' for the node to see it)"
            )
        params = body['ros__parameters'] or {}
        if not isinstance(params, dict):
            raise ScenarioError(f"{path}: '{node}.ros__parameters' must be a mapping")
        out[str(node).lstrip('/')] = flatten(params)
    return out


def flatten(tree: dict, prefix: str = '') -> dict:
    flat = {}
    for key, v in tree.items():
        name = f'{prefix}{key}'
        if isinstance(v, dict):
            flat.update(flatten(v, name + '.'))
        else:
            flat[name] = v
    return flat


# ---------------------------------------------------------------------- core objects from
# parameters The same rules the nodes apply to their parameters, for the ROS-free users of a
# scenario (the continuous reference, the analysis of recordings). Defaults are the nodes'
# defaults.


#: The keys of a scenario's analysis section: what each must be.
ANALYSIS_KEYS = {
    'settle': 'the time [s] from which the tracking is judged: a number >= 0',
    'spread_windows': 'the windows of the tip-direction spread [s]: [a1, b1, a2, b2, ...], '
                      'a_i < b_i, numbers >= 0',
    'settle_distance': 'settled: the tip within this of the target or curve [m], a number > 0',
    'settle_kinetic': 'settled: U_k below this [J], a number > 0',
}


def check_analysis(section: dict) -> str | None:
    """Say what is wrong with a scenario's ``analysis:`` section (before a run), or None."""
    unknown = sorted(set(section) - set(ANALYSIS_KEYS))
    if unknown:
        return (f"analysis: unknown key(s) {', '.join(map(repr, unknown))} (known: "
                f"{', '.join(sorted(ANALYSIS_KEYS))})")

    def number(x):
        ok = not isinstance(x, bool) and isinstance(x, (int, float))
        return ok and math.isfinite(x) and x >= 0

    for key in ('settle_distance', 'settle_kinetic'):
        if key in section and not (number(section[key]) and section[key] > 0):
            return f'analysis.{key} must be {ANALYSIS_KEYS[key]}, got {section[key]!r}'
    if 'settle' in section and not number(section['settle']):
        return f"analysis.settle must be {ANALYSIS_KEYS['settle']}, got {section['settle']!r}"
    if 'spread_windows' in section:
        w = section['spread_windows']
        if not (isinstance(w, list) and w and len(w) % 2 == 0 and all(map(number, w))
                and all(a < b for a, b in zip(w[::2], w[1::2]))):
            return f"analysis.spread_windows must be {ANALYSIS_KEYS['spread_windows']}, got {w!r}"
    return None
