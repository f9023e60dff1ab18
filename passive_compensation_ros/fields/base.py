"""
Curve fields w on the configuration manifold (paper Section III) and their covariant derivatives.

Each field gives, at a configuration q:
  w(q)                      the desired direction of motion (only its direction matters)
  dU(q), U(q)               the potential (zero for a pure curve field)
  g nabla_w w               the lowered generalized acceleration of w, needed by tau_n, eq. (11)
  d w / d q                 its coordinate Jacobian, so that nabla_v w = (dw/dq) v + Gamma(v, w)
All of these are exact (closed form or Pinocchio), never finite differences.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.robot import RobotModel


def _finite_vector(name: str, value, n: int | None = None) -> np.ndarray:
    try:
        v = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a list of numbers, got {value!r}') from None
    if n is not None and v.size != n:
        raise ValueError(f'{name} must have {n} entries (one per joint), got {v.size}')
    if not np.all(np.isfinite(v)):
        raise ValueError(f'{name} must be finite, got {v.tolist()}')
    return v


class CurveField:
    """Base class. Subclasses define w, its Jacobian, and (optionally) a potential."""

    has_potential = False
    constant = False  # dw/dq = 0

    def w(self, model: RobotModel, q: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def jacobian(self, model: RobotModel, q: np.ndarray) -> np.ndarray:
        """dw^i/dq^j."""
        raise NotImplementedError

    def evaluate(self, model: RobotModel, q: np.ndarray, M: np.ndarray):
        """Everything the control law needs at q, given M = g(q): (w, g w, dU, g nabla_w w)."""
        raise NotImplementedError

    def U(self, model: RobotModel, q: np.ndarray) -> float:
        return 0.0

    def dU(self, model: RobotModel, q: np.ndarray) -> np.ndarray:
        return np.zeros(model.n)

    def check(self, model: RobotModel) -> None:
        """Raise ValueError if the field does not fit the model."""

    # Generic geometry, used by beta_0 and the tests; the control path uses evaluate().
    def covariant_derivative(self, model: RobotModel, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """nabla_v w = (dw/dq) v + Gamma(v, w) (Section II-A, coordinate form)."""
        w = self.w(model, q)
        M = model.mass_matrix(q)
        return self.jacobian(model, q) @ v + np.linalg.solve(M, model.christoffel(q, v, w))

    def killing_form(
        self,
        model: RobotModel,
        q: np.ndarray,
        M: np.ndarray | None = None,
        w: np.ndarray | None = None,
    ) -> np.ndarray:
        """
        S = sym(g nabla w), so that <nabla_v w, v> = v' S v for every v.

        S = sym(M dw/dq) + 1/2 D_w M, since the symmetric part of Gamma_ijk w^k is 1/2 dg_ij/dq^k
        w^k. ``M``, ``w``: g(q) and w(q) if already computed.
        """
        w = self.w(model, q) if w is None else w
        M = model.mass_matrix(q) if M is None else M
        S = 0.5 * model.mass_matrix_derivative(q, w)
        if not self.constant:
            MJ = self._g_jacobian(model, q, M)
            S += 0.5 * (MJ + MJ.T)
        return S

    def _g_jacobian(self, model: RobotModel, q: np.ndarray, M: np.ndarray) -> np.ndarray:
        """Return g dw/dq (M = g(q)); a field that has it without g^-1 overrides this."""
        return M @ self.jacobian(model, q)


def _positive(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {value!r}') from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
    return v
