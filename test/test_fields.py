"""
Curve fields.

Curve fields: w, dU, the Hessian and nabla_w w are exact — checked against finite differences and
against each other (the control path and the generic geometric path are different code).
"""

import math

import numpy as np
from passive_compensation_ros import ConstantField, PotentialField, RobotModel
import pytest

# central differences: truncation ~EPS^2 ~ 1e-12, rounding ~1e-16/EPS ~ 1e-10 -> compare at 1e-7
EPS = 1e-6


def fd(f, q, v, eps=EPS):
    return (f(q + eps * v) - f(q - eps * v)) / (2 * eps)


def nabla_w_w_fd(model, field, q):
    """nabla_w w = (dw/dq) w + Gamma(w, w), with dw/dq by finite differences."""
    w = field.w(model, q)
    dw = fd(lambda x: field.w(model, x), q, w)
    return dw + np.linalg.solve(model.mass_matrix(q), model.coriolis(q, w))


@pytest.fixture
def fig7(arm):
    return PotentialField.task_space_quadratic(arm, target=[0.0, 1.0], mu=1.0)


def test_task_space_quadratic_matches_section_vi(arm, fig7):
    np.testing.assert_allclose(fig7.q_star, [math.pi / 6, 2 * math.pi / 3], atol=1e-12)
    np.testing.assert_allclose(
        fig7.potential.K, [[7 / 6, -1 / math.sqrt(3)], [-1 / math.sqrt(3), 13 / 18]], atol=1e-12
    )
    # Section V condition: Hessian = mu g at the minimum (there the Hessian is a tensor).
    np.testing.assert_allclose(
        fig7.potential.hessian(arm, fig7.q_star), arm.mass_matrix(fig7.q_star), atol=1e-12
    )
    assert fig7.U(arm, fig7.q_star) == pytest.approx(0.0, abs=1e-28)
    np.testing.assert_allclose(fig7.w(arm, fig7.q_star), 0.0, atol=1e-14)


def test_potential_derivatives_against_finite_differences(arm, fig7, rng):
    for q in rng.uniform(-2, 2, size=(30, 2)):
        for v in np.eye(2):
            assert fig7.dU(arm, q) @ v == pytest.approx(
                fd(lambda x: np.array(fig7.U(arm, x)), q, v), abs=1e-7
            )
            np.testing.assert_allclose(
                fig7.potential.hessian(arm, q) @ v, fd(lambda x: fig7.dU(arm, x), q, v), atol=1e-7
            )
        np.testing.assert_allclose(
            fig7.jacobian(arm, q),
            np.column_stack([fd(lambda x: fig7.w(arm, x), q, e) for e in np.eye(2)]),
            atol=1e-6,
        )


@pytest.mark.parametrize('kind', ['constant', 'task', 'task3', 'joint3'])
def test_nabla_w_w_control_path_equals_geometry(kind, rng):
    if kind == 'constant':
        model = RobotModel.two_link()
        field = ConstantField([1.0, -2.0])
    elif kind == 'task':
        model = RobotModel.two_link()
        field = PotentialField.task_space_quadratic(model, [0.0, 1.0], 1.0)
    elif kind == 'task3':  # redundant: m = 2 of n = 3 (the compiled kernel's general case)
        model = RobotModel.planar([1.0, 0.8, 0.5], [1.0, 0.6, 0.3])
        field = PotentialField.task_space_quadratic(model, [0.6, 1.2], 1.5,
                                                    q_guess=[0.3, 0.6, 0.4])
    else:
        model = RobotModel.planar([1.0, 0.8, 0.5], [1.0, 0.6, 0.3])
        field = PotentialField.joint_space_quadratic(model, [0.2, 0.9, -0.4], 2.0)
    for q in rng.uniform(-2, 2, size=(30, model.n)):
        M = model.mass_matrix(q)
        w, gw, dU, g_nww = field.evaluate(model, q, M)
        np.testing.assert_allclose(gw, M @ w, atol=1e-12)
        generic = field.covariant_derivative(model, q, w)  # jacobian + Christoffel path
        scale = 1 + np.abs(g_nww).max()
        np.testing.assert_allclose(g_nww, M @ generic, atol=1e-11 * scale)
        np.testing.assert_allclose(
            np.linalg.solve(M, g_nww), nabla_w_w_fd(model, field, q), atol=1e-6 * scale
        )


@pytest.mark.parametrize('kind', ['constant', 'task'])
def test_killing_form_gives_nabla_v_w_dot_v(kind, arm, fig7, rng):
    field = ConstantField([1.0, -2.0]) if kind == 'constant' else fig7
    for q, v in zip(rng.uniform(-2, 2, size=(30, 2)), rng.normal(size=(30, 2))):
        lhs = v @ field.killing_form(arm, q) @ v
        rhs = field.covariant_derivative(arm, q, v) @ arm.mass_matrix(q) @ v  # <nabla_v w, v>
        assert lhs == pytest.approx(rhs, abs=1e-11 * (1 + abs(rhs)))


def test_field_validation(arm):
    with pytest.raises(ValueError, match='field.w must have a length >='):
        ConstantField([0.0, 0.0])
    with pytest.raises(ValueError, match='finite'):
        ConstantField([1.0, float('nan')])
    with pytest.raises(ValueError, match='2 entries but the model has 3'):
        ConstantField([1.0, 2.0]).check(RobotModel.planar([1, 1, 1], [1, 1, 1]))
    with pytest.raises(ValueError, match="out of the arm's reach"):
        PotentialField.task_space_quadratic(arm, [3.0, 0.0], 1.0)
    with pytest.raises(ValueError, match='mu must be a finite number > 0'):
        PotentialField.task_space_quadratic(arm, [0.0, 1.0], 0.0)
    with pytest.raises(ValueError, match='joint_space_quadratic'):
        PotentialField.task_space_quadratic(arm, [0.0, 1.0, 0.0], 1.0)
    with pytest.raises(ValueError, match='singular'):
        PotentialField.task_space_quadratic(arm, [2.0, 0.0], 1.0)  # arm stretched out


def test_task_space_potential_on_a_redundant_arm_is_mu_g_on_the_task_directions(rng):
    """
    Planar 4-link arm, a tip target (m = 2 < n = 4): K = mu (J g^-1 J')^-1 at q*.

    Then d^2U/dq^2 (q*) = mu g P with P = g^-1 J' K J / mu the dynamically consistent projector
    (finite differences of dU, step 1e-6: error ~1e-9 on O(1) entries); w = g^-1 dU; U and w
    vanish at q* (the self-motion manifold of minima). In the square case K is Section VI's.
    """
    arm = RobotModel.planar([0.5, 0.4, 0.3, 0.2], [1.0, 0.8, 0.6, 0.4])
    mu = 2.0
    f = PotentialField.task_space_quadratic(arm, [0.6, 0.7], mu)
    qs = f.q_star
    assert np.allclose(arm.tip_position(qs)[:2], [0.6, 0.7], atol=1e-12)
    M, J = arm.mass_matrix(qs), arm.tip_jacobian(qs)[:2]
    K = f.potential.K
    np.testing.assert_allclose(K, mu * np.linalg.inv(J @ np.linalg.solve(M, J.T)), rtol=1e-12)
    H = np.array([(f.dU(arm, qs + 1e-6 * e) - f.dU(arm, qs - 1e-6 * e)) / 2e-6
                  for e in np.eye(4)]).T
    P = np.linalg.solve(M, J.T @ K @ J) / mu
    np.testing.assert_allclose(H, mu * M @ P, atol=1e-8)
    np.testing.assert_allclose(P @ P, P, atol=1e-12)  # a projector, rank 2
    assert np.linalg.matrix_rank(P, tol=1e-9) == 2
    assert f.U(arm, qs) < 1e-24 and np.abs(f.w(arm, qs)).max() < 1e-12
    for q in rng.uniform(-2, 2, size=(20, 4)):
        np.testing.assert_allclose(arm.mass_matrix(q) @ f.w(arm, q), f.dU(arm, q), atol=1e-12)
    two = RobotModel.two_link()
    square = PotentialField.task_space_quadratic(two, [0.0, 1.0], mu)
    Ji = np.linalg.inv(two.tip_jacobian(square.q_star)[:2])
    K2 = mu * Ji.T @ two.mass_matrix(square.q_star) @ Ji  # Section VI's K
    np.testing.assert_allclose(square.potential.K, K2, rtol=1e-10)


def test_potential_space_joint_from_parameters():
    from passive_compensation_ros.params import build

    arm = RobotModel.planar([0.5] * 4, [1.0] * 4)
    p = {'field.type': 'potential', 'potential.space': 'joint',
         'potential.q_star': [0.1, 0.2, 0.3, 0.4], 'potential.mu': 3.0, 'field.w': [1.0, -2.0],
         'potential.target': [0.0, 1.0]}
    f = build.field(p, arm)
    np.testing.assert_allclose(f.q_star, [0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(f.potential.K, 3.0 * arm.mass_matrix(f.q_star), rtol=1e-14)
    with pytest.raises(ValueError, match='potential.q_star must have 4'):
        build.field(dict(p, **{'potential.q_star': [0.1]}), arm)
