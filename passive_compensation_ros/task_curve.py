"""
Task-space curve fields under their old module name (kept so that old imports work).

They live in ``passive_compensation_ros.fields.task_curve``; import them from there.
"""

from .fields.geometry import desired_geometry, DesiredDistance
from .fields.task_curve import TaskCurveField

__all__ = ['TaskCurveField', 'DesiredDistance', 'desired_geometry']
