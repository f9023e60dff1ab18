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


def share_path(relative: str) -> str:
    """
    Return the path of a package file such as 'urdf/two_link.urdf'.

    In the installed share directory (ROS install), else in the source tree (venv).
    """
    if os.path.isabs(relative):
        return relative
    try:
        from ament_index_python.packages import get_package_share_directory

        p = os.path.join(get_package_share_directory('passive_compensation_ros'), relative)
        if os.path.exists(p):
            return p
    except Exception:  # noqa: BLE001 - no ament index (venv): fall back to the source tree
        pass
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), relative)


def model_from_params(p: dict):
    """Build the RobotModel from a node's parameters ({'model.urdf': ..., ...}): build.model."""
    from . import build

    return build.model(p)


def controller_from_params(p: dict, model=None):
    """
    Build the PassiveController from passive_controller parameters: build.controller.

    The field (w = g^-1 dU for a potential) is always defined with the controller's own model;
    ``model`` (e.g. the true arm) only replaces the metric used to evaluate the law, for
    analysis.
    """
    from . import build

    return build.controller(p, metric=model)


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
            f'({len(dur)}) '
            f"and 'disturbance.torque' ({len(torque)} = {n} per pulse expected) do not fit "
            'together'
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


#: The keys of a scenario's analysis section: what each must be.
ANALYSIS_KEYS = {
    'settle': 'the time [s] from which the tracking is judged: a number >= 0',
    'spread_windows': 'the windows of the tip-direction spread [s]: [a1, b1, a2, b2, ...], '
                      'a_i < b_i, numbers >= 0',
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

    if 'settle' in section and not number(section['settle']):
        return f"analysis.settle must be {ANALYSIS_KEYS['settle']}, got {section['settle']!r}"
    if 'spread_windows' in section:
        w = section['spread_windows']
        if not (isinstance(w, list) and w and len(w) % 2 == 0 and all(map(number, w))
                and all(a < b for a, b in zip(w[::2], w[1::2]))):
            return f"analysis.spread_windows must be {ANALYSIS_KEYS['spread_windows']}, got {w!r}"
    return None
