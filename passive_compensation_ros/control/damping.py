"""
Damping after the law (ROS-free): reach a target and stay there, passively.

The paper's law keeps U_k + U (eq. 14): on a potential the arm swings through the minimum and back
forever (Fig. 7). A dissipation added after the law leaves <tau_a | qdot> = 0 (eq. 12) as it is,
and its own power is never positive:

  joint:  tau_d = -d g qdot,       <tau_d | qdot> = -d <qdot, qdot> = -2 d U_k
  task:   tau_d = -d J' J qdot,    <tau_d | qdot> = -d |J qdot|^2   (the tip's velocity only)

so in continuous time d(U_k + U)/dt = <tau_d | qdot> <= 0, and U_k + U falls to a minimum of U.
Joint damping stops every motion (a redundant arm's self-motion too); task damping stops the tip
and leaves the null space free. On a curve field it takes the energy the tip laps the curve with:
that is what the speed regulator (speed.*) is for.

Held over a sample interval, tau_d does the work tau_d . (q_k+1 - q_k). The energy mode keeps that
work out of its error e when it is negative (it is meant: what the damping takes is not an error to
give back) and leaves a positive part in e, to be taken out again: the damping never adds energy.
"""

from __future__ import annotations

import math

import numpy as np

SPACES = ('joint', 'task')


class Damping:
    """tau_d = -d g qdot (joint) or -d J' J qdot (task), within the torque limits."""

    def __init__(self, gain: float = 0.0, space: str = 'joint'):
        self.gain, self.space = 0.0, 'joint'
        self.configure(gain=gain, space=space)

    def configure(self, gain=None, space=None) -> None:
        """Set the gain d [1/s] and the space; both are checked before either changes."""
        gain = self.gain if gain is None else gain
        space = self.space if space is None else space
        if isinstance(gain, bool) or not isinstance(gain, (int, float)) or not (
            math.isfinite(gain) and gain >= 0.0
        ):
            raise ValueError(f'damping.gain must be a finite number >= 0 [1/s], got {gain!r}')
        if space not in SPACES:
            raise ValueError(f"damping.space must be 'joint' or 'task', got {space!r}")
        self.gain, self.space = float(gain), space

    @property
    def on(self) -> bool:
        return self.gain > 0.0

    def torque(self, model, q: np.ndarray, qdot: np.ndarray, g_qdot: np.ndarray):
        """Return tau_d at (q, qdot) (``g_qdot`` = g(q) qdot), or None while the gain is 0."""
        if not self.on:
            return None
        if self.space == 'joint':
            return -self.gain * g_qdot
        J = model.tip_jacobian(q)  # linear part, base frame
        return -self.gain * (J.T @ (J @ qdot))

    def __repr__(self):
        return f'Damping(gain={self.gain:g}, space={self.space!r})'


def within_limits(tau: np.ndarray, tau_d: np.ndarray, limits) -> np.ndarray:
    """
    Return s tau_d with the largest s in [0, 1] such that |tau + s tau_d| <= max(limit, |tau|).

    The damping is scaled as a whole (its power stays <= 0), never adds to an excess the command
    already has, and is never clipped per joint.
    """
    if limits is None:
        return tau_d
    s = 1.0
    for t_i, d_i, lim in zip(tau.tolist(), tau_d.tolist(), limits):
        if d_i != 0.0:
            bound = max(lim, abs(t_i))
            s = min(s, (math.copysign(bound, d_i) - t_i) / d_i)
    return tau_d if s >= 1.0 else max(s, 0.0) * tau_d
