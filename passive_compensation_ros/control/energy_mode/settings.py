"""The energy mode's settings: defaults (from the schema) and the limits it works within."""

from __future__ import annotations

from ...params import schema as parameter_schema


def _schema_defaults() -> dict:
    """Return the settings' defaults: passive_controller's ``energy_correction.*`` (schema)."""
    prefix = 'energy_correction.'
    d = {k[len(prefix):]: v for k, v in parameter_schema.defaults('passive_controller').items()
         if k.startswith(prefix)}
    d['correct'] = d.pop('enabled')
    d['period'] = d['period'] or None  # 0: learned from the stamps
    return d


#: The settings and their defaults, read from the schema (params/passive_controller.yaml).
DEFAULTS = _schema_defaults()


#: Default bound on |lambda| h: the correction changes the speed by at most 5 % per sample.
DEFAULT_MAX_SPEED_CHANGE = DEFAULTS['max_speed_change']


#: Robot loops run below 1 MHz: a stamp step shorter than this is not a sample period.
MIN_PERIOD = 1e-6


#: Positions may move this much [rad or m] beyond what the velocities explain: one count of a
#: coarse (2^16 per turn) encoder. A larger jump (a wrap, re-homing, a corrupt state) is not
#: accounted.
POSITION_TOLERANCE = DEFAULTS['position_tolerance']


#: An applied torque larger than this many times every recent command was not commanded.
EFFORT_FACTOR = 2.0


#: Commands remembered to identify which one the robot applied (64 samples: 64 ms at 1 kHz).
COMMAND_MEMORY = 64


#: Intervals over which the period (median) and the first-application age (median) are learned.
LEARNING_WINDOW = 31


#: How long [s] the shortest stamp step is remembered when the period is learned.
PERIOD_MEMORY = 10.0


#: Left-out intervals within a second that make the account untrustworthy (a single bad state
#: costs two: the step to it and the step back).
MAX_SKIPPED_PER_SECOND = 5


#: The supervisor trips on a large |e| only if it grew over the last 2 D + 3 samples (the plan
#: takes out ~63 % of it in D + 1): a large e being corrected is no fault. The longest window kept:
GROWTH_WINDOW = 64


def check_max_speed_change(value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f'energy_correction.max_speed_change must be a number, got {value!r}'
        ) from None
    if not (0.0 < v <= 1.0):
        raise ValueError(f'energy_correction.max_speed_change must be in (0, 1], got {value!r}')
    return v
