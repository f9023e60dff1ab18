"""
Fixed-step integration of the plant M(q) qddot + C(q, qdot) qdot (+ G) = tau, eqs. (8)-(9).

The sim node and the offline runs share this code. The torque is held constant over a step
(zero-order hold, as a drive applies a sampled command).
"""

from __future__ import annotations

import numpy as np

from .model import RobotModel


class RK4Integrator:
    """Classical 4th-order Runge-Kutta on x = (q, qdot), ``substeps`` RK4 steps per step()."""

    def __init__(self, model: RobotModel, dt: float, substeps: int = 1):
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f'integration step must be a finite number > 0, got {dt!r}')
        if int(substeps) < 1:
            raise ValueError(f'substeps must be >= 1, got {substeps!r}')
        self.model = model
        self.dt = float(dt)
        self.substeps = int(substeps)

    def step(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray):
        """Advance (q, qdot) by dt under the constant joint torque tau. Returns new arrays."""
        fd = self.model.forward_dynamics
        h = self.dt / self.substeps
        hh, h6 = 0.5 * h, h / 6.0
        tau = np.asarray(tau, dtype=float)
        q = np.asarray(q, dtype=float).tolist()
        v = np.asarray(qdot, dtype=float).tolist()
        # The stage combinations in Python floats (n multiply-adds each; a numpy call costs ~1 us
        # here), the accelerations from Pinocchio's ABA.
        for _ in range(self.substeps):
            a1 = fd(np.array(q), np.array(v), tau).tolist()
            v2 = [x + hh * a for x, a in zip(v, a1)]
            a2 = fd(np.array([x + hh * y for x, y in zip(q, v)]), np.array(v2), tau).tolist()
            v3 = [x + hh * a for x, a in zip(v, a2)]
            a3 = fd(np.array([x + hh * y for x, y in zip(q, v2)]), np.array(v3), tau).tolist()
            v4 = [x + h * a for x, a in zip(v, a3)]
            a4 = fd(np.array([x + h * y for x, y in zip(q, v3)]), np.array(v4), tau).tolist()
            q = [
                x + h6 * (k1 + k4 + 2.0 * (k2 + k3)) for x, k1, k2, k3, k4 in zip(q, v, v2, v3, v4)
            ]
            v = [
                x + h6 * (k1 + k4 + 2.0 * (k2 + k3))
                for x, k1, k2, k3, k4 in zip(v, a1, a2, a3, a4)
            ]
        return np.array(q), np.array(v)


def simulate(
    model: RobotModel,
    controller,
    q0,
    qdot0,
    duration: float,
    rate_hz: float,
    disturbance=None,
    substeps: int = 1,
    channel=None,
):
    """
    Run the ROS-free sampled closed loop.

    ROS-free sampled closed loop: the controller is evaluated at t_k = k / rate_hz and its torque
    held over [t_k, t_k+1). ``disturbance(t)`` returns the external torque tau_e for the step
    starting at t.

    ``controller``: a PassiveController (``torque(q, qdot)``), a SampledPassiveController
    (``command(t, q, qdot, applied)``, given the actuator torque of the previous step), or None
    (free motion).

    ``channel``: a channel.CommandChannel between the controller and the plant (delays, late and
    held commands), as robot_sim's lockstep applies it; None = each command applied over its own
    interval.

    Returns (t, q, qdot, tau) arrays with one row per sample, tau[k] the actuator torque applied
    over [t_k, t_k+1) (what robot_sim reports as the effort of the state at t_k+1).
    """
    dt = 1.0 / rate_hz
    steps = int(round(duration * rate_hz))
    integ = RK4Integrator(model, dt, substeps)
    n = model.n
    t = np.arange(steps + 1) * dt
    Q = np.empty((steps + 1, n))
    V = np.empty((steps + 1, n))
    T = np.zeros((steps + 1, n))
    q = np.array(q0, dtype=float)
    v = np.array(qdot0, dtype=float)
    Q[0], V[0] = q, v
    sampled = hasattr(controller, 'command')
    for k in range(steps):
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
        applied = tau if disturbance is None else tau + disturbance(t[k])
        q, v = integ.step(q, v, applied)
        Q[k + 1], V[k + 1] = q, v
    return t, Q, V, T
