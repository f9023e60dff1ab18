"""Metrics and figures (plot_run): the plotted arrays are the recording's data."""

import numpy as np
from passive_compensation_ros.analysis import figures
from passive_compensation_ros.analysis.plot_run import main as plot_run_main
from passive_compensation_ros.recording import runs


def test_plot_run_draws_the_recorded_data(fig6_recording, tmp_path):
    path, _ = fig6_recording
    run = runs.load(str(path))
    paths, (fig1, fig2, fig3) = figures.plot(run, str(tmp_path), 'fig6')
    assert [p.rsplit('/', 1)[1] for p in paths] == ['tip_path.png', 'energies.png', 'control.png']
    for p in paths:
        assert p.endswith('.png')
        with open(p, 'rb') as f:
            assert f.read(8) == b'\x89PNG\r\n\x1a\n'
    t, q, qdot, _, _ = run.joint_states()
    arm = run.plant_model()
    # Upper panel: the tip path is the forward kinematics of the recorded joint positions.
    tip = np.array([arm.tip_position(x)[:2] for x in q])
    np.testing.assert_allclose(fig1.axes[0].lines[0].get_xydata(), tip, atol=1e-12)
    # Lower panel: kinetic energy of the recorded state in the true metric, against header time.
    kin = fig2.axes[0].lines[0].get_xydata()
    np.testing.assert_allclose(kin[:, 0], t)
    np.testing.assert_allclose(
        kin[:, 1], [0.5 * v @ arm.mass_matrix(x) @ v for x, v in zip(q, qdot)], rtol=1e-12
    )
    labels = [line.get_label() for line in fig2.axes[0].lines]
    assert labels[:3] == [
        'kinetic $U_k$',
        'kinetic along w',
        r'kinetic in p, $\frac{1}{2}\langle p,p\rangle$',
    ]
    # kinetic along w + in p = kinetic (orthogonal split, eq. 7 with qdot = alpha w + p).
    np.testing.assert_allclose(
        fig2.axes[0].lines[1].get_ydata() + fig2.axes[0].lines[2].get_ydata(),
        kin[:, 1],
        rtol=1e-10,
    )
    # Every title says how the run was made: beta, the mode, the loop, the model.
    for fig in (fig1, fig2, fig3):
        assert fig.axes[0].get_title().split('\n')[1] == run.configuration()
    assert run.configuration() == (
        'ours, β = 1.5, energy mode · 1000 Hz lockstep · planar_2link, 2 joints')
    # control.png: beta and beta_0 as recorded, and the torques robot_sim applied.
    e = run.energy()
    beta, beta0 = fig3.axes[0].lines[:2]
    np.testing.assert_array_equal(beta.get_ydata(), e['beta'])
    np.testing.assert_array_equal(beta0.get_ydata(), e['beta0'])
    _, _, _, effort, _ = run.joint_states()
    for i, line in enumerate(fig3.axes[1].lines):
        np.testing.assert_array_equal(line.get_ydata(), effort[:, i])


def test_metrics_of_a_short_fig6_run(fig6_recording):
    path, m = fig6_recording
    assert m['samples'] == 501 and m['recording_complete']
    # Zero-order hold at 1 kHz breaks power continuity at first order in the period; the drift
    # accrues during the convergence transient, where tau is large: 8.5e-4 over these 0.5 s,
    # 1.07e-3 over the full 10 s before the push. 2e-3 bounds it; a continuous-time law would give
    # ~1e-9.
    assert m['kinetic_drift'] < 2e-3
    assert m['beta0_max'] <= 1.2119 and m['fraction_beta_above_beta0'] == 1.0
    assert m['max_abs_power_a'] < 1e-13
    assert m['final_angle_towards'] == '0'


def test_plot_run_cli(fig6_recording, tmp_path, capsys):
    path, _ = fig6_recording
    assert plot_run_main([str(path), '--out', str(tmp_path)]) == 0
    assert (tmp_path / 'tip_path.png').stat().st_size > 10_000
    assert plot_run_main([str(tmp_path / 'nope.mcap')]) == 2
    assert 'recording not found' in capsys.readouterr().err


def test_a_recording_whose_types_are_not_ros_types_gets_one_line_naming_the_topic(
        fig6_recording, tmp_path, capsys):
    """
    A valid file whose JointState schema says `int32 x`: one line naming the topic, exit 2.

    It was decoded with the file's own schema: AttributeError 'no attribute header', and with
    --html "Unknown format code 'g'". The other messages are copied as they were.
    """
    from mcap.writer import Writer
    from passive_compensation_ros.recording.mcap import Recording

    src = Recording(str(fig6_recording[0]))
    path = tmp_path / 'lying.mcap'
    with open(path, 'wb') as f:
        w = Writer(f)
        w.start(profile='ros2')
        schema_ids, channel_ids = {}, {}
        for cid, ch in src.channels.items():
            sc = src.schemas[ch.schema_id]
            data = b'int32 x\n' if sc.name == 'sensor_msgs/msg/JointState' else sc.data
            if (sc.name, data) not in schema_ids:
                schema_ids[(sc.name, data)] = w.register_schema(sc.name, sc.encoding, data)
            channel_ids[cid] = w.register_channel(ch.topic, ch.message_encoding,
                                                  schema_ids[(sc.name, data)], ch.metadata)
        for m in src.messages:
            w.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time)
        w.finish()
    run = runs.load(str(path))
    assert set(run.mismatched) == {'/joint_states'} and '/joint_states' not in run.messages
    assert plot_run_main([str(path), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and '/joint_states' in err[0] and 'int32 x' in err[0], err
    assert 'float64[] position' in err[0]  # what ROS's JointState is
