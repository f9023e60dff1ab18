"""
Arithmetic on short lists of Python floats.

For the few joints of an arm a numpy call costs ~1 us where a Python multiply-add costs ~0.05 us,
so the per-sample scalars of the law and of the energy mode are done here, on lists.
"""

from __future__ import annotations

import math
from operator import mul


def dot(a: list, b: list) -> float:
    """Return sum_i a_i b_i."""
    return sum(map(mul, a, b))


def scaled(x: list, s: float) -> list:
    """Return s x."""
    return [xi * s for xi in x]


def over(x: list, limits: list) -> float:
    """Return max_i |x_i| / limits_i (> 1: x exceeds a limit)."""
    return max(abs(a) / b for a, b in zip(x, limits))


def all_finite(values) -> bool:
    """
    Tell whether no NaN/inf is among the floats.

    The sum is the cheap test; a sum that only overflows is told apart by the exact one.
    """
    return math.isfinite(sum(values)) or all(map(math.isfinite, values))
