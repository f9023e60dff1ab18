"""Scenario YAML files: what a wrong file gives (a one-line reason, exit 2 from run_scenario)."""

from conftest import ROOT
from passive_compensation_ros.params import build, scenario, schema as parameter_schema
from passive_compensation_ros.studies import run_scenario
import pytest


def test_the_shipped_scenarios_load():
    for path in sorted((ROOT / 'config').glob('*.yaml')):
        s = scenario.load(path)
        assert {'robot_sim', 'passive_controller'} <= set(s), path.name
        assert set(s) <= {'robot_sim', 'passive_controller', 'pvfc_controller',
                          'passive_ds_controller', 'analysis', 'live_path'}
        assert run_scenario.live_path.check(s.get('live_path')) is None, path.name
        if 'passive_ds_controller' in s:  # its values, on the scenario's field, build
            ds = parameter_schema.node_schema('passive_ds_controller')
            shared = {k: v for k, v in s['passive_controller'].items() if k in ds}
            build.passive_ds({**shared, **s['passive_ds_controller']})
        assert s['robot_sim']['rate_hz'] == 1000.0


@pytest.mark.parametrize('section, why', [
    ({'at': -1.0, 'points': [0.0] * 6}, 'live_path.at must be the time [s]'),
    ({'at': 1.0, 'points': [0.0, 1.0]}, 'live_path.points must be x, y, z of 2 or more'),
    ({'at': 1.0, 'points': [0.0] * 6, 'when': 2}, "unknown key(s) ['when']"),
])
def test_a_bad_live_path_is_refused_before_the_run(section, why):
    assert why in run_scenario.live_path.check(section)


@pytest.mark.parametrize(
    'text, reason',
    [
        (None, 'scenario file not found'),
        ('robot_sim: [unclosed', 'is not valid YAML'),
        ('- a\n- b\n', "expected 'node_name: ros__parameters: ...'"),
        ('robot_sim:\n  rate_hz: 10\n', "'robot_sim' has no 'ros__parameters' section"),
        # Before: ran silently from rest (the key is not a parameter ROS would see either).
        (
            'robot_sim:\n  ros__parameters:\n    rate_hz: 10.0\n  initial:\n    q: [0.1, 0.2]\n',
            "'robot_sim' has 'initial' beside 'ros__parameters'",
        ),
        (
            'robot_sim:\n  ros__parameters: [1, 2]\n',
            "'robot_sim.ros__parameters' must be a mapping",
        ),
    ],
)
def test_bad_scenario_files(tmp_path, capfd, text, reason):
    path = tmp_path / 's.yaml'
    if text is not None:
        path.write_text(text)
    with pytest.raises(scenario.ScenarioError, match=reason):
        scenario.load(path)
    assert run_scenario.main([str(path), '--out', str(tmp_path / 'out'), '--no-figures']) == 2
    err = capfd.readouterr().err.strip()
    assert err.startswith('[ERROR]') and reason.split("'")[0] in err and 'Traceback' not in err


@pytest.mark.ros
def test_wrong_parameters_in_a_scenario_name_them(tmp_path, capfd):
    base = (ROOT / 'config' / 'fig6_lines.yaml').read_text()
    for bad, reason in [
        (base.replace('beta: 1.5', 'beta: fast'), "'beta' must be of type double"),
        (
            base.replace('beta: 1.5', 'betta: 1.5'),
            "unknown parameter(s) for node 'passive_controller': betta",
        ),
        (
            base.replace('rate_hz: 1000.0', 'rate_hz: 1000.0\n    model:\n      urdf: /nope.urdf'),
            'URDF not found',
        ),
        # Before: ignored, and the run used beta = 1.5 instead of the file's 3.0.
        (
            base.replace('passive_controller:', 'passive_controler:').replace(
                'beta: 1.5', 'beta: 3.0'
            ),
            "node section 'passive_controler' is not a node of the run (robot_sim, "
            'passive_controller, pvfc_controller, passive_ds_controller); did you mean '
            "'passive_controller'?",
        ),
    ]:
        path = tmp_path / 's.yaml'
        path.write_text(bad)
        assert (
            run_scenario.main(
                [str(path), '--out', str(tmp_path / 'out'), '--no-figures', '--duration', '0.1']
            )
            == 2
        )
        err = capfd.readouterr().err
        assert reason in err and 'Traceback' not in err, err


@pytest.mark.ros
def test_malformed_urdf_is_a_clear_error(tmp_path, capfd):
    urdf = tmp_path / 'bad.urdf'
    urdf.write_text("<robot name='x'><link name='a'></robot")
    base = (ROOT / 'config' / 'fig6_lines.yaml').read_text()
    path = tmp_path / 's.yaml'
    path.write_text(
        base.replace('rate_hz: 1000.0', f'rate_hz: 1000.0\n    model:\n      urdf: {urdf}')
    )
    assert (
        run_scenario.main(
            [str(path), '--out', str(tmp_path / 'out'), '--no-figures', '--duration', '0.1']
        )
        == 2
    )
    err = capfd.readouterr().err
    assert 'cannot parse URDF' in err and 'Traceback' not in err, err


def test_a_wildcard_section_applies_to_every_node_as_in_ros(tmp_path):
    """'/**:' is how a ROS params file addresses every node (namespaced ones too): both get it."""
    text = (
        ROOT / 'config' / 'fig6_lines.yaml'
    ).read_text() + '/**:\n  ros__parameters:\n    model:\n      link_masses: [2.0, 2.0]\n'
    path = tmp_path / 's.yaml'
    path.write_text(text)
    params = scenario.load(path)
    run_scenario._check_sections(str(path), params)
    assert (
        params['robot_sim']['model.link_masses']
        == params['passive_controller']['model.link_masses']
        == [2.0, 2.0]
    )
    assert params['robot_sim']['rate_hz'] == 1000.0 and params['passive_controller']['beta'] == 1.5


@pytest.mark.parametrize(
    'args, reason',
    [
        (
            ['--rate-hz', '-5'],
            '--rate-hz: must be a finite number > 0, got -5',
        ),  # before: blamed energy_correction.period
        (['--duration', 'nan'], '--duration: must be a finite number > 0, got nan'),
        (['--rate', '100'], 'unrecognized arguments: --rate'),  # before: taken as --rate-hz
    ],
)
def test_command_line_values_are_checked_as_themselves(tmp_path, capsys, args, reason):
    with pytest.raises(SystemExit) as exc:
        run_scenario.main(
            [str(ROOT / 'config' / 'fig6_lines.yaml'), '--out', str(tmp_path / 'o'), *args]
        )
    assert exc.value.code == 2 and reason in capsys.readouterr().err


@pytest.mark.ros
def test_a_second_run_does_not_overwrite_the_first(tmp_path, capfd):
    """
    A second run does not overwrite the first.

    Before: a second run replaced runs/<scenario>/ without a word. Now it goes to <folder>-2 and
    says so; --force overwrites.
    """
    cfg, out = str(ROOT / 'config' / 'fig6_lines.yaml'), tmp_path / 'fig6'
    base = [cfg, '--out', str(out), '--duration', '0.05', '--no-figures']
    assert run_scenario.main(base) == 0
    first = (out / 'run.mcap').stat().st_mtime_ns
    assert run_scenario.main(base) == 0
    assert f'{out} holds a run already: writing {out}-2' in capfd.readouterr().out
    assert (out / 'run.mcap').stat().st_mtime_ns == first and (
        tmp_path / 'fig6-2' / 'run.mcap'
    ).exists()
    assert run_scenario.main(base + ['--force']) == 0
    assert (out / 'run.mcap').stat().st_mtime_ns != first and not (tmp_path / 'fig6-3').exists()


@pytest.mark.ros
def test_ur5_reaches_for_a_point_with_a_task_space_potential(tmp_path):
    """
    config/ur5_target.yaml through the ROS loop, 2 s at 1 kHz: U_k + U kept, per-joint limits.

    A UR5 from example-robot-data (package://), gravity on, m = 3 < n = 6. U_k + U drifts 5.2e-8
    over the 10 s run as measured (1e-6 is the issue's bound); the tool comes within 0.1 m of
    the target in the first 2 s (from 0.21 m).
    """
    import os

    import numpy as np
    from passive_compensation_ros.model.robot import resolve_urdf
    from passive_compensation_ros.recording import runs

    try:
        resolve_urdf('package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf')
    except FileNotFoundError:
        pytest.skip('example-robot-data is not installed (requirements.txt pins it)')
    m = run_scenario.run(str(ROOT / 'config' / 'ur5_target.yaml'), str(tmp_path), duration=2.0,
                         domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False)
    assert m['total_energy_drift'] < 1e-6
    r = runs.load(str(tmp_path / 'run.mcap'))
    _, q, _, effort, names = r.joint_states()
    assert len(names) == 6 and len(q) == 2001
    plant = r.plant_model()
    target = r.parameters['passive_controller']['potential.target']
    d = [np.linalg.norm(plant.tip_position(x) - target) for x in q]
    assert d[0] > 0.2 and min(d) < 0.1
    # The URDF text is in the recording: the models rebuild without the file.
    assert set(r.urdf) == {'robot_sim', 'passive_controller'}
    r.parameters['robot_sim']['model.urdf'] = '/moved/away/ur5_robot.urdf'
    assert r.plant_model().n == 6
    # Each joint within its own URDF effort limit once gravity compensation is taken out.
    G = np.array([plant.gravity_torque(x) for x in q])
    assert np.all(np.abs(effort[1:] - G[:-1]) <= plant.effort_limits * (1 + 1e-9))


@pytest.mark.ros
def test_the_two_link_tip_turns_onto_a_circle_drawn_in_task_space(tmp_path):
    """
    config/two_link_circle.yaml through the ROS loop, 4 s at 1 kHz, the energy mode on.

    Measured over the full 20 s: the tip within 3.9e-6 m of the circle for t >= 10 s, kinetic
    drift 3.7e-8. In 4 s the distance falls from 0.186 m to 4.3e-5 m: bounds 1e-3 m and 1e-6.
    The recording carries the analysis section (settle) and its metrics the tracking figures.
    """
    import os

    from passive_compensation_ros.recording import runs

    m = run_scenario.run(str(ROOT / 'config' / 'two_link_circle.yaml'), str(tmp_path),
                         duration=4.0, domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True,
                         figures=False)
    assert m['curve_distance_start_m'] == pytest.approx(0.186, abs=1e-6)
    assert m['curve_distance_final_m'] < 1e-3 and m['kinetic_drift'] < 1e-6
    assert m['fraction_beta_above_beta0'] == 1.0  # beta = 15 above beta_0 all along
    r = runs.load(str(tmp_path / 'run.mcap'))
    assert r.analysis == {'settle': 10.0}


@pytest.mark.ros
def test_markers_show_the_curve_the_trail_and_j_w(tmp_path):
    """
    passive_controller/markers, recorded, decoded by rosbags: 10 per second of sim time.

    id 0 the circle (on it to 1e-12 m), id 1 the tip's trail (its last point the tip of the
    state), id 2 the arrow from the tip along J w (0.2 s of it): the recorded state gives both.
    """
    import os

    import numpy as np
    from passive_compensation_ros.recording import runs

    Reader = pytest.importorskip('rosbags.rosbag2', reason='rosbags cross-checks').Reader
    from rosbags.typesys import get_typestore, Stores

    run_scenario.run(str(ROOT / 'config' / 'two_link_circle.yaml'), str(tmp_path), duration=1.0,
                     domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False)
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / 'run.mcap') as rb:
        conn, = [c for c in rb.connections if c.topic == '/passive_controller/markers']
        assert conn.msgtype == 'visualization_msgs/msg/MarkerArray'
        arrays = [store.deserialize_cdr(raw, conn.msgtype) for _, _, raw in rb.messages([conn])]
    assert len(arrays) == 11  # t = 0, 0.1, ..., 1.0 s
    r = runs.load(str(tmp_path / 'run.mcap'))
    t, q, _, _, _ = r.joint_states()
    model, field = r.plant_model(), r.controller().field
    curve, trail, arrow = arrays[-1].markers
    assert curve.header.frame_id == 'base_link' and len(curve.points) == 361
    for p in curve.points[::40]:
        assert field.distance([p.x, p.y]) < 1e-12
    k = int(np.argmin(np.abs(t - (trail.header.stamp.sec + 1e-9 * trail.header.stamp.nanosec))))
    x, J = model.tip_kinematics(q[k])
    tip = trail.points[-1]
    np.testing.assert_allclose([tip.x, tip.y, tip.z], x, atol=1e-12)
    end = x + 0.2 * J @ field.w(model, q[k])
    np.testing.assert_allclose([arrow.points[1].x, arrow.points[1].y, arrow.points[1].z], end,
                               atol=1e-12)
    # The energy message's distance: the same state's tip to the circle (1e-12 m, one formula).
    e = r.energy()
    k = int(np.argmin(np.abs(t - e['t'][-1])))
    assert e['distance'][-1] == pytest.approx(field.distance(model.tip_position(q[k])), abs=1e-12)
    assert np.all(np.isfinite(e['distance']))


def test_numbers_are_read_as_yaml_1_2_reads_them_as_ros_does(tmp_path):
    """2e0, 1e300 and 1.0e300 are floats (YAML 1.1 read them as strings); quoted ones stay text."""
    f = tmp_path / 's.yaml'
    f.write_text('passive_controller:\n  ros__parameters:\n    beta: 2e0\n    w_min: 1.0e-6\n'
                 "    field.w: [1e0, -2E+0]\n    note: '2e0'\n    n: 12\n    big: 1.0e300\n")
    p = scenario.load(f)['passive_controller']
    assert p == {'beta': 2.0, 'w_min': 1e-6, 'field.w': [1.0, -2.0], 'note': '2e0', 'n': 12,
                 'big': 1e300}
    assert type(p['n']) is int and type(p['beta']) is float


@pytest.mark.parametrize('section, reason', [
    ('spread_windows: banana', 'analysis.spread_windows must be'),
    ('spread_windows: [5.0, 1.0]', 'analysis.spread_windows must be'),
    ('spread_windows: [1.0, 2.0, 3.0]', 'analysis.spread_windows must be'),
    ('settle: -1.0', 'analysis.settle must be'),
    ('settle: .nan', 'analysis.settle must be'),
    ('setle: 10.0', "analysis: unknown key(s) 'setle'"),
])
def test_a_bad_analysis_section_is_refused_before_the_run(tmp_path, capfd, section, reason):
    """It crashed the metrics after the run (a numpy error, exit 1); unknown keys went unseen."""
    text = (ROOT / 'config' / 'fig6_lines.yaml').read_text().split('analysis:')[0]
    path = tmp_path / 's.yaml'
    path.write_text(text + f'analysis:\n  ros__parameters:\n    {section}\n')
    assert run_scenario.main([str(path), '--out', str(tmp_path / 'out'), '--no-figures']) == 2
    err = capfd.readouterr().err.strip()
    assert err.startswith('[ERROR]') and reason in err and 'Traceback' not in err, err
    assert not (tmp_path / 'out' / 'run.mcap').exists()  # refused before anything ran
