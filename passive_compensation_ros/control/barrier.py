"""
The joint-limit barrier (ROS-free): a potential that rises within a margin of each joint limit.

For joint i with limits [l_i, u_i], margin m and stiffness k, the depth into the margin is
delta_i = max(0, l_i + m - q_i) + max(0, q_i - (u_i - m)), and

  U_b(q) = sum_i k delta_i^3 / (6 m),     dU_b/dq_i = -+ k delta_i^2 / (2 m)

C^2 where the margin begins (U_b, its force and its stiffness all start from 0) and of stiffness
k at the limit itself (d^2 U_b / d delta^2 = k delta / m), where it holds H = k m^2 / 6 [J].

It is one more conservative term of U: the controller commands tau = tau_a - dU - dU_b (eq. 14),
so <tau | qdot> = -d(U + U_b)/dt and U_k + U + U_b is kept as U_k + U is (less what damping
takes). Hence the barrier's guarantee, passive and independent of the field: a state with
U_b > E can never be reached from a start whose U_k + U + U_b - min U is E. With H above the
energy the arm has to spend, no joint reaches its limit.
Beyond a limit the cubic goes on rising; the node's hold (effort_controller) then commands the
barrier's push back alone, never one further in.

A barrier the motors cannot deliver is not conservative: where k m / 2 (its force at a limit)
would exceed TORQUE_SHARE of a joint's torque limit, that joint's k is lowered to fit, and its
height with it (``stiffnesses``, ``heights``). Joints without limits (infinite in the URDF,
continuous joints) have no barrier.
"""

from __future__ import annotations

import math

import numpy as np

#: The largest margin [rad or m]: a barrier wider than this is a different potential.
MAX_MARGIN = 1.0
#: The share of a joint's torque limit the barrier's force at the limit may take (the rest is the
#: field's and gravity's): k_i = min(k, 2 TORQUE_SHARE limit_i / m).
TORQUE_SHARE = 0.5


class JointBarrier:
    """U_b of the module docstring on the model's limited joints."""

    def __init__(self, model, margin: float, stiffness: float, torque_limits=None):
        margin, stiffness = _positive('limits.margin', margin), _positive(
            'limits.stiffness', stiffness)
        if margin > MAX_MARGIN:
            raise ValueError(f'limits.margin must be <= {MAX_MARGIN:g} rad, got {margin:g}')
        lo, hi = model.lower_limits.tolist(), model.upper_limits.tolist()
        joints = [i for i in range(model.n) if math.isfinite(lo[i]) or math.isfinite(hi[i])]
        if not joints:
            raise ValueError(
                'limits.margin: the model has no joint position limits, so no barrier can be '
                'raised (set limits.margin to 0)')
        for i in joints:
            if hi[i] - lo[i] <= 2.0 * margin:
                raise ValueError(
                    f'limits.margin {margin:g} must be less than half the range of '
                    f'{model.joint_names[i]} ([{lo[i]:.6g}, {hi[i]:.6g}]): the two margins '
                    'would overlap')
        self.margin, self.stiffness, self.n = margin, stiffness, model.n
        caps = torque_limits if torque_limits is not None else [math.inf] * model.n
        self.stiffnesses = [min(stiffness, 2.0 * TORQUE_SHARE * c / margin) if i in joints
                            else 0.0 for i, c in enumerate(caps)]
        # where each margin begins (inf: that side has no limit)
        self.begin_low = [lo[i] + margin if i in joints else -math.inf for i in range(model.n)]
        self.begin_high = [hi[i] - margin if i in joints else math.inf for i in range(model.n)]
        self.names = list(model.joint_names)
        self._c = [k / (6.0 * margin) for k in self.stiffnesses]  # U_b = c_i delta_i^3

    @property
    def heights(self) -> list:
        """Return H_i = U_b at joint i's limits, k_i m^2 / 6 [J] (0: no limit)."""
        return [k * self.margin * self.margin / 6.0 for k in self.stiffnesses]

    @property
    def height(self) -> float:
        """Return the lowest H_i of a limited joint [J]."""
        return min(h for h in self.heights if h > 0.0)

    def depths(self, q: list) -> list | None:
        """Return delta_i (> 0 into the upper margin, < 0 into the lower) or None: all outside."""
        d = None
        for i, (x, a, b) in enumerate(zip(q, self.begin_low, self.begin_high)):
            if x < a or x > b:
                if d is None:
                    d = [0.0] * self.n
                d[i] = x - b if x > b else x - a
        return d

    def value(self, q) -> float:
        """Return U_b(q) [J]."""
        d = self.depths(q.tolist() if isinstance(q, np.ndarray) else list(q))
        if d is None:
            return 0.0
        return sum(c * abs(x) ** 3 for c, x in zip(self._c, d))

    def gradient(self, q) -> np.ndarray | None:
        """Return dU_b(q), or None where every joint is outside its margins (dU_b = 0)."""
        d = self.depths(q.tolist() if isinstance(q, np.ndarray) else list(q))
        if d is None:
            return None
        return np.array([3.0 * c * x * abs(x) for c, x in zip(self._c, d)])

    def describe(self) -> str:
        lowered = [f'{n} {k:.3g}' for n, k in zip(self.names, self.stiffnesses)
                   if 0.0 < k < self.stiffness]
        fit = f' (lowered to fit the torque limits: {", ".join(lowered)})' if lowered else ''
        return (f'joint-limit barrier: margin {self.margin:g} rad, stiffness {self.stiffness:g} '
                f'N m/rad{fit}, {self.height:.4g} J at the lowest limit')

    def __repr__(self):
        return f'JointBarrier(margin={self.margin:g}, stiffness={self.stiffness:g})'


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
        math.isfinite(value) and value > 0.0
    ):
        raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
    return float(value)
