"""
The energy mode under its old module name (kept so that old imports work).

It lives in ``passive_compensation_ros.control.energy_mode``; import it from there.
"""

from .control.energy_mode import SampledPassiveController, SampledTerms

__all__ = ['SampledPassiveController', 'SampledTerms']
