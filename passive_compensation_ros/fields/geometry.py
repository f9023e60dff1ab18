"""What a view draws for a field, and the tip's distance to it (ROS-free)."""

from __future__ import annotations

import math

import numpy as np

from .task_curve import TaskCurveField
from ..model.robot import RobotModel


def desired_geometry(field, model: RobotModel, count: int = 361):
    """
    Return what a view draws for a field, in the base frame.

    ('curve', points count x 3) for a TaskCurveField, ('target', [x(q*)]) for a potential (the tip
    at the minimum q*, whether the potential is in task or joint space), else ('none', empty).
    """
    if isinstance(field, TaskCurveField):
        return 'curve', field.points(count)
    q_star = getattr(field, 'q_star', None) if getattr(field, 'has_potential', False) else None
    if q_star is not None and len(q_star) == model.n:
        x = np.zeros(3)
        p = model.tip_position(q_star)
        x[: p.size] = p
        return 'target', x[None, :]
    return 'none', np.zeros((0, 3))


class DesiredDistance:
    """
    The tip's distance to what the field draws [m].

    To the curve (TaskCurveField), to the tip at the potential's minimum q* (a PotentialField),
    else NaN (a constant field has no place to be).
    """

    def __init__(self, field, model: RobotModel):
        self.field, self.model = field, model
        kind, points = desired_geometry(field, model, count=2)
        self.kind, self.target = kind, (points[0] if kind == 'target' else None)

    def __call__(self, q) -> float:
        if self.kind == 'none':
            return math.nan
        x = self.model.tip_position(q)
        if self.kind == 'curve':
            return self.field.distance(x)
        return float(np.linalg.norm(x - self.target))
