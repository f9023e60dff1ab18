"""
Curve fields w on the configuration manifold (paper Section III), one kind per module.

Importing this package gives what the module ``passive_compensation_ros.fields`` held before the
subpackages, so that old imports keep working.
"""

from .base import CurveField
from .constant import ConstantField, MIN_W
from .potential import JointSpaceQuadratic, PotentialField, TaskSpaceQuadratic
from .task_curve import TaskCurveField

__all__ = [
    'CurveField',
    'ConstantField',
    'PotentialField',
    'TaskSpaceQuadratic',
    'JointSpaceQuadratic',
    'TaskCurveField',
    'MIN_W',
]
