"""
passive_compensation_ros.

Duindam, Stramigioli & Scherpen's passive curve-tracking controller (IEEE T-RA 2004) for ROS 2.
This package root is ROS-free: it imports numpy and Pinocchio only.
"""

from .control.energy_mode import SampledPassiveController, SampledTerms
from .control.passive import ControlTerms, Energies, PassiveController, Sample
from .fields.base import CurveField
from .fields.constant import ConstantField
from .fields.potential import PotentialField
from .fields.task_curve import TaskCurveField
from .model.robot import RobotModel
from .sim.robot import RK4Integrator, simulate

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
