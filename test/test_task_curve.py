"""TaskCurveField: curves drawn in task space, lifted to the joints (J w = v, exact nabla_w w)."""

import math

import numpy as np
from passive_compensation_ros import ControlTerms, PassiveController, RobotModel, TaskCurveField
from passive_compensation_ros.model.robot import resolve_urdf
import pytest

Q_REST = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])


def panda():
    try:
        path = resolve_urdf('package://example-robot-data/robots/panda_description/urdf/'
                            'panda.urdf')
    except FileNotFoundError:
        pytest.skip('example-robot-data is not installed (requirements.txt pins it)')
    return RobotModel.from_urdf(path, locked_joints=['panda_finger_joint1', 'panda_finger_joint2'],
                                gravity=True)


def cases():
    """(name, model, field, random configurations) for both shapes on both arms."""
    two = RobotModel.two_link()
    arm7 = panda()
    rng = np.random.default_rng(11)
    q2 = np.column_stack([rng.uniform(-math.pi, math.pi, 1000), rng.uniform(0.2, 2.9, 1000)])
    q7 = Q_REST + rng.uniform(-0.6, 0.6, (1000, 7))
    return [
        ('two-link circle', two, TaskCurveField.circle(two, [0.0, 1.2], 0.4, gain=3.0), q2),
        ('two-link ellipse', two, TaskCurveField.ellipse(two, [0.2, 1.0], [0.5, 0.3],
                                                         major=[1.0, 1.0, 0.0], gain=2.0,
                                                         sense=-1), q2),
        ('Panda circle', arm7, TaskCurveField.circle(arm7, [0.45, 0.0, 0.45], 0.1, gain=5.0,
                                                     posture_gain=1.0, q_rest=Q_REST), q7),
        ('Panda ellipse', arm7, TaskCurveField.ellipse(arm7, [0.45, 0.0, 0.45], [0.12, 0.06],
                                                       major=[1.0, 1.0, 0.0],
                                                       normal=[0.0, 0.3, 1.0], gain=5.0,
                                                       posture_gain=1.0, q_rest=Q_REST), q7),
        ('two-link closed path', two, _path(two, PEANUT_2D, True, 2, gain=3.0), q2),
        ('two-link open path', two, _path(two, OPEN_2D, False, 2, gain=3.0), q2),
        ('Panda 3-D path', arm7, _path(arm7, PEANUT_3D, True, 3, gain=5.0, posture_gain=1.0,
                                       q_rest=Q_REST), q7),
    ]


def _peanut(n, centre, r, z=None):
    th = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    rho = r * (1.0 + 0.25 * np.cos(2 * th))  # concave at its waist: not a circle, not convex
    pts = [centre[0] + rho * np.cos(th), centre[1] + rho * np.sin(th)]
    if z is not None:
        pts.append(z + 0.03 * np.sin(3 * th))  # and out of plane
    return np.column_stack(pts).ravel().tolist()


PEANUT_2D = _peanut(10, (0.0, 1.2), 0.4)
PEANUT_3D = _peanut(12, (0.45, 0.0), 0.1, z=0.45)
OPEN_2D = [-0.5, 1.0, -0.2, 1.3, 0.2, 1.1, 0.5, 1.4]


def _path(model, points, closed, dimension, **kw):
    return TaskCurveField(model, 'path', [0.0, 0.0], points=points, closed=closed,
                          dimension=dimension, **kw)


def test_the_lift_reproduces_the_task_direction_exactly():
    """J w = v to 1e-10 relative at 1000 random states, both shapes and arms, posture on."""
    for name, model, field, qs in cases():
        worst = 0.0
        for q in qs:
            x, J = model.tip_kinematics(q)
            v = field.task_direction(x)
            Jw = J[: field.m] @ field.w(model, q)
            worst = max(worst, np.abs(Jw - v).max() / max(np.abs(v).max(), 1e-300))
        assert worst < 1e-10, (name, worst)


def test_nabla_w_w_is_exact():
    """
    The control path's g nabla_w w equals (dw/dq) w + Gamma(w, w) from differences of w.

    Fourth-order central differences, step 1e-4: their own error is ~5e-11 relative here
    (truncation falls as h^4, rounding grows as 1/h); 1e-8 leaves room for the worst-conditioned
    of 30 random states per case. dw/dq from jacobian()
    (the exact column-by-column form) agrees too.
    """
    for name, model, field, qs in cases():
        for q in qs[:30]:
            M = model.mass_matrix(q)
            w, gw, dU, g_nww = field.evaluate(model, q, M)
            assert dU is None and np.allclose(gw, M @ w, rtol=1e-13, atol=1e-13)
            h = 1e-4
            D = np.column_stack([
                (-field.w(model, q + 2 * h * e) + 8 * field.w(model, q + h * e)
                 - 8 * field.w(model, q - h * e) + field.w(model, q - 2 * h * e)) / (12 * h)
                for e in np.eye(model.n)])
            ref = M @ (D @ w) + model.coriolis(q, w)
            scale = max(np.abs(ref).max(), 1.0)
            assert np.abs(g_nww - ref).max() < 1e-8 * scale, name
            assert np.abs(field.jacobian(model, q) - D).max() < 1e-8 * max(np.abs(D).max(), 1.0)


def test_the_killing_form_is_g_times_the_jacobian():
    """
    TaskCurveField.killing_form keeps g D_(e_j) w as it is; CurveField's takes g (g^-1 of it).

    The same S = sym(g dw/dq) + 1/2 D_w g (beta_0's, eq. 13) to rounding: g^-1 then g again
    costs ~cond(g) ulps, ~1e3 on the Panda, so 1e-11 of S's largest entry.
    """
    from passive_compensation_ros.fields.base import CurveField

    for name, model, field, qs in cases():
        for q in qs[:20]:
            S, ref = field.killing_form(model, q), CurveField.killing_form(field, model, q)
            np.testing.assert_allclose(S, ref, rtol=0, atol=1e-11 * np.abs(ref).max(),
                                       err_msg=name)
            np.testing.assert_array_equal(S, S.T)


def test_the_task_jacobian_is_the_derivative_of_the_task_direction(rng):
    """
    dv/dx, as the control path applies it to J delta, equals central differences of v.

    v is a polynomial of degree <= 3 in x and 1/rho: step 1e-5 m gives truncation ~1e-10 and
    rounding ~1e-11 relative, so 1e-7 is far from both and far below a wrong term (>= 1e-2). A
    path's v is smooth where the closest point is unique and away from the evolute (the centres
    of curvature, where ds*/dx grows without bound): within 1 cm of the path (the 3-D path's
    radius of curvature is 2.6 cm at its tightest).
    """
    for name, model, field, _ in cases():
        centre = field.center[: field.m]
        near = field.points(400)[:, : field.m]
        for _ in range(20):
            x = (centre + rng.uniform(-0.3, 0.3, field.m) if field.shape != 'path' else
                 near[rng.integers(400)] + rng.uniform(-0.01, 0.01, field.m))
            h = 1e-6 if field.shape == 'path' else 1e-5
            v = field.task_direction
            D = np.column_stack([(v(x + h * e) - v(x - h * e)) / (2 * h) for e in np.eye(field.m)])
            np.testing.assert_allclose(field.task_jacobian(x), D, rtol=1e-7,
                                       atol=1e-7 * np.abs(D).max(), err_msg=name)


def test_the_steering_does_no_work_on_a_task_curve(rng):
    """Remark 2: <tau_a | qdot> = 0 at random states of every case, to rounding."""
    for name, model, field, qs in cases():
        ctrl = PassiveController(model, field, 10.0)
        for q in qs[:50]:
            qdot = rng.normal(scale=0.5, size=model.n)
            t: ControlTerms = ctrl.evaluate(q, qdot)
            assert abs(t.tau_a @ qdot) <= 1e-12 * max(np.abs(t.tau_a).max(), 1.0) * np.abs(
                qdot).max() * model.n, name


def test_the_guiding_field_of_a_circle():
    """
    On the circle v is the unit tangent (sense sigma); off it, it also points back at the curve.

    x outside by e: v = sigma t - k e u (u outward); above the plane by s: - k s n; v = 0 on the
    axis (undefined there: footnote 1's switch-off takes over through w = 0).
    """
    two = RobotModel.two_link()
    f = TaskCurveField.circle(two, [0.0, 1.2], 0.4, gain=3.0)
    for a in np.linspace(0, 2 * math.pi, 13):
        u = np.array([math.cos(a), math.sin(a)])
        t = np.array([-u[1], u[0]])
        np.testing.assert_allclose(f.task_direction([0.0, 1.2] + 0.4 * u), t, atol=1e-15)
        np.testing.assert_allclose(f.task_direction([0.0, 1.2] + 0.5 * u), t - 3.0 * 0.1 * u,
                                   atol=1e-15)
        assert f.distance([0.0, 1.2] + 0.5 * u) == pytest.approx(0.1)
    assert np.all(f.task_direction([0.0, 1.2]) == 0)
    back = TaskCurveField.circle(two, [0.0, 1.2], 0.4, sense=-1)
    np.testing.assert_allclose(back.task_direction([0.4, 1.2]), [0.0, -1.0], atol=1e-15)
    arm7 = panda()
    f3 = TaskCurveField.circle(arm7, [0.45, 0.0, 0.45], 0.1, gain=5.0)
    np.testing.assert_allclose(f3.task_direction([0.55, 0.0, 0.47]), [0.0, 1.0, -5.0 * 0.02],
                               atol=1e-15)


def test_posture_term_stays_in_the_null_space():
    """N z does not move the tip: J w equals v with and without the posture term."""
    arm7 = panda()
    plain = TaskCurveField.circle(arm7, [0.45, 0.0, 0.45], 0.1, gain=5.0)
    posed = TaskCurveField.circle(arm7, [0.45, 0.0, 0.45], 0.1, gain=5.0, posture_gain=5.0,
                                  q_rest=Q_REST)
    q = Q_REST + 0.4
    J = arm7.tip_jacobian(q)
    dw = posed.w(arm7, q) - plain.w(arm7, q)
    assert np.abs(dw).max() > 0.1 and np.abs(J @ dw).max() < 1e-12


@pytest.mark.parametrize('kwargs, text', [
    ({'shape': 'square', 'radius': 1.0}, 'curve.shape'),
    ({'shape': 'circle', 'radius': 0.0}, 'curve.radius'),
    ({'shape': 'circle', 'radius': 1.0, 'sense': 0}, 'curve.sense'),
    ({'shape': 'ellipse', 'axes': [1.0]}, 'curve.axes'),
    ({'shape': 'circle', 'radius': 1.0, 'gain': -1.0}, 'curve.gain'),
])
def test_bad_curves_are_refused_with_the_parameter(kwargs, text):
    kwargs = dict(kwargs)
    shape = kwargs.pop('shape')
    with pytest.raises(ValueError, match=text):
        TaskCurveField(RobotModel.two_link(), shape, [0.0, 1.2], **kwargs)
    with pytest.raises(ValueError, match='curve.center'):
        TaskCurveField(RobotModel.two_link(), 'circle', [0.0, 1.0, 2.0, 3.0], radius=1.0)


@pytest.mark.parametrize('kwargs, reason', [
    ({'center': [50.0, 50.0], 'radius': 0.4}, 'out of reach'),
    ({'center': [0.0, 1.7], 'radius': 0.31}, 'out of reach'),  # 2.01 m of a 2 m arm
    ({'center': [0.0, 1.2], 'radius': 1e-9}, 'curve.radius must be >= 0.001 m'),
    ({'center': [0.0, 1.2], 'radius': 0.4, 'normal': [0.0, 0.0, 0.0]},
     'curve.normal must be a nonzero vector'),
])
def test_a_curve_no_arm_can_follow_is_refused_as_a_target_out_of_reach_is(kwargs, reason):
    """Out of reach, a point-sized circle, a zero normal: each was accepted, also live."""
    arm = RobotModel.two_link()
    with pytest.raises(ValueError, match=reason):
        TaskCurveField.circle(arm, **kwargs)
    TaskCurveField.circle(arm, [0.0, 1.2], 0.4)  # the scenario's own circle is fine


def test_a_curve_in_space_on_a_planar_arm_is_refused():
    """Its Jacobian's z row is 0: Lambda would be NaN everywhere and tau_a silently off."""
    planar = RobotModel.planar([0.5] * 4, [1.0] * 4)
    with pytest.raises(ValueError, match="3-D curve needs 'tip' to move in 3 directions"):
        TaskCurveField.circle(planar, [0.0, 1.0, 0.0], 0.3)
    TaskCurveField.circle(planar, [0.0, 1.0], 0.3)  # the same circle in the plane is fine


_PLAIN_PYTHON = """
import test_task_curve as t
out = {}
for name, model, field, qs in t.cases():
    out[name] = [np.concatenate(field.evaluate(model, q, model.mass_matrix(q))[::3]).tolist()
                 for q in qs[:20]]
"""


def test_the_compiled_kernels_are_their_plain_python_source():
    """fields/kernels.py run by Python (NUMBA_DISABLE_JIT: what a machine without numba runs)."""
    from uncompiled import run_uncompiled

    compiled = cases()  # skips here, not in the subprocess, without the Panda's URDF
    plain = run_uncompiled(_PLAIN_PYTHON)
    for name, model, field, qs in compiled:
        for q, ref in zip(qs[:20], plain[name]):
            w, _, _, g_nww = field.evaluate(model, q, model.mass_matrix(q))
            got = np.concatenate([w, g_nww])
            # the same operations in the same order, compiled or not: equal to rounding
            assert np.abs(got - ref).max() <= 1e-12 * max(1.0, np.abs(got).max()), name
