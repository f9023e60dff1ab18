"""
passive_compensation_ros.

Duindam, Stramigioli & Scherpen's passive curve-tracking controller (IEEE T-RA 2004) for ROS 2.
This package root is ROS-free: it imports numpy and Pinocchio only.
"""

from .control import ControlTerms, Energies, PassiveController, Sample
from .fields import ConstantField, CurveField, PotentialField
from .integration import RK4Integrator, simulate
from .model import RobotModel
from .sampled import SampledPassiveController, SampledTerms
from .task_curve import TaskCurveField

__all__ = [
    'RobotModel',
    'ConstantField',
    'CurveField',
    'PotentialField',
    'TaskCurveField',
    'PassiveController',
    'ControlTerms',
    'Sample',
    'Energies',
    'RK4Integrator',
    'simulate',
    'SampledPassiveController',
    'SampledTerms',
]
__version__ = '0.1.0'
