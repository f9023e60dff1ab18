"""
The controllers (ROS-free): the paper's law, its energy mode, PVFC, speed, velocity.

Importing this package gives what the module ``passive_compensation_ros.control`` held before
the subpackages (the law of ``control.passive``), so that old imports keep working.
"""

from .passive import (
    ControlTerms,
    Energies,
    Metric,
    PassiveController,
    per_joint_limits,
    Sample,
    tau_a_as_printed,
)

__all__ = [
    'PassiveController',
    'ControlTerms',
    'Energies',
    'Metric',
    'Sample',
    'per_joint_limits',
    'tau_a_as_printed',
]
