"""
Reading a sensor_msgs/JointState into the model's joints (ROS-free).

The controller node hands the message's fields to JointStateReader.read and gets the state in the
model's joint order, or the reason it must refuse it: no command is better than one computed from a
state that is not the robot's. The reader knows nothing of time; the node checks the stamps.

A state beyond the model's joint limits (+ the tolerance) is the robot's all the same: an arm
pushed against its stop, or a calibration a little off. It is read, with ``outside`` saying which
joints and by how much; the node then holds the arm passively (gravity compensation only) instead
of going silent at the stop, and the law takes over again once the arm is back inside.
"""

from __future__ import annotations

import math

from typing import NamedTuple

import numpy as np

from ..fields.kernels import njit
from ..floats import all_finite
from ..model.robot import RobotModel

#: A JointState with more names than this is refused at once (no robot has that many joints).
MAX_JOINT_NAMES = 10_000
#: Joint speeds above this [rad/s or m/s] are no robot's: the fastest drives (spindles) turn at
#: ~1e4 rad/s. Finite but absurd velocities used to reach the law: q_dot = 1e100 was answered with
#: a full-torque command, and from 1e155 on its square overflows the kinetic energy.
MAX_SPEED = 1e4


class JointReading(NamedTuple):
    """A state in the model's joint order (a named tuple: made every sample, ~5x a dataclass)."""

    q: np.ndarray
    qdot: np.ndarray | None  # None: the robot reports no velocity (need_velocity False)
    effort: np.ndarray | None  # the torque applied over the interval that ends here, if given
    effort_problem: str | None = None  # why a given effort was dropped (not finite)
    outside: str | None = None  # which joints are beyond the limits (+ tolerance), by how much


class JointStateReader:
    """
    Map JointState fields to a model's joints by name, with the checks a controller needs.

    Names may come in any order and with extra joints; the index map of the last name list is kept,
    since a robot sends the same one every time. ``need_velocity`` False: a state without
    velocities is read (qdot None), for a controller that estimates the velocity itself.
    """

    def __init__(self, model: RobotModel, limit_tolerance: float, need_velocity: bool = True):
        self.model = model
        self.limit_tolerance = limit_tolerance
        self.need_velocity = need_velocity
        self._names, self._idx = None, None  # the last name list and its index array
        self._fast_idx = None  # _idx as read_known takes it (no None)
        self._bounds = None  # (limit_tolerance, widened lower, upper limits) as lists, as arrays
        warm_up()

    def read(self, names, position, velocity, effort=()) -> JointReading | str:
        """Return the state in model order, or why it is refused (a sentence)."""
        n = len(names)
        if n > MAX_JOINT_NAMES:
            # Refused before anything is looked at or kept (a 1e6-name message was ~290 MB cached).
            return f'joint_states has {n} names (more than {MAX_JOINT_NAMES})'
        idx = self._indices(names)
        if isinstance(idx, str):
            return idx
        no_velocity = not self.need_velocity and len(velocity) == 0
        if len(position) != n or (len(velocity) != n and not no_velocity):
            return (
                f'{n} names but {len(position)} positions and {len(velocity)} velocities (the '
                'controller needs both' + ('' if self.need_velocity else ', or no velocities')
                + ')'
            )
        q = _take(position, idx)
        qdot = None if no_velocity else _take(velocity, idx)
        ql, vl = q.tolist(), (None if qdot is None else qdot.tolist())
        if not (all_finite(ql) and (vl is None or all_finite(vl))):
            return f'non-finite state q = {ql}, qdot = {vl}'
        if vl is not None and max(map(abs, vl), default=0.0) > MAX_SPEED:
            fast = np.flatnonzero(np.abs(qdot) > MAX_SPEED)
            joints = ', '.join(f'{self.model.joint_names[i]} = {float(qdot[i])!r}' for i in fast)
            return (
                f'velocity beyond what a robot can reach (|qdot| > {MAX_SPEED:g} rad/s or m/s, '
                f'the fastest drives): {joints}'
            )
        outside = None
        if not self._inside(ql):  # the model's message names the joints and by how much
            outside = self.model.limit_violation(q, self.limit_tolerance)
        if outside is not None:
            outside = (f"beyond the model's joint limits (+ joint_limit_tolerance = "
                       f'{self.limit_tolerance:g}): {outside}')
        applied = _take(effort, idx) if len(effort) == n else None
        if applied is not None and not all_finite(applied.tolist()):
            problem = (
                f'joint_states effort is not finite ({applied.tolist()}): energy account uses '
                'the last command instead'
            )
            return JointReading(q, qdot, None, problem, outside)
        return JointReading(q, qdot, applied, None, outside)

    def read_known(self, names, position, velocity, effort) -> JointReading | None:
        """
        Return read()'s reading of a state with the last names read, in one compiled pass.

        None where read() has something to say (a refusal, a joint beyond its limits, a bad
        effort) or the names are not the last ones read: read() it then. A loop's states all take
        this path (~2 us against ~5 for read() on two joints).
        """
        n = len(names)
        if names != self._names or len(position) != n or len(velocity) != n:
            return None
        idx = self._fast_idx
        _, _, _, lo, hi = self._limits()
        m = idx.size
        q, qdot = np.empty(m), np.empty(m)
        applied = np.empty(m) if len(effort) == n else _NO_EFFORT
        if _read(position, velocity, effort, idx, lo, hi, MAX_SPEED, q, qdot, applied) != 0:
            return None
        return JointReading(q, qdot, applied if applied.size else None)

    def _limits(self):
        """(tolerance, lower, upper as lists, the same as arrays) of the widened joint limits."""
        tol = self.limit_tolerance
        if self._bounds is None or self._bounds[0] != tol:  # lists: ~1 us for 7 joints, not 9
            m = self.model
            lo = (m.lower_limits - tol).tolist() if m.has_position_limits else [-math.inf] * m.n
            hi = (m.upper_limits + tol).tolist() if m.has_position_limits else [math.inf] * m.n
            self._bounds = (tol, lo, hi, np.array(lo), np.array(hi))
        return self._bounds

    def _inside(self, ql) -> bool:
        """Tell whether q (a list) is within the joint limits widened by limit_tolerance."""
        _, lo, hi, _, _ = self._limits()
        return all(a <= x <= b for x, a, b in zip(ql, lo, hi))

    def _indices(self, names):
        """Return the model-order indices of the model's joints in ``names`` (None: as is)."""
        key = tuple(names)
        if key == self._names:
            return self._idx
        missing = [j for j in self.model.joint_names if j not in key]
        if missing:
            return f'joint_states lacks joint(s) {missing} (has {list(key)})'
        if len(set(key)) != len(key):
            return f'joint_states has duplicate names {list(key)}'
        idx = np.array([key.index(j) for j in self.model.joint_names])
        if len(key) == len(idx) and np.all(idx == np.arange(len(idx))):
            idx = None  # the model's order: no reordering
        self._names, self._idx = key, idx
        self._fast_idx = np.arange(len(key)) if idx is None else idx
        return idx


_NO_EFFORT = np.empty(0)


@njit(cache=True, error_model='numpy')
def _read(position, velocity, effort, idx, lo, hi, max_speed, q, qdot, applied):
    """
    Fill q, qdot (and applied) in model order: read()'s path for a state it takes as it is.

    Return 0, or 1 where read() would say something (not finite, too fast, beyond the limits,
    a non-finite effort): the caller leaves the state to read().
    """
    for i in range(idx.size):
        x, v = position[idx[i]], velocity[idx[i]]
        if not (math.isfinite(x) and math.isfinite(v) and abs(v) <= max_speed
                and lo[i] <= x <= hi[i]):
            return 1
        q[i], qdot[i] = x, v
    for i in range(applied.size):
        e = effort[idx[i]]
        if not math.isfinite(e):
            return 1
        applied[i] = e
    return 0


def warm_up() -> None:
    """Compile (or load from numba's cache) _read for the arrays it takes, outside any sample."""
    x, out = np.zeros(2), np.empty(2)
    idx = np.arange(2)
    for arr in (x, np.frombuffer(bytes(20), np.float64, 2, 4)):  # arrays and CDR bytes' views
        _read(arr, arr, arr, idx, x - 1.0, x + 1.0, MAX_SPEED, out, out, out)
        _read(arr, arr, arr[:0], idx, x - 1.0, x + 1.0, MAX_SPEED, out, out, _NO_EFFORT)


def _take(values, idx) -> np.ndarray:
    """Return a JointState array field in model order (idx None: it is already)."""
    return np.array(values, dtype=float) if idx is None else np.asarray(values, dtype=float)[idx]
