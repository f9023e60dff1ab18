"""
A study's spec (ROS-free): which scenario, which parameters swept how, what to keep.

    study:
      scenario: fig6_lines.yaml        # relative to the spec's folder, else config/ of the package
      loop: offline                    # offline (default) | ros
      duration: 2.0                    # s, over the scenario's
      sweep:                           # node.parameter -> values
        robot_sim.command_delay: [0, 1, 2]
        passive_controller.beta: {log: [0.5, 50], n: 9}
        robot_sim.rate_hz: {lin: [100, 1000], n: 4}
      cases:                           # optional: named sets of values, each crossed with sweep
        - {label: plain hold, passive_controller.energy_correction.enabled: false}
        - {label: PVFC, controller: pvfc_controller}
      mode: grid                       # grid (default) | random (samples, seed)
      repeats: 1                       # runs per point, seeds 0 .. repeats-1 (robot_sim.late_seed)
      metrics: [kinetic_deviation_before_push, max_abs_torque]
      timeout: 600                     # s per run: longer is a row with status timeout
      figures:
        - {x: robot_sim.command_delay, y: robot_sim.rate_hz, metric: ..., threshold: 1e-4}
      recordings: false                # ros loop: keep each run's folder in OUT/runs/<run_key>
      measure: package.module:function # ros loop: more metrics from each recording (its path)

A case is what a grid cannot say: values that go together (a sensor and the velocity source
that suits it; a controller and its own parameters). ``controller`` picks the run's controller
node (passive_controller, the default, or pvfc_controller or passive_ds_controller, which run in
the ros loop only).

Every swept name is checked against its node's schema (an unknown one is refused by name), every
value against the parameter's validators, before a single run starts.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import hashlib
import itertools
import json
import math
import os

import numpy as np
import yaml

from ...model.resources import share_path
from ...params import scenario
from ...params import schema as parameter_schema

#: The nodes a study may sweep, by the scenario YAML's section names.
NODES = ('robot_sim', 'passive_controller', 'pvfc_controller', 'passive_ds_controller')
CONTROLLERS = ('passive_controller', 'pvfc_controller', 'passive_ds_controller')
LOOPS = ('offline', 'ros')
MODES = ('grid', 'random')
KEYS = ('scenario', 'loop', 'duration', 'sweep', 'cases', 'mode', 'samples', 'seed', 'repeats',
        'metrics', 'figures', 'timeout', 'recordings', 'measure')
#: What a point holds besides parameter values.
POINT_KEYS = ('seed', 'case', 'controller')


class SpecError(ValueError):
    """A study spec that cannot run; the message names the key and the value."""


@dataclass(frozen=True, kw_only=True)
class Study:
    """A parsed spec: the base parameters and the points to run."""

    path: str  # the spec file ('' for a spec given as a dict)
    scenario: str  # the scenario YAML's path
    base: dict  # its parameters, by node
    loop: str = 'offline'
    duration: float | None = None
    timeout: float | None = None  # the time limit of one run [s]
    axes: dict = field(default_factory=dict)  # full name -> list of values
    mode: str = 'grid'
    samples: int = 0
    seed: int = 0
    repeats: int = 1
    metrics: tuple = ()
    figures: tuple = ()
    cases: tuple = ()  # ({'case': label, 'controller'?: node, full name: value, ...}, ...)
    recordings: bool = False
    measure: str = ''  # 'module:function', called with each run's recording

    def points(self) -> list:
        """Return every run: [{'case'?, full name: value, ..., 'seed': s}], in a fixed order."""
        names = list(self.axes)
        if self.mode == 'grid':
            combos = list(itertools.product(*(self.axes[n] for n in names)))
        else:
            rng = np.random.default_rng(self.seed)
            combos = [tuple(self.axes[n][int(rng.integers(len(self.axes[n])))] for n in names)
                      for _ in range(self.samples)]
        return [dict(case, **dict(zip(names, c)), seed=s)
                for c in combos for case in (self.cases or ({},)) for s in range(self.repeats)]

    @staticmethod
    def controller(point: dict) -> str:
        """Return the controller node a point runs."""
        return point.get('controller', 'passive_controller')

    def parameters(self, point: dict) -> dict:
        """Return the scenario's parameters with a point's values over them, by node."""
        out = {node: dict(values) for node, values in self.base.items()}
        for name, v in point.items():
            if name in POINT_KEYS:
                continue
            node, _, param = name.partition('.')
            param, index = _index(param)
            values = out.setdefault(node, {})
            if index is None:
                values[param] = v
            else:  # one entry of an array: the scenario's array (or the default), that entry set
                arr = list(values.get(param, parameter_schema.node_schema(node)[param].default))
                arr[index] = v
                values[param] = arr
        if self.repeats > 1 or 'seed' in point:  # one seed per repeat: the lockstep timing's draws
            out.setdefault('robot_sim', {})['late_seed'] = int(point.get('seed', 0))
        if self.duration is not None:
            out.setdefault('robot_sim', {})['duration'] = float(self.duration)
        return out

    def run_key(self, point: dict) -> str:
        """Return the hash of a run's full parameter set (its name in the results)."""
        full = {'loop': self.loop, 'parameters': self.parameters(point)}
        if self.controller(point) != 'passive_controller':  # the keys of earlier studies stay
            full['controller'] = self.controller(point)
        text = json.dumps(full, sort_keys=True, default=_plain)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f'not a plain value: {x!r}')


def load(path: str) -> Study:
    """Read and check a spec file (SpecError names what is wrong)."""
    try:
        with open(path, encoding='utf-8') as f:
            doc = yaml.load(f, Loader=scenario.Yaml12Loader)  # noqa: S506 - a SafeLoader
    except OSError as exc:
        raise SpecError(f'cannot read the study spec {path}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        raise SpecError(f'{path} is not valid YAML: {exc}') from None
    return parse(doc, os.path.dirname(os.path.abspath(path)), path)


def parse(doc, folder: str = '.', path: str = '') -> Study:
    """Check a spec's contents (``{'study': {...}}``) and return the Study."""
    if not isinstance(doc, dict) or set(doc) != {'study'} or not isinstance(doc['study'], dict):
        raise SpecError("a study spec has one top-level key, 'study:', holding a map")
    s = doc['study']
    unknown = sorted(set(s) - set(KEYS))
    if unknown:
        raise SpecError(f'unknown key(s) {unknown} in study: (known: {", ".join(KEYS)})')
    if 'scenario' not in s:
        raise SpecError('study.scenario is missing: the scenario YAML to sweep')
    scen = _scenario_path(str(s['scenario']), folder)
    try:
        base = scenario.load(scen)
    except (OSError, ValueError) as exc:
        raise SpecError(f'study.scenario: {exc}') from None
    loop = _one_of('loop', s.get('loop', 'offline'), LOOPS)
    mode = _one_of('mode', s.get('mode', 'grid'), MODES)
    axes = _axes(s.get('sweep') or {}, base)
    cases = _cases(s.get('cases') or [], base, axes)
    samples = _count('samples', s.get('samples', 0 if mode == 'grid' else None), mode == 'random')
    recordings = s.get('recordings', False)
    if not isinstance(recordings, bool):
        raise SpecError(f'study.recordings must be true or false, got {recordings!r}')
    measure = _measure(s.get('measure'))
    _check_loop(loop, recordings, measure, cases, axes)
    return Study(
        path=path, scenario=scen, base=base, loop=loop, mode=mode, axes=axes, samples=samples,
        duration=_duration(s.get('duration')), timeout=_duration(s.get('timeout'), 'timeout'),
        seed=_count('seed', s.get('seed', 0), False),
        repeats=_count('repeats', s.get('repeats', 1), True),
        metrics=tuple(_strings('metrics', s.get('metrics') or [])),
        figures=tuple(_figures(s.get('figures') or [], axes)),
        cases=tuple(cases), recordings=recordings, measure=measure or '',
    )


def _scenario_path(name: str, folder: str) -> str:
    for p in (name, os.path.join(folder, name), share_path(os.path.join('config', name)),
              share_path(name)):
        if os.path.isfile(p):
            return os.path.abspath(p)
    raise SpecError(f'study.scenario: no file {name!r} beside the spec or in the package config/')


def _one_of(key, v, allowed):
    if v not in allowed:
        raise SpecError(f'study.{key} must be one of {", ".join(allowed)}, got {v!r}')
    return v


def _count(key, v, positive: bool) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < (1 if positive else 0):
        need = 'an integer >= 1' if positive else 'an integer >= 0'
        raise SpecError(f'study.{key} must be {need}, got {v!r}')
    return v


def _duration(v, key: str = 'duration'):
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
        raise SpecError(f'study.{key} must be a number of seconds > 0, got {v!r}')
    return float(v)


def _strings(key, v) -> list:
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise SpecError(f'study.{key} must be a list of names, got {v!r}')
    return v


def _axes(sweep, base: dict) -> dict:
    if not isinstance(sweep, dict):
        raise SpecError(f'study.sweep must map node.parameter to values, got {sweep!r}')
    axes = {}
    for name, values in sweep.items():
        spec = _parameter(str(name), base)
        vals = _values(name, values, spec)
        for v in vals:
            why = spec.problem(v)
            if why:
                raise SpecError(f'study.sweep.{name}: {why}')
        axes[str(name)] = vals
    return axes


def _check_loop(loop, recordings, measure, cases, axes) -> None:
    """Refuse, in the offline loop, what only the ros loop has."""
    others = [node for node in CONTROLLERS[1:] if any(
        Study.controller(c) == node for c in cases) or any(a.startswith(f'{node}.') for a in axes)]
    ros_only = [what for what, used in (('recordings', recordings), ('measure', measure))
                if used] + others
    if loop == 'offline' and ros_only:
        raise SpecError(f'study: {", ".join(ros_only)} need loop: ros (the offline loop runs '
                        'passive_controller and records nothing)')


def _cases(cases, base: dict, axes: dict) -> list:
    """Check the cases: a label each (unique), a controller, parameter values by full name."""
    if not isinstance(cases, list) or not all(isinstance(c, dict) for c in cases):
        raise SpecError(f'study.cases must be a list of maps, got {cases!r}')
    out = []
    for i, c in enumerate(cases):
        case = {'case': str(c.get('label', f'case {i + 1}'))}
        if 'controller' in c:
            case['controller'] = _one_of(f'cases[{i}].controller', c['controller'], CONTROLLERS)
        for name, v in c.items():
            if name in ('label', 'controller'):
                continue
            if name in axes:
                raise SpecError(f'study.cases[{i}]: {name!r} is also swept')
            p = _parameter(str(name), base)
            v = _typed(name, v, p)
            why = p.problem(v)
            if why:
                raise SpecError(f'study.cases[{i}].{name}: {why}')
            case[str(name)] = v
        out.append(case)
    labels = [c['case'] for c in out]
    if len(set(labels)) != len(labels):
        raise SpecError(f'study.cases: two cases have one label ({labels})')
    return out


def _measure(v):
    """Check 'module:function' (importable, callable) and return it."""
    if v is None:
        return None
    import importlib

    mod, _, fn = str(v).partition(':')
    try:
        ok = callable(getattr(importlib.import_module(mod), fn, None)) if fn else False
    except ImportError as exc:
        raise SpecError(f'study.measure: cannot import {mod!r}: {exc}') from None
    if not ok:
        raise SpecError(f"study.measure must name a function as 'module:function', got {v!r}")
    return str(v)


def _index(param: str):
    """Split 'name[i]' (an array parameter's entry) into (name, i), 'name' into (name, None)."""
    if param.endswith(']') and '[' in param:
        base, _, i = param[:-1].partition('[')
        if i.isdigit():
            return base, int(i)
    return param, None


def _parameter(name: str, base: dict):
    """Return the swept parameter's spec (an array's entry: a scalar spec of its element)."""
    node, _, param = name.partition('.')
    if node not in NODES or not param:
        raise SpecError(f"study.sweep: {name!r} is not 'node.parameter' with node one of "
                        f'{", ".join(NODES)}')
    param, index = _index(param)
    specs = parameter_schema.node_schema(node)
    if param not in specs:
        raise SpecError(f'study.sweep: {node} has no parameter {param!r}')
    spec = specs[param]
    if index is None:
        return spec
    arr = base.get(node, {}).get(param, spec.default)
    if not spec.is_array or index >= len(arr):
        raise SpecError(f'study.sweep: {name!r}: {param} is not an array with an entry {index} '
                        f'(it is {arr!r})')
    return dataclasses.replace(spec, kind=spec.kind.removesuffix('_array'))


def _values(name, values, spec) -> list:
    """Return an axis's values from a list, {lin: [a, b], n: k} or {log: [a, b], n: k}."""
    if isinstance(values, list):
        if not values:
            raise SpecError(f'study.sweep.{name}: an empty list sweeps nothing')
        return [_typed(name, v, spec) for v in values]
    if isinstance(values, dict) and len(values) == 2 and 'n' in values:
        kind = next(iter(set(values) - {'n'}))
        ends, n = values[kind], values['n']
        finite = isinstance(ends, list) and len(ends) == 2 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in ends
        )
        if kind not in ('lin', 'log') or not finite:
            raise SpecError(f'study.sweep.{name}: a range is {{lin: [a, b], n: k}} or '
                            f'{{log: [a, b], n: k}} with finite a, b; got {values!r}')
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise SpecError(f'study.sweep.{name}: n must be an integer >= 1, got {n!r}')
        if kind == 'log' and not min(ends) > 0:
            raise SpecError(f'study.sweep.{name}: a log range needs a, b > 0, got {ends}')
        pts = (np.geomspace if kind == 'log' else np.linspace)(ends[0], ends[1], n)
        return [_typed(name, float(x), spec) for x in pts]
    raise SpecError(f'study.sweep.{name}: values are a list or {{lin|log: [a, b], n: k}}, got '
                    f'{values!r}')


def _typed(name, v, spec):
    """Return v as the parameter's type (an integer parameter takes integral values only)."""
    kind = spec.kind
    if kind == 'double' and isinstance(v, int) and not isinstance(v, bool):
        return float(v)
    if kind == 'int' and isinstance(v, float) and v.is_integer():
        return int(v)
    ok = {'double': float, 'int': int, 'bool': bool, 'string': str}.get(kind)
    if ok is None:
        if spec.is_array and isinstance(v, list):
            return [float(x) if spec.element_type is float else x for x in v]
        raise SpecError(f'study.sweep.{name}: {kind} values must be lists, got {v!r}')
    if not isinstance(v, ok) or (ok is int and isinstance(v, bool)):
        raise SpecError(f'study.sweep.{name}: must be {kind} values, got {v!r}')
    return v


def _figures(figs, axes) -> list:
    if not isinstance(figs, list):
        raise SpecError(f'study.figures must be a list of maps, got {figs!r}')
    out = []
    for i, f in enumerate(figs):
        if not isinstance(f, dict) or 'metric' not in f or 'x' not in f:
            raise SpecError(f'study.figures[{i}] needs x and metric (and y for a map), got {f!r}')
        for k in ('x', 'y'):
            if k in f and f[k] not in axes:
                raise SpecError(f'study.figures[{i}].{k}: {f[k]!r} is not a swept parameter')
        unknown = sorted(set(f) - {'x', 'y', 'metric', 'threshold', 'title', 'where'})
        if unknown:
            raise SpecError(f'study.figures[{i}]: unknown key(s) {unknown}')
        out.append(dict(f))
    return out
