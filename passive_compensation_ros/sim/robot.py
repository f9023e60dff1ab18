"""
The simulated robot: M(q) qddot + C(q, qdot) qdot (+ G) = tau + tau_e, eqs. (8)-(9), ROS-free.

RK4Integrator steps the plant with the torque held constant over a step (zero-order hold, as a
drive applies a sampled command). SimulatedRobot is the whole plant a step needs: the state, the
held command, the checks a command must pass, the disturbance pulses with their one time rule
(build.pulse_steps). robot_sim wraps it in topics and clocks; simulate() drives it in a plain
loop. Both step the same object, so "lockstep equals the offline loop" holds by construction.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..fields.kernels import njit
from ..floats import all_finite
from ..model.robot import RobotModel


@njit(cache=True, error_model='numpy')
def _stage(q, v, dq, dv, s, q_out, v_out):
    """Write an RK4 stage's point: q + s dq, v + s dv."""
    for i in range(q.size):
        q_out[i] = q[i] + s * dq[i]
        v_out[i] = v[i] + s * dv[i]


@njit(cache=True, error_model='numpy')
def _combine(q, v, v2, v3, v4, a1, a2, a3, a4, h6, q_out, v_out):
    """Write RK4's step: q + h/6 (v + v4 + 2 (v2 + v3)), v + h/6 (a1 + a4 + 2 (a2 + a3))."""
    for i in range(q.size):
        q_out[i] = q[i] + h6 * (v[i] + v4[i] + 2.0 * (v2[i] + v3[i]))
        v_out[i] = v[i] + h6 * (a1[i] + a4[i] + 2.0 * (a2[i] + a3[i]))


def _owned_floats(x) -> np.ndarray:
    """Return x as a writable contiguous float array (a read-only one would compile anew)."""
    a = np.ascontiguousarray(x, dtype=float)
    return a if a.flags.writeable else a.copy()


def warm_up() -> None:
    """Compile (or load from numba's cache) the RK4 kernels, outside any step."""
    x, y = np.ones(2), np.empty(2)
    _stage(x, x, x, x, 0.5, y, np.empty(2))
    _combine(x, x, x, x, x, x, x, x, x, 0.1, y, np.empty(2))


class RK4Integrator:
    """
    Classical 4th-order Runge-Kutta on x = (q, qdot), ``substeps`` RK4 steps per step().

    ``friction``: a plants.JointFriction, its torque tau_f(qdot) added at every stage (None or
    off: the frictionless arm of eqs. 8-9).
    """

    def __init__(self, model: RobotModel, dt: float, substeps: int = 1, friction=None,
                 stops=None):
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f'integration step must be a finite number > 0, got {dt!r}')
        if int(substeps) < 1:
            raise ValueError(f'substeps must be >= 1, got {substeps!r}')
        self.model = model
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.friction = friction if friction is not None and friction.on else None
        self.stops = stops if stops is not None and stops.on else None  # plants.JointStops
        self._stages = [np.empty(model.n) for _ in range(6)]  # the stage points, scratch
        warm_up()

    def step(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray):
        """Advance (q, qdot) by dt under the constant joint torque tau. Returns new arrays."""
        fd = self.model.forward_dynamics
        if self.friction is not None:
            f, forward = self.friction.torque, fd

            def fd(q, v, tau):  # noqa: F811 - the same signature, friction added
                return forward(q, v, tau + f(v))
        if self.stops is not None and self.stops.near(q, qdot, self.dt):
            return self._step_stopped(q, qdot, tau, fd)
        h = self.dt / self.substeps
        hh, h6 = 0.5 * h, h / 6.0
        tau = np.asarray(tau, dtype=float)
        q, v = _owned_floats(q), _owned_floats(qdot)
        n = q.size
        q2, v2, q3, v3, q4, v4 = self._stages if n == self.model.n else np.empty((6, n))
        # The stage points and the combination compiled (the same operations, in the order the
        # Python floats took them), the accelerations from Pinocchio's ABA.
        for _ in range(self.substeps):
            a1 = fd(q, v, tau)
            _stage(q, v, v, a1, hh, q2, v2)  # q + h/2 v, v + h/2 a1
            a2 = fd(q2, v2, tau)
            _stage(q, v, v2, a2, hh, q3, v3)  # q + h/2 v2, v + h/2 a2
            a3 = fd(q3, v3, tau)
            _stage(q, v, v3, a3, h, q4, v4)  # q + h v3, v + h a3
            a4 = fd(q4, v4, tau)
            q_new, v_new = np.empty(n), np.empty(n)
            _combine(q, v, v2, v3, v4, a1, a2, a3, a4, h6, q_new, v_new)
            q, v = q_new, v_new
        return q, v

    def _step_stopped(self, q, qdot, tau, fd):
        """step() with the joint stops' torque at every stage, and their work (RK4's weights)."""
        stops, h = self.stops, self.dt / self.substeps
        tau = np.asarray(tau, dtype=float)
        q, v = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        start, touched = (q, v), False
        for _ in range(self.substeps):
            s1 = stops.torque(q, v)
            a1 = fd(q, v, tau + s1)
            q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
            s2 = stops.torque(q2, v2)
            a2 = fd(q2, v2, tau + s2)
            q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
            s3 = stops.torque(q3, v3)
            a3 = fd(q3, v3, tau + s3)
            q4, v4 = q + h * v3, v + h * a3
            s4 = stops.torque(q4, v4)
            a4 = fd(q4, v4, tau + s4)
            touched = touched or bool(s1.any() or s2.any() or s3.any() or s4.any())
            q = q + h / 6.0 * (v + 2.0 * (v2 + v3) + v4)
            v = v + h / 6.0 * (a1 + 2.0 * (a2 + a3) + a4)
            stops.deepest = max(stops.deepest, float(np.max(np.maximum(q - stops.hi,
                                                                       stops.lo - q))))
        if touched:  # the stops' work: what the arm's energy did beyond the held torque's work
            stops.work += (self._energy(q, v) - self._energy(*start)
                           - float(tau @ (q - start[0])))
        return q, v

    def _energy(self, q, v) -> float:
        return self.model.kinetic_energy(q, v) + self.model.gravity_potential(q)


class SimulatedRobot:
    """
    A robot arm integrated at a fixed rate: t_k = k / rate_hz.

    ``pulses``: [(k0, k1, torque)] from build.pulse_steps (tau_e on the steps k0 <= k < k1);
    ``disturbance``: tau_e(t) as a function of the step's start time, added to the pulses.
    ``sensor``: a sensors.Sensor for what ``reported()`` gives (None: the true state).
    ``max_command`` / ``max_disturbance``: larger torques are refused (max_disturbance None: as
    max_command). ``integrator``: the plant that steps (q, qdot) (default: RK4Integrator).
    """

    def __init__(
        self,
        model: RobotModel,
        rate_hz: float,
        q0=None,
        qdot0=None,
        *,
        substeps: int = 1,
        max_command: float = math.inf,
        max_disturbance: float | None = None,
        pulses=(),
        disturbance=None,
        sensor=None,
        integrator=None,
    ):
        n = self.n = model.n
        self.model = model
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        # the plant: our RK4 (the reference) unless given (plants.MujocoIntegrator, friction)
        self.integrator = integrator or RK4Integrator(model, self.dt, substeps)
        self.q = np.zeros(n) if q0 is None else np.array(q0, dtype=float)
        self.qdot = np.zeros(n) if qdot0 is None else np.array(qdot0, dtype=float)
        self.max_command = max_command
        self.max_disturbance = max_disturbance or max_command
        for i, (_, _, tau) in enumerate(pulses):
            if np.abs(tau).max() > self.max_disturbance:
                raise ValueError(
                    f'disturbance pulse {i}: torque {tau.tolist()} exceeds max_disturbance = '
                    f'{self.max_disturbance:g} N m'
                )
        self.pulses = list(pulses)
        self.disturbance = disturbance
        self.k = 0  # sample index
        self.applied = np.zeros(n)  # actuator torque over the step that ended at t_k
        self._push = np.zeros(n)  # a disturbance given while running (push) ...
        self.push_until = -1  # ... acts until this sample index (exclusive)
        self.sensor = sensor  # sensors.Sensor: what the robot reports; None = the true state
        self._reported = (-1, None)
        # Work done on the arm so far [J], exact under zero-order hold: tau . (q_k+1 - q_k); the
        # disturbances' always, the commands' where a plant has an environment (robot_sim/contact
        # reports it), not on every loop.
        self.work_actuator = self.work_disturbance = 0.0
        self._account_work = getattr(self.integrator, 'environment', None) is not None

    @property
    def t(self) -> float:
        return self.k * self.dt

    def reported(self) -> tuple:
        """Return (q, qdot or None) as the robot reports them at t_k (measured once per k)."""
        if self.sensor is None or not self.sensor.on:
            return self.q, self.qdot
        k, state = self._reported
        if k != self.k:
            state = self.sensor.measure(self.q, self.qdot)
            self._reported = (self.k, state)
        return state

    def check_command(self, data) -> tuple[np.ndarray | None, str | None]:
        """Return (the command as an array, None) or (None, why it is refused)."""
        if len(data) != self.n:
            return (
                None,
                f'command has {len(data)} entries, expected {self.n} '
                f'({", ".join(self.model.joint_names)})',
            )
        values = data.tolist() if isinstance(data, np.ndarray) else list(data)
        if not all(map(math.isfinite, values)):
            return None, f'command is not finite: {values}'
        if max(map(abs, values)) > self.max_command:
            return None, f'command {values} exceeds max_command = {self.max_command:g} N m'
        return np.array(values), None

    def push(self, data, steps: int) -> str | None:
        """Apply a disturbance torque over the next ``steps`` steps; return why not, or None."""
        if len(data) != self.n or not all(map(math.isfinite, data)):
            return f'disturbance must be {self.n} finite torques, got {list(data)}'
        if max(map(abs, data)) > self.max_disturbance:
            return (
                f'disturbance {list(data)} exceeds max_disturbance = {self.max_disturbance:g} N m'
            )
        self._push = np.array(data, dtype=float)
        self.push_until = self.k + steps
        return None

    def external_torque(self, k: int) -> np.ndarray | None:
        """Return tau_e over the step starting at t_k (pulses, pushes, disturbance(t)), or None."""
        tau_e = None
        for k0, k1, tau in self.pulses:
            if k0 <= k < k1:
                tau_e = tau if tau_e is None else tau_e + tau
        if k < self.push_until:
            tau_e = self._push if tau_e is None else tau_e + self._push
        if self.disturbance is not None:
            d = self.disturbance(k * self.dt)
            tau_e = d if tau_e is None else tau_e + d
        return tau_e

    def step(self, tau: np.ndarray) -> str | None:
        """
        Hold ``tau`` over [t_k, t_k+1) and integrate; return why the state went bad, or None.

        A state that goes non-finite is not taken: the robot stays at t_k (its caller stops).
        """
        tau_e = self.external_torque(self.k)
        q, qdot = self.integrator.step(self.q, self.qdot, tau if tau_e is None else tau + tau_e)
        if not (all_finite(q.tolist()) and all_finite(qdot.tolist())):
            return (
                f'the state went non-finite over the step from t = {self.t:.6f} s (q = '
                f'{self.q.tolist()}, qdot = {self.qdot.tolist()}, tau = {tau.tolist()}, tau_e = '
                f'{None if tau_e is None else tau_e.tolist()})'
            )
        dq = None
        if tau_e is not None:  # a disturbance's work always (it acts on few steps)
            dq = q - self.q
            self.work_disturbance += float(tau_e @ dq)
        if self._account_work:
            self.work_actuator += float(tau @ (q - self.q if dq is None else dq))
        self.q, self.qdot = q, qdot
        self.applied = tau
        self.k += 1
        return None


def simulate(
    model: RobotModel, controller, q0, qdot0, duration: float, rate_hz: float,
    disturbance=None, substeps: int = 1, channel=None, pulses=(), integrator=None,
    deadline: float | None = None,
):
    """
    Run the ROS-free sampled closed loop.

    The controller is evaluated at t_k = k / rate_hz and its torque held over [t_k, t_k+1).
    ``disturbance(t)`` returns the external torque tau_e for the step starting at t.

    ``controller``: a PassiveController (``torque(q, qdot)``), a SampledPassiveController
    (``command(t, q, qdot, applied)``, given the actuator torque of the previous step), or None
    (free motion). ``pulses``: [(k0, k1, torque)] of build.pulse_steps, tau_e on the steps
    k0 <= k < k1 (as robot_sim applies a scenario's pulses). ``channel``: a
    channel.CommandChannel between the controller and the plant (delays, late and held
    commands), as robot_sim's lockstep applies it; None = each command applied over its own
    interval. ``integrator``: the plant (default RK4Integrator; plants.MujocoIntegrator).
    ``deadline``: a time.perf_counter() by which the run must end (TimeoutError after it, checked
    every 1 000 steps; a study's time limit per run).

    Returns (t, q, qdot, tau) arrays with one row per sample, tau[k] the actuator torque applied
    over [t_k, t_k+1) (what robot_sim reports as the effort of the state at t_k+1).
    """
    steps = int(round(duration * rate_hz))
    robot = SimulatedRobot(
        model, rate_hz, q0, qdot0, substeps=substeps, pulses=pulses, disturbance=disturbance,
        integrator=integrator,
    )
    n = model.n
    t = np.arange(steps + 1) * robot.dt
    Q = np.empty((steps + 1, n))
    V = np.empty((steps + 1, n))
    T = np.zeros((steps + 1, n))
    Q[0], V[0] = robot.q, robot.qdot
    sampled = hasattr(controller, 'command')
    for k in range(steps):
        if deadline is not None and k % 1000 == 999 and time.perf_counter() > deadline:
            raise TimeoutError(f'the run passed its time limit at t = {t[k]:.3f} s')
        q, v = robot.q, robot.qdot
        if controller is None:
            tau = np.zeros(n)
        elif sampled:
            tau = controller.command(t[k], q, v, T[k - 1] if k else None).tau
        else:
            tau = controller.torque(q, v)
        if channel is not None:
            channel.offer(k, tau)
            tau = channel.take(k)[0]
        T[k] = tau
        why = robot.step(tau)
        if why is not None:
            raise FloatingPointError(why)
        Q[k + 1], V[k + 1] = robot.q, robot.qdot
    return t, Q, V, T
