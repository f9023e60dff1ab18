"""The browser view (analysis.view): MeshCat commands checked against the model kinematics."""

import base64
import re

import numpy as np
from passive_compensation_ros import RobotModel
from passive_compensation_ros.fields.geometry import desired_geometry
from passive_compensation_ros.fields.potential import PotentialField
from passive_compensation_ros.fields.task_curve import TaskCurveField
import pytest

view = pytest.importorskip('passive_compensation_ros.analysis.view', reason='needs meshcat')
umsgpack = pytest.importorskip('umsgpack')

PANDA = 'package://example-robot-data/robots/panda_description/urdf/panda.urdf'
FINGERS = ['panda_finger_joint1', 'panda_finger_joint2']


def panda():
    return RobotModel.from_urdf(PANDA, 'panda_hand_tcp', locked_joints=FINGERS)


def commands(log, kind=None):
    out = [umsgpack.unpackb(c) for c in log.commands]
    return [c for c in out if kind is None or c['type'] == kind]


def transforms(log) -> dict:
    """Return the last set_transform of each path, 4 x 4 (MeshCat sends column-major)."""
    return {c['path']: np.array(c['matrix']).reshape(4, 4).T
            for c in commands(log, 'set_transform')}


def test_the_robot_is_drawn_where_the_controllers_model_puts_it(rng):
    """
    Panda, fingers locked: the view's own Pinocchio model of the URDF text maps q by joint name.

    The hand's mesh and the tip marker must sit where RobotModel (the reduced model the controller
    uses) puts panda_hand and the tip, to rounding (1e-12 m: the same kinematics, two models).
    """
    import pinocchio as pin

    model = panda()
    scene = view.Scene(model, meshes='collision', window=view.CommandLog())
    for _ in range(3):
        q = pin.randomConfiguration(model.model)
        scene.window.commands.clear()
        scene.show(q)
        T = transforms(scene.window)
        np.testing.assert_allclose(T['/meshcat/tip'][:3, 3], model.tip_position(q), atol=1e-12)
        pin.forwardKinematics(model.model, model.data, q)
        hand = pin.updateFramePlacement(model.model, model.data,
                                        model.model.getFrameId('panda_hand'))
        meshes = [p for p in T if p.startswith('/meshcat/robot/visuals/panda_hand')]
        assert meshes
        for p in meshes:  # each hand mesh's frame is the hand link's (collision origins are 0)
            np.testing.assert_allclose(T[p][:3, 3], hand.translation, atol=1e-12)
            np.testing.assert_allclose(T[p][:3, :3], hand.rotation, atol=1e-12)


def test_auto_meshes_keep_a_replay_small_enough_to_mail():
    """Panda's visual .dae files hold 11 MB (over the 8 MB limit): auto takes collision ones."""
    assert view.Scene(panda(), window=view.CommandLog()).meshes == 'collision'
    assert view.Scene(panda(), meshes='visual', window=view.CommandLog()).meshes == 'visual'
    assert view.Scene(RobotModel.two_link(), window=view.CommandLog()).meshes == 'visual'
    with pytest.raises(ValueError, match='meshes'):
        view.Scene(RobotModel.two_link(), meshes='stl', window=view.CommandLog())


def test_the_animation_keyframes_are_the_states_at_the_frame_times():
    """
    A 2 s motion at 1 kHz, replayed at 30 frames/s: frame k shows the first state at or after k/30.

    The tip track's keys are that state's tip (1e-12 m: msgpack carries the doubles as they are),
    and each trail segment turns visible at the frame it starts.
    """
    model = RobotModel.two_link()
    t = np.arange(0.0, 2.0 + 1e-9, 1e-3)
    q = np.stack([0.3 + 0.5 * np.sin(t), 1.0 + 0.4 * np.cos(2 * t)], axis=1)
    scene = view.Scene(model, window=view.CommandLog())
    frames = scene.animate(t, q, fps=30.0)
    assert len(frames) == 61 and frames[-1] == pytest.approx(2.0)
    anim, = commands(scene.window, 'set_animation')
    clips = {a['path']: a['clip'] for a in anim['animations']}
    assert {c['fps'] for c in clips.values()} == {30.0}
    tip = {tr['name']: tr['keys'] for tr in clips['/meshcat/tip']['tracks']}
    assert len(tip['.position']) == 61
    for key in tip['.position'][::10]:
        i = int(np.searchsorted(t, key['time'] / 30.0 - 1e-12))
        np.testing.assert_allclose(key['value'], model.tip_position(q[i]), atol=1e-12)
    trail = sorted(p for p in clips if p.startswith('/meshcat/trail/'))
    assert len(trail) == min(view.TRAIL_SEGMENTS, 60)  # never more segments than frame steps
    starts = [int(k['time']) for p in trail for k in clips[p]['tracks'][0]['keys'] if k['value']]
    assert starts == sorted(starts) and starts[0] == 0 and starts[-1] < 61


def test_the_page_holds_the_viewer_and_every_command_in_order():
    log = view.CommandLog()
    scene = view.Scene(RobotModel.two_link(), window=log)
    scene.show(np.array([0.1, 0.2]))
    html = view.page(log, 'a <run>', 'β = 1.5')
    assert 'MeshCat' in html and 'a &lt;run&gt;' in html and 'β = 1.5' in html
    packed = re.findall(r'^"([A-Za-z0-9+/=]+)"', html, flags=re.M)
    assert [base64.b64decode(p) for p in packed] == log.commands


def test_what_a_field_draws():
    """The curve's points, on it; a potential's target is the tip at q*, in task or joint space."""
    arm = RobotModel.two_link()
    curve = TaskCurveField(arm, 'circle', center=[0.0, 1.2], radius=0.4)
    kind, pts = desired_geometry(curve, arm)
    assert kind == 'curve' and pts.shape == (361, 3)
    assert max(curve.distance(p[:2]) for p in pts) < 1e-12
    joint = PotentialField.joint_space_quadratic(arm, [0.3, 1.1])
    kind, pts = desired_geometry(joint, arm)
    np.testing.assert_allclose(pts[0], arm.tip_position(np.array([0.3, 1.1])), atol=1e-15)
    task = PotentialField.task_space_quadratic(arm, [0.0, 1.0])
    kind, pts = desired_geometry(task, arm)
    assert kind == 'target'
    np.testing.assert_allclose(pts[0], [0.0, 1.0, 0.0], atol=1e-9)  # IK to 1e-9 m (fields/)
