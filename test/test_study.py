"""The study command (studies/study): the spec, the rows, resume, Ctrl-C, a cluster."""

import os
import signal
import socket
import subprocess
import sys
import threading
import time

from conftest import ROOT
import numpy as np
from passive_compensation_ros.studies.reference import scenario_sampled
from passive_compensation_ros.studies.study import engine, run, spec
import pytest
import yaml

pytest.importorskip('pyarrow', reason='the study results are Parquet: pip install pyarrow')
FIG6 = str(ROOT / 'config' / 'fig6_lines.yaml')


def _spec(tmp_path, duration=0.2, **study):
    body = {'scenario': FIG6, 'duration': duration, **study}
    path = tmp_path / 'spec.yaml'
    path.write_text(yaml.safe_dump({'study': body}))
    return spec.load(str(path))


@pytest.mark.parametrize('sweep, why', [
    ({'passive_controller.bata': [1.0]}, "passive_controller has no parameter 'bata'"),
    ({'controller.beta': [1.0]}, "'controller.beta' is not 'node.parameter'"),
    ({'passive_controller.beta': [-1.0]}, "parameter 'beta' must be"),
    ({'passive_controller.beta': {'log': [0.0, 5.0], 'n': 3}}, 'a log range needs a, b > 0'),
    ({'passive_controller.beta': {'lin': [1.0, 5.0], 'n': 0}}, 'n must be an integer >= 1'),
    ({'passive_controller.beta': {'lin': [1.0, '.inf'], 'n': 2}}, 'with finite a, b'),
    ({'passive_controller.beta': []}, 'an empty list sweeps nothing'),
    ({'robot_sim.command_delay': [0.5]}, 'must be int values'),
])
def test_a_bad_sweep_is_refused_with_its_name(tmp_path, sweep, why):
    with pytest.raises(spec.SpecError, match='study.sweep') as e:
        _spec(tmp_path, sweep=sweep)
    assert why in str(e.value)


def test_a_bad_spec_is_refused_before_any_run(tmp_path):
    for study, why in [({'loop': 'cloud'}, 'study.loop must be one of offline, ros'),
                       ({'repeats': 0}, 'study.repeats must be an integer >= 1'),
                       ({'colour': 'red'}, "unknown key(s) ['colour']"),
                       ({'figures': [{'x': 'robot_sim.rate_hz', 'metric': 'm'}]},
                        "'robot_sim.rate_hz' is not a swept parameter")]:
        with pytest.raises(spec.SpecError) as e:
            _spec(tmp_path, **study)
        assert why in str(e.value)
    with pytest.raises(spec.SpecError, match="no file 'nowhere.yaml'"):
        spec.parse({'study': {'scenario': 'nowhere.yaml'}})


@pytest.mark.parametrize('name', sorted(p.name for p in (ROOT / 'config/studies').glob('*.yaml')))
def test_the_shipped_specs_parse(name):
    s = spec.load(str(ROOT / 'config' / 'studies' / name))
    assert s.points() and all(f['metric'] for f in s.figures)


def test_ranges_grids_and_random_points(tmp_path):
    s = _spec(tmp_path, sweep={'passive_controller.beta': {'log': [0.5, 50.0], 'n': 3},
                               'robot_sim.command_delay': [0, 2]}, repeats=2)
    np.testing.assert_allclose(s.axes['passive_controller.beta'], [0.5, 5.0, 50.0], rtol=1e-12)
    pts = s.points()
    assert len(pts) == 12 and len({s.run_key(p) for p in pts}) == 12  # every run its own key
    r = _spec(tmp_path, sweep={'passive_controller.beta': [1.0, 2.0, 3.0]}, mode='random',
              samples=5, seed=3)
    assert len(r.points()) == 5 and r.points() == r.points()  # seeded: the same draw each time


def test_a_row_is_the_offline_sampled_loop(tmp_path):
    """A study's offline run is scenario_sampled on the point's parameters, to the last bit."""
    s = _spec(tmp_path, sweep={'robot_sim.command_delay': [1]}, metrics=['kinetic_drift'])
    point = s.points()[0]
    r = run.row(s, point)
    assert r['status'] == 'ok', r
    params = s.parameters(point)
    m, *_ = scenario_sampled(params, correction=True,
                             channel={'command_delay': 1, 'late_probability': 0.0,
                                      'late_burst': 1, 'late_seed': 0})
    assert {k: r[k] for k, v in m.items() if isinstance(v, float)} == {
        k: v for k, v in m.items() if isinstance(v, float)}
    assert r['kinetic_drift'] > 1e-6  # the delay is in (no delay: 1.8e-9 over these 0.2 s)


def test_a_failing_run_is_a_row_not_a_lost_study(tmp_path):
    """plant.type mujoco with a URDF MuJoCo cannot read stands for any run that raises."""
    s = _spec(tmp_path, sweep={'passive_controller.beta': [1.5]}, metrics=['no_such_metric'])
    rows = engine.execute(s, str(tmp_path / 'out'), workers=0, progress=False, say=lambda m: None)
    assert [r['status'] for r in rows] == ['error'] and 'no_such_metric' in rows[0]['error']
    assert engine.read_results(str(tmp_path / 'out'))[0]['status'] == 'error'


def test_resume_runs_only_what_the_folder_lacks(tmp_path, monkeypatch):
    out = str(tmp_path / 'out')
    calls = []
    real = run.row
    monkeypatch.setattr(run, 'row', lambda s, p, *keep: calls.append(p) or real(s, p, *keep))
    first = _spec(tmp_path, sweep={'robot_sim.command_delay': [0, 1]})
    engine.execute(first, out, workers=0, progress=False, say=lambda m: None)
    grown = _spec(tmp_path, sweep={'robot_sim.command_delay': [0, 1, 2]})
    rows = engine.execute(grown, out, workers=0, progress=False, say=lambda m: None)
    assert [p['robot_sim.command_delay'] for p in calls] == [0, 1, 2]  # 0 and 1 once each
    assert [r['robot_sim.command_delay'] for r in rows] == [0, 1, 2]
    assert len(engine.read_results(out)) == 3


def _metrics(rows):
    return [{k: v for k, v in r.items() if k not in ('wall_s', 'traceback')} for r in rows]


@pytest.mark.slow
def test_the_worker_count_never_changes_a_number(tmp_path):
    """Serial in this process against a local cluster of 2 worker processes: bit for bit."""
    pytest.importorskip('distributed', reason='the engine is Dask: pip install dask[distributed]')
    s = _spec(tmp_path, sweep={'robot_sim.command_delay': [0, 2],
                               'robot_sim.late_probability': [0.0, 0.3]}, repeats=2)
    serial = engine.execute(s, str(tmp_path / 'a'), workers=0, progress=False, say=lambda m: None)
    dask = engine.execute(s, str(tmp_path / 'b'), workers=2, progress=False, say=lambda m: None)
    assert len(serial) == 8 and all(r['status'] == 'ok' for r in serial)
    assert _metrics(serial) == _metrics(dask)
    # The seeds are the lockstep timing's draws: two repeats of a lossy point differ.
    lossy = [r for r in serial if r['robot_sim.late_probability'] == 0.3]
    assert lossy[0]['kinetic_drift'] != lossy[1]['kinetic_drift']


def _free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_killed_worker_loses_no_run(tmp_path):
    """A real cluster (a scheduler and two workers, processes of their own); SIGKILL one."""
    pytest.importorskip('distributed', reason='the engine is Dask: pip install dask[distributed]')
    port = _free_port()
    addr = f'tcp://127.0.0.1:{port}'
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    procs = [subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_scheduler', '--host',
                               '127.0.0.1', '--port', str(port), '--no-dashboard'],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [sys.executable, '-m', 'distributed.cli.dask_worker', addr, '--nthreads', '1',
                 '--no-nanny', '--no-dashboard'],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        s = _spec(tmp_path, duration=5.0, sweep={'robot_sim.command_delay': [0, 1, 2, 3, 4, 5]})
        out = str(tmp_path / 'out')
        result = {}
        t = threading.Thread(target=lambda: result.update(rows=engine.execute(
            s, out, scheduler=addr, progress=False, say=lambda m: None)))
        t.start()
        end = time.monotonic() + 120
        while not engine.rows_done(out) and time.monotonic() < end:
            time.sleep(0.05)
        assert engine.rows_done(out), 'no run finished'
        procs[1].send_signal(signal.SIGKILL)  # a worker, mid-study
        t.join(180)
        assert not t.is_alive()
        rows = result['rows']
        assert [r['robot_sim.command_delay'] for r in rows] == [0, 1, 2, 3, 4, 5]
        assert all(r['status'] == 'ok' for r in rows), [r['error'] for r in rows]
        assert len(engine.read_results(out)) == 6
    finally:
        for p in procs:
            p.kill()
            p.wait(10)


@pytest.mark.slow
def test_ctrl_c_keeps_what_finished_and_the_next_run_goes_on(tmp_path):
    pytest.importorskip('distributed', reason='the engine is Dask: pip install dask[distributed]')
    spec_path = tmp_path / 'spec.yaml'
    spec_path.write_text(yaml.safe_dump({'study': {
        'scenario': FIG6, 'duration': 3.0,
        'sweep': {'robot_sim.command_delay': list(range(8))}}}))
    out = tmp_path / 'out'
    # As a study started at a terminal: Ctrl-C raises KeyboardInterrupt. (A test run started in
    # the background by a script inherits SIGINT ignored, and so would the study.)
    cmd = [sys.executable, '-c', 'import runpy, signal; signal.signal(signal.SIGINT, '
           'signal.default_int_handler); runpy.run_module("passive_compensation_ros.studies.'
           'study", run_name="__main__", alter_sys=True)', str(spec_path),
           '--out', str(out), '--workers', '1', '--no-progress']
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + 120
    while not engine.rows_done(str(out)) and time.monotonic() < end and p.poll() is None:
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    kept = engine.read_results(str(out))
    assert 1 <= len(kept) < 8 and all(r['status'] == 'ok' for r in kept)
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f'{len(kept)} already in' in again.stdout
    assert len(engine.read_results(str(out))) == 8


def test_report_redraws_from_the_parquet_alone(tmp_path):
    spec_path = tmp_path / 'spec.yaml'
    spec_path.write_text(yaml.safe_dump({'study': {
        'scenario': FIG6, 'duration': 0.2,
        'sweep': {'robot_sim.command_delay': [0, 2],
                  'passive_controller.energy_correction.enabled': [True, False]},
        'figures': [{'x': 'robot_sim.command_delay',
                     'y': 'passive_controller.energy_correction.enabled',
                     'metric': 'kinetic_drift', 'threshold': 1e-4}]}}))
    out = tmp_path / 'out'
    from passive_compensation_ros.studies.study import main

    assert main([str(spec_path), '--out', str(out), '--workers', '0', '--no-progress']) == 0
    md = (out / 'study.md').read_text()
    assert '4 runs (offline loop), 0 failed' in md
    assert (out / 'figure_1_kinetic_drift.png').exists()
    os.remove(out / 'study.md')
    os.remove(out / 'figure_1_kinetic_drift.png')
    assert main([str(out), '--report']) == 0
    assert (out / 'study.md').read_text() == md and (out / 'figure_1_kinetic_drift.png').exists()
    # The energy mode beats plain hold at each delay: the map shows what it should.
    rows = engine.read_results(str(out))
    by = {(r['robot_sim.command_delay'], r['passive_controller.energy_correction.enabled']):
          r['kinetic_drift'] for r in rows}
    assert by[(0, True)] < by[(0, False)] and by[(2, True)] < by[(2, False)]


@pytest.mark.ros
@pytest.mark.slow
def test_the_ros_loop_gives_the_offline_numbers(tmp_path):
    """
    loop: ros runs the nodes (run_scenario, a process per run): lockstep equals offline.

    Two runs at once on two Dask workers, each in a DDS domain of its own (held with a lock
    file): had they heard each other, the sims would have refused the other's commands.
    """
    pytest.importorskip('distributed', reason='the engine is Dask')
    s = _spec(tmp_path, duration=0.3, sweep={'robot_sim.command_delay': [0, 1]})
    offline = engine.execute(s, str(tmp_path / 'a'), workers=0, progress=False,
                             say=lambda m: None)
    ros = engine.execute(spec.parse({'study': {**_body(s), 'loop': 'ros'}}),
                         str(tmp_path / 'b'), workers=2, progress=False, say=lambda m: None)
    assert all(r['status'] == 'ok' for r in ros), [r['error'] for r in ros]
    for a, b in zip(offline, ros):
        # The same RK4 and law, the states recorded as float64: equal to the last bit here;
        # 1e-12 relative leaves room for another platform's libm.
        assert b['kinetic_drift'] == pytest.approx(a['kinetic_drift'], rel=1e-12, abs=0.0)
        # beta_0 (eq. 13) at every state: the offline loop's (at most 1 000 states: all 301 here)
        # and the energy topic's.
        assert b['beta0_max'] == pytest.approx(a['beta0_max'], rel=1e-9)
        assert b['fraction_beta_above_beta0'] == a['fraction_beta_above_beta0'] == 1.0
    assert ros[1]['kinetic_drift'] > 1e3 * ros[0]['kinetic_drift']  # the delay shows


def _body(s):
    return {'scenario': s.scenario, 'duration': s.duration,
            'sweep': {k: list(v) for k, v in s.axes.items()}}


@pytest.mark.parametrize('workers', [0, 1], ids=['serial', 'dask'])
def test_a_run_past_its_time_limit_is_a_timeout_row(tmp_path, workers):
    """Fig. 6 for 60 s takes ~15 s here; a 0.5-s limit stops it (checked every 1 000 steps)."""
    if workers:
        pytest.importorskip('distributed', reason='the engine is Dask')
    s = _spec(tmp_path, duration=60.0, timeout=0.5, sweep={'robot_sim.command_delay': [0]})
    t0 = time.monotonic()
    rows = engine.execute(s, str(tmp_path / 'out'), workers=workers, progress=False,
                          say=lambda m: None)
    assert [r['status'] for r in rows] == ['timeout'] and '0.5 s' in rows[0]['error']
    assert rows[0]['wall_s'] < 5.0 and time.monotonic() - t0 < 60.0


def test_cases_cross_the_grid_and_what_they_cannot_hold_is_refused(tmp_path):
    s = _spec(tmp_path, loop='ros', sweep={'robot_sim.rate_hz': [100.0, 1000.0]},
              cases=[{'label': 'hold', 'passive_controller.energy_correction.enabled': False},
                     {'label': 'pvfc', 'controller': 'pvfc_controller',
                      'pvfc_controller.gamma': 2.0}])
    pts = s.points()
    assert [(p['robot_sim.rate_hz'], p['case']) for p in pts] == [
        (100.0, 'hold'), (100.0, 'pvfc'), (1000.0, 'hold'), (1000.0, 'pvfc')]
    assert [s.controller(p) for p in pts[:2]] == ['passive_controller', 'pvfc_controller']
    assert s.parameters(pts[1])['pvfc_controller']['gamma'] == 2.0
    assert len({s.run_key(p) for p in pts}) == 4
    for study, why in [
        ({'cases': [{'controller': 'pvfc_controller'}]}, 'pvfc_controller need loop: ros'),
        ({'recordings': True}, 'recordings need loop: ros'),
        ({'loop': 'ros', 'cases': [{'label': 'a'}, {'label': 'a'}]}, 'two cases have one label'),
        ({'loop': 'ros', 'cases': [{'controller': 'pid'}]},
         'study.cases[0].controller must be one of'),
        ({'loop': 'ros', 'cases': [{'passive_controller.beta': -1.0}]},
         "study.cases[0].passive_controller.beta: parameter 'beta' must be"),
        ({'loop': 'ros', 'sweep': {'passive_controller.beta': [1.0]},
          'cases': [{'passive_controller.beta': 2.0}]}, "'passive_controller.beta' is also swept"),
        ({'loop': 'ros', 'measure': 'passive_compensation_ros.studies.compare:nothing'},
         "study.measure must name a function as 'module:function'"),
    ]:
        with pytest.raises(spec.SpecError) as e:
            _spec(tmp_path, **study)
        assert why in str(e.value)


@pytest.mark.parametrize('command, name', [('compare', 'compare_fig6'),
                                           ('sensor_study', 'sensors_fig6')])
def test_the_batch_commands_are_their_shipped_specs(command, name):
    """The batch commands run config/studies/<name>.yaml: the same runs, key for key."""
    import importlib

    mod = importlib.import_module(f'passive_compensation_ros.studies.{command}')
    built = spec.parse(mod.spec(FIG6))
    shipped = spec.load(str(ROOT / 'config' / 'studies' / f'{name}.yaml'))
    assert [built.run_key(p) for p in built.points()] == [
        shipped.run_key(p) for p in shipped.points()]
    assert [p.get('case') for p in built.points()] == [p.get('case') for p in shipped.points()]
    assert (built.measure, built.recordings, built.loop) == (shipped.measure, True, 'ros')
