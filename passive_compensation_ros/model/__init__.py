"""
The robot model (paper eq. 8-9 on Pinocchio), URDF handling and package resources.

Importing this package gives what the module ``passive_compensation_ros.model`` held before the
subpackages, so that old imports keep working.
"""

from .resources import resolve_urdf
from .robot import RobotModel, TwoLinkParameters

__all__ = ['RobotModel', 'TwoLinkParameters', 'resolve_urdf']
