"""RobotModel: Pinocchio against closed forms, and the geometric identities the law relies on."""

import math

from conftest import ROOT
import numpy as np
from passive_compensation_ros import RobotModel
from passive_compensation_ros.model.robot import resolve_urdf
import pytest


def closed_form_mass_matrix(q, l1=1.0, l2=1.0, m1=1.0, m2=1.0):
    """Textbook M(q) of the planar two-link arm of uniform rods (q2 relative)."""
    I1, I2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    c1, c2 = l1 / 2, l2 / 2
    c = math.cos(q[1])
    m11 = I1 + I2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * c)
    m12 = I2 + m2 * (c2**2 + l1 * c2 * c)
    m22 = I2 + m2 * c2**2
    return np.array([[m11, m12], [m12, m22]])


def test_mass_matrix_matches_closed_form(rng):
    for l1, l2, m1, m2 in [(1, 1, 1, 1), (0.7, 1.3, 1.5, 0.7)]:
        model = RobotModel.two_link(l1, l2, m1, m2)
        for q in rng.uniform(-4, 4, size=(200, 2)):
            # 1e-12: both are a handful of floating-point operations on O(1) numbers.
            np.testing.assert_allclose(
                model.mass_matrix(q),
                closed_form_mass_matrix(q, l1, l2, m1, m2),
                rtol=0,
                atol=1e-12,
            )


def test_urdf_equals_builtin_arm(rng):
    a = RobotModel.from_urdf(ROOT / 'urdf' / 'two_link.urdf')
    b = RobotModel.two_link()
    assert a.joint_names == ['joint1', 'joint2'] and a.tip_frame == 'tip'
    for q in rng.uniform(-4, 4, size=(50, 2)):
        np.testing.assert_allclose(a.mass_matrix(q), b.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(a.tip_position(q), b.tip_position(q), atol=1e-12)


def test_tip_kinematics_closed_form(arm, rng):
    for q in rng.uniform(-4, 4, size=(50, 2)):
        x = math.cos(q[0]) + math.cos(q[0] + q[1])
        y = math.sin(q[0]) + math.sin(q[0] + q[1])
        np.testing.assert_allclose(arm.tip_position(q), [x, y, 0.0], atol=1e-12)
        J = np.array(
            [
                [-math.sin(q[0]) - math.sin(q[0] + q[1]), -math.sin(q[0] + q[1])],
                [math.cos(q[0]) + math.cos(q[0] + q[1]), math.cos(q[0] + q[1])],
            ]
        )
        np.testing.assert_allclose(arm.tip_jacobian(q)[:2], J, atol=1e-12)


def test_jacobian_derivative_against_finite_difference(arm, rng):
    eps = 1e-6  # central difference: truncation ~eps^2 = 1e-12, rounding ~1e-16/eps = 1e-10
    for q, v in zip(rng.uniform(-3, 3, size=(20, 2)), rng.normal(size=(20, 2))):
        fd = (arm.tip_jacobian(q + eps * v) - arm.tip_jacobian(q - eps * v)) / (2 * eps)
        np.testing.assert_allclose(arm.tip_jacobian_derivative(q, v), fd, atol=1e-8)


def test_coriolis_matrix_identities(rng):
    """C v = Gamma(v, v) (RNEA), and dM/dt - 2C is skew: the identity fields/ relies on."""
    for model in (RobotModel.two_link(), RobotModel.planar([1.0, 0.8, 0.5], [1.0, 0.6, 0.3])):
        n = model.n
        eps = 1e-6
        for q, v in zip(rng.uniform(-3, 3, size=(30, n)), rng.normal(size=(30, n))):
            C = model.coriolis_matrix(q, v)
            np.testing.assert_allclose(C @ v, model.coriolis(q, v), atol=1e-12)
            Mdot_fd = (model.mass_matrix(q + eps * v) - model.mass_matrix(q - eps * v)) / (2 * eps)
            np.testing.assert_allclose(model.mass_matrix_derivative(q, v), Mdot_fd, atol=1e-8)
            N = model.mass_matrix_derivative(q, v) - 2 * C
            np.testing.assert_allclose(N, -N.T, atol=1e-12)


def test_one_coriolis_pass_gives_the_frame_jacobian_rate(arm, rng):
    """C(q, v) and the tip's Jdot from computeCoriolisMatrix alone equal Pinocchio's own passes."""
    for model in (arm, RobotModel.planar([1.0, 0.8, 0.5], [1.0, 0.6, 0.3])):
        n = model.n
        for q, v in zip(rng.uniform(-3, 3, size=(20, n)), rng.normal(size=(20, n))):
            C, Jdot = model.coriolis_matrix_and_frame_rate(q, v, model.tip_frame_id)
            # the same operations as the two passes, in another order: rounding of O(1) entries
            np.testing.assert_allclose(C, model.coriolis_matrix(q, v), atol=1e-12)
            np.testing.assert_allclose(Jdot[:3], model.tip_jacobian_derivative(q, v), atol=1e-12)


def levi_civita_fd(model, q, u, v, eps=1e-6):
    """
    Compute Gamma_ljk u^j v^k from the Christoffel formula by central differences.

    Gamma_ljk u^j v^k from the standard formula 1/2 (dg_lj/dq^k + dg_lk/dq^j - dg_jk/dq^l),
    with dg/dq^k by central differences.
    """
    n = model.n
    dg = np.empty((n, n, n))  # dg[k] = dM/dq^k
    for k in range(n):
        e = np.zeros(n)
        e[k] = eps
        dg[k] = (model.mass_matrix(q + e) - model.mass_matrix(q - e)) / (2 * eps)
    out = np.zeros(n)
    for i in range(n):
        for j in range(n):
            for k in range(n):
                out[i] += 0.5 * (dg[k][i, j] + dg[j][i, k] - dg[i][j, k]) * u[j] * v[k]
    return out


def test_christoffel_symbols_are_levi_civita(rng):
    for model in (RobotModel.two_link(), RobotModel.planar([1.0, 0.8, 0.5], [1.0, 0.6, 0.3])):
        n = model.n
        for q, u, v in zip(
            rng.uniform(-3, 3, size=(20, n)), rng.normal(size=(20, n)), rng.normal(size=(20, n))
        ):
            G = model.christoffel(q, u, v)
            np.testing.assert_allclose(
                G, model.christoffel(q, v, u), atol=1e-13
            )  # symmetric connection
            np.testing.assert_allclose(G, levi_civita_fd(model, q, u, v), atol=1e-8)


def test_metric_compatibility_identity_5(rng):
    """
    Identity (5): the Levi-Civita connection is compatible with the metric.

    (5): L_u <v, w> = <nabla_u v, w> + <v, nabla_u w> for coordinate-constant v, w, for which
    nabla_u v = Gamma(u, v); the left side is v' (D_u M) w. Exact algebra: 1e-12.
    """
    model = RobotModel.planar([1.0, 0.8, 0.5], [1.0, 0.6, 0.3])
    for q, u, v, w in zip(*(rng.normal(size=(30, 3)) for _ in range(4))):
        lhs = v @ model.mass_matrix_derivative(q, u) @ w
        rhs = model.christoffel(q, u, v) @ w + v @ model.christoffel(q, u, w)
        assert abs(lhs - rhs) <= 1e-12 * (1 + abs(lhs))


def test_gravity_switch(rng):
    off = RobotModel.two_link()
    on = RobotModel.two_link(gravity=True)
    q = np.array([0.3, 0.4])
    assert np.all(off.gravity_torque(q) == 0)
    # Gravity along -z, the arm moves in the x-y plane: no gravity torque about z either way.
    np.testing.assert_allclose(on.gravity_torque(q), 0.0, atol=1e-12)
    assert on.gravity_enabled and not off.gravity_enabled


def test_kinetic_energy(arm, rng):
    for q, v in zip(rng.uniform(-3, 3, size=(10, 2)), rng.normal(size=(10, 2))):
        assert arm.kinetic_energy(q, v) == pytest.approx(
            0.5 * v @ closed_form_mass_matrix(q) @ v, abs=1e-12
        )


def test_bad_models(tmp_path):
    with pytest.raises(FileNotFoundError, match='URDF not found'):
        RobotModel.from_urdf(tmp_path / 'missing.urdf')
    bad = tmp_path / 'bad.urdf'
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(ValueError, match='cannot parse URDF'):
        RobotModel.from_urdf(bad)
    with pytest.raises(ValueError, match='length 1 must be a finite number > 0'):
        RobotModel.two_link(l1=-1.0)
    with pytest.raises(ValueError, match='mass 2'):
        RobotModel.two_link(m2=float('nan'))
    with pytest.raises(ValueError, match="tip frame 'nope'"):
        RobotModel.from_urdf(ROOT / 'urdf' / 'two_link.urdf', tip_frame='nope')


def limited_two_link(tmp_path, lower=-2.5, upper=2.5):
    """Return the benchmark arm's URDF with real joint stops (the shipped one has none)."""
    text = (ROOT / 'urdf' / 'two_link.urdf').read_text()
    path = tmp_path / 'two_link_limited.urdf'
    path.write_text(
        text.replace('lower="-10000" upper="10000"', f'lower="{lower}" upper="{upper}"')
    )
    return path


def test_position_limits(tmp_path):
    assert not RobotModel.two_link().has_position_limits
    assert RobotModel.two_link().limit_violation(np.array([1e6, -1e6]), 0.0) is None
    arm = RobotModel.from_urdf(limited_two_link(tmp_path))
    assert arm.has_position_limits
    np.testing.assert_array_equal(arm.lower_limits, [-2.5, -2.5])
    assert arm.limit_violation(np.array([2.5, -2.5]), 0.0) is None  # on the stop: inside
    assert arm.limit_violation(np.array([2.55, 0.0]), 0.1) is None  # within the tolerance
    msg = arm.limit_violation(np.array([0.0, -2.7]), 0.1)
    assert msg == 'joint2 = -2.7 outside [-2.5, 2.5]'


def _example_robot(name: str) -> str:
    uri = f'package://example-robot-data/robots/{name}'
    try:
        return resolve_urdf(uri)
    except FileNotFoundError:
        pytest.skip('example-robot-data is not installed (requirements.txt pins it)')


def test_locked_joints_leave_the_others_and_match_pinocchios_reduced_model(rng):
    """Panda with its fingers locked: 7 joints, M(q) as pin.buildReducedModel gives it (1e-15)."""
    import pinocchio as pin

    path = _example_robot('panda_description/urdf/panda.urdf')
    fingers = ['panda_finger_joint1', 'panda_finger_joint2']
    arm = RobotModel.from_urdf(path, locked_joints=fingers, locked_positions=[0.02, 0.02])
    assert arm.n == 7 and arm.joint_names == [f'panda_joint{i}' for i in range(1, 8)]
    full = pin.buildModelFromUrdf(path)
    q_ref = pin.neutral(full)
    q_ref[7:9] = 0.02
    ref = RobotModel(pin.buildReducedModel(full, [full.getJointId(f) for f in fingers], q_ref))
    for q in rng.uniform(-1, 1, size=(20, 7)):
        assert np.abs(arm.mass_matrix(q) - ref.mass_matrix(q)).max() < 1e-13
    with pytest.raises(ValueError, match=r"locked_joints \['gripper'\] are not in the model"):
        RobotModel.from_urdf(path, locked_joints=['gripper'])
    with pytest.raises(ValueError, match='has 1 entries for 2 locked joints'):
        RobotModel.from_urdf(path, locked_joints=fingers, locked_positions=[0.0])


def test_package_uris_and_robot_description_text_give_the_same_model(rng):
    path = _example_robot('ur_description/urdf/ur5_robot.urdf')
    by_uri = RobotModel.from_urdf('package://example-robot-data/robots/ur_description/urdf/'
                                  'ur5_robot.urdf')
    with open(path) as f:
        by_text = RobotModel.from_urdf_string(f.read())
    assert by_uri.source == path and by_uri.n == by_text.n == 6
    for q in rng.uniform(-2, 2, size=(10, 6)):
        assert np.array_equal(by_uri.mass_matrix(q), by_text.mass_matrix(q))
    with pytest.raises(FileNotFoundError, match="package 'no_such_pkg' looked up"):
        RobotModel.from_urdf('package://no_such_pkg/urdf/x.urdf')
    with pytest.raises(ValueError, match='cannot parse the URDF text'):
        RobotModel.from_urdf_string('<robot name="x"><link name="a"/><joint/></robot>')


def test_urdf_text_of_a_model_rebuilds_the_same_model(rng):
    """
    What robot_sim publishes as robot_description is the model it integrates.

    Built-in arms (generated URDF), a Panda with locked fingers, a UR5 with two joints locked away
    from 0 (their rotation goes into the fixed joint's origin): same joints, M(q) and tip.
    """
    cases = [RobotModel.two_link(), RobotModel.two_link(1.2, 0.8, 2.0, 0.5),
             RobotModel.planar([0.5, 0.4, 0.3], [1.0, 0.7, 0.4])]
    panda = _example_robot('panda_description/urdf/panda.urdf')
    cases.append(RobotModel.from_urdf(panda, locked_joints=['panda_finger_joint1',
                                                            'panda_finger_joint2'],
                                      locked_positions=[0.02, 0.03]))
    ur5 = _example_robot('ur_description/urdf/ur5_robot.urdf')
    cases.append(RobotModel.from_urdf(ur5, locked_joints=['wrist_3_joint', 'elbow_joint'],
                                      locked_positions=[0.7, 1.1]))
    for model in cases:
        again = RobotModel.from_urdf_string(model.urdf())
        assert again.joint_names == model.joint_names
        for q in rng.uniform(-1.5, 1.5, size=(10, model.n)):
            assert np.abs(again.mass_matrix(q) - model.mass_matrix(q)).max() < 1e-12
            assert np.abs(again.tip_position(q) - model.tip_position(q)).max() < 1e-12


def test_a_mimic_joint_is_refused_naming_it_unless_locked():
    """A <mimic> joint became one more free, driven joint (3 DOF for a 2-DOF arm); now refused."""
    text = RobotModel.two_link().urdf()
    link = ('<link name="finger"><inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" '
            'izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    joint = ('<joint name="finger_joint" type="revolute"><parent link="tip"/>'
             '<child link="finger"/><axis xyz="0 0 1"/>'
             '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
             '<mimic joint="joint2" multiplier="1"/></joint>')
    mimicking = text.replace('</robot>', f'{link}{joint}</robot>')
    with pytest.raises(ValueError, match="joint 'finger_joint' mimics 'joint2'"):
        RobotModel.from_urdf_string(mimicking)
    locked = RobotModel.from_urdf_string(mimicking, locked_joints=['finger_joint'])
    assert locked.n == 2
