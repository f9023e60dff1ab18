"""The README and docs/: the API snippet runs, links resolve, nothing points outside a clone."""

import re
import subprocess
import sys

from conftest import ROOT

README = (ROOT / 'README.md').read_text()


def test_the_readme_api_snippet_runs_and_shows_a_workless_steering_torque():
    (snippet,) = re.findall(r'```python\n(.*?)```', README, re.S)
    out = subprocess.run([sys.executable, '-c', snippet], capture_output=True, text=True,
                         timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    power = float(out.stdout.split()[-1])
    assert abs(power) < 1e-12  # <tau_a | qdot> = 0 (eq. 12) to rounding


def test_the_readme_is_short_and_its_links_resolve():
    assert len(README.splitlines()) <= 160
    first_figure = next(i for i, line in enumerate(README.splitlines()) if line.startswith('!['))
    assert first_figure < 40
    docs = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
    for doc in docs:
        for target in re.findall(r'\]\(([^)#\s]+)\)', doc.read_text()):
            if not target.startswith('http'):
                assert (doc.parent / target).exists(), (doc.name, target)


def test_nothing_points_outside_a_clone():
    """No ../shared paths (they exist only in the developers' workspace) and no issue numbers."""
    files = [ROOT / 'README.md', *(ROOT / 'docs').glob('*.md'), *(ROOT / 'config').glob('*.yaml'),
             *(ROOT / 'passive_compensation_ros').rglob('*.py'), *(ROOT / 'test').glob('*.py')]
    for f in files:
        text = f.read_text()
        assert '../shared' not in text or f.name == 'test_docs.py', f
        found = re.search(r'.{0,30}\b[Ii]ssue \d+.{0,30}', text)
        assert not found, (f, found and found.group())


def test_no_function_in_the_package_is_longer_than_60_lines():
    """A function a reader can hold in view: the redesign's rule, kept by this test."""
    import ast

    long = []
    for path in (ROOT / 'passive_compensation_ros').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > 60:
                    long.append(f'{path.name}:{node.name} ({lines} lines)')
    assert not long, long


#: Modules allowed past 400 lines, and why.
LONG_MODULES = {
    # The node: its topics, commander checks, plant and report in one place (its two loops are
    # in sim_loops.py); splitting the commander checks off would scatter one protocol.
    'nodes/robot_sim.py',
}


def test_no_module_in_the_package_is_longer_than_400_lines():
    """A module a reader can take in at one sitting; the exemptions say why."""
    pkg = ROOT / 'passive_compensation_ros'
    long = [
        f'{path.relative_to(pkg)} ({n} lines)'
        for path in pkg.rglob('*.py')
        if (n := len(path.read_text().splitlines())) > 400
        and str(path.relative_to(pkg)) not in LONG_MODULES
    ]
    assert not long, long


def test_the_energy_field_reference_is_made_from_the_record():
    """docs/energy_fields.md is what `make docs` writes from control.energy_record."""
    from passive_compensation_ros.control import energy_record

    text = (ROOT / 'docs' / 'energy_fields.md').read_text()
    assert text == energy_record.document(), 'docs/energy_fields.md is stale: run make docs'
