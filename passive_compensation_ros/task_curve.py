"""
Task-space curve fields under their old module name (kept so that old imports work).

They live in ``passive_compensation_ros.fields.task_curve``; import them from there.
"""

from .fields.task_curve import desired_geometry, DesiredDistance, TaskCurveField

__all__ = ['TaskCurveField', 'DesiredDistance', 'desired_geometry']
