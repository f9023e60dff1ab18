"""The package's layout: layers that import only downwards, no cycle, old import paths kept."""

import ast
import importlib

from conftest import ROOT
import pytest

PKG = ROOT / 'passive_compensation_ros'
#: Lowest first: a module may import its own layer and those before it. The root's floats.py and
#: realtime.py and the parameter schema (params/schema.py: every default's one source, read by the
#: core too) are the ground floor (nothing of ours); studies/ may use everything.
LAYERS = ('', 'model', 'fields', 'sim', 'control', 'params', 'recording', 'analysis', 'nodes',
          'studies')
#: The package's front door and the old module paths (thin re-exports): above the core, below ROS.
FACADES = {'passive_compensation_ros', 'passive_compensation_ros.sampled',
           'passive_compensation_ros.task_curve'}


def _modules():
    out = {}
    for path in PKG.rglob('*.py'):
        parts = path.relative_to(ROOT).with_suffix('').parts
        name = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
        out[name] = path
    return out


def _imports(name, path, modules):
    """Yield (module imported, line) for each import of ours in a module, lazy ones included."""
    is_pkg = path.name == '__init__.py'
    tree = ast.parse(path.read_text())
    typing_only = {  # under `if TYPE_CHECKING:` (annotations only: never run)
        id(x) for n in ast.walk(tree)
        if isinstance(n, ast.If) and getattr(n.test, 'id', None) == 'TYPE_CHECKING'
        for x in ast.walk(n)
    }
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom) or id(node) in typing_only:
            continue
        if node.level:
            base = name.split('.') if is_pkg else name.split('.')[:-1]
            base = base[:len(base) - (node.level - 1)]
            target = '.'.join(base + ([node.module] if node.module else []))
        elif node.module and node.module.split('.')[0] == 'passive_compensation_ros':
            target = node.module
        else:
            continue
        for a in node.names:
            sub = f'{target}.{a.name}'
            if sub in modules:
                yield sub, node.lineno
            elif not (target == 'passive_compensation_ros' and a.name == '__version__'):
                yield target, node.lineno


GROUND = ('passive_compensation_ros.floats', 'passive_compensation_ros.realtime',
          'passive_compensation_ros.locks', 'passive_compensation_ros.params.schema')


def _layer(name):
    if name in GROUND:
        return ''
    parts = name.split('.')
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else ''


def _graph():
    modules = _modules()
    return {m: {t for t, _ in _imports(m, p, modules)} - {m} for m, p in modules.items()}, modules


def test_every_module_imports_only_its_layer_and_those_below():
    graph, modules = _graph()
    wrong = []
    for m, path in modules.items():
        for t, line in _imports(m, path, modules):
            if t == m:
                continue
            if m in FACADES:
                ok = _layer(t) not in ('nodes', 'studies') and t not in FACADES
            else:
                ok = t not in FACADES and LAYERS.index(_layer(t)) <= LAYERS.index(_layer(m))
            if not ok:
                wrong.append(f'{path.relative_to(ROOT)}:{line} imports {t}')
    assert not wrong, wrong


def test_the_ground_floor_imports_nothing_of_ours():
    graph, _ = _graph()
    for m in GROUND:
        assert not graph[m], (m, graph[m])


def test_no_import_cycle():
    """Lazy imports (inside functions) count: a cycle through them is a cycle of design."""
    graph, _ = _graph()
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    # A package's __init__ re-exporting its own modules is no cycle of design: leave those out.
    cycles = [c for c in cycles if not all(x.startswith(c[0] + '.') or x == c[0] for x in c)]
    assert not cycles, cycles


@pytest.mark.parametrize('module, names', [
    ('passive_compensation_ros', ['RobotModel', 'ConstantField', 'PotentialField',
                                  'PassiveController', 'TaskCurveField',
                                  'SampledPassiveController', 'simulate']),
    ('passive_compensation_ros.model', ['RobotModel', 'resolve_urdf']),
    ('passive_compensation_ros.fields', ['ConstantField', 'PotentialField', 'CurveField']),
    ('passive_compensation_ros.control', ['PassiveController', 'ControlTerms', 'Energies']),
    ('passive_compensation_ros.sampled', ['SampledPassiveController', 'SampledTerms']),
    ('passive_compensation_ros.task_curve', ['TaskCurveField', 'desired_geometry']),
])
def test_old_import_paths_keep_working(module, names):
    """CONTRACT.md's public imports and the modules users may have imported before the layout."""
    mod = importlib.import_module(module)
    root = importlib.import_module('passive_compensation_ros')
    for n in names:
        assert hasattr(mod, n), f'{module}.{n} is gone'
        if hasattr(root, n):  # one class, whichever path it came by
            assert getattr(mod, n) is getattr(root, n)
