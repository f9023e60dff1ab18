"""A constant field w (paper Fig. 6): straight lines in joint space, no potential."""

from __future__ import annotations

import numpy as np

from .base import _finite_vector, CurveField
from ..model.robot import RobotModel

#: The shortest constant field [rad/s]: at the default w_min (1e-6) a shorter one is switched off.
MIN_W = 1e-6


class ConstantField(CurveField):
    """w(q) = w for all q (paper Section VI, Fig. 6: w = [1, -2] gives straight tip lines)."""

    constant = True

    def __init__(self, w):
        self._w = _finite_vector('field.w', w)
        if not np.linalg.norm(self._w) >= MIN_W:
            raise ValueError(
                f'field.w must have a length >= {MIN_W:g} (the curves are its integral curves; '
                f'the law switches off where |w| < w_min, footnote 1), got {self._w.tolist()}'
            )

    @property
    def vector(self) -> np.ndarray:
        return self._w.copy()

    def check(self, model: RobotModel) -> None:
        if self._w.size != model.n:
            raise ValueError(
                f'field.w has {self._w.size} entries but the model has {model.n} joints'
            )

    def w(self, model, q):
        return self._w

    def jacobian(self, model, q):
        return np.zeros((model.n, model.n))

    def evaluate(self, model, q, M):
        # dw/dq = 0, so g nabla_w w = g Gamma(w, w) = RNEA(q, w, 0) without gravity.
        w = self._w
        return w, M @ w, None, model.coriolis(q, w)

    def __repr__(self):
        return f'ConstantField({self._w.tolist()})'
