"""Continuous-time reference: the controller evaluated inside an adaptive high-accuracy integrator.

This is what the paper's continuous-time theory predicts (no sampling, no zero-order hold). The
plant and the controller may use different models (Remark 2 / Fig. 8). Disturbance pulses are
integrated segment by segment, so the integrator never steps across a discontinuity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .model import RobotModel


@dataclass
class Pulse:
    """External torque tau_e on the joints for t in [start, start + duration)."""

    start: float
    duration: float
    torque: np.ndarray

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


@dataclass
class Trajectory:
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    segments: list = field(default_factory=list)   # (t0, t1) of each smooth segment


def simulate_continuous(plant: RobotModel, controller, q0, qdot0, duration: float, *,
                        pulses=(), samples_per_second: float = 1000.0, rtol: float = 1e-10,
                        atol: float = 1e-12, method: str = "DOP853") -> Trajectory:
    """Integrate M qddot + C qdot = tau(q, qdot) + tau_e(t) with DOP853; dense output sampled at
    ``samples_per_second`` (plus every segment edge)."""
    n = plant.n
    edges = {0.0, float(duration)}
    for p in pulses:
        for e in (p.start, p.start + p.duration):
            if 0.0 < e < duration:
                edges.add(float(e))
    edges = sorted(edges)
    state = np.concatenate([np.asarray(q0, float), np.asarray(qdot0, float)])
    ts, xs, segs = [], [], []
    for t0, t1 in zip(edges[:-1], edges[1:]):
        mid = 0.5 * (t0 + t1)
        tau_e = sum((p.torque for p in pulses if p.active(mid)), np.zeros(n))

        def rhs(t, x, tau_e=tau_e):
            q, v = x[:n], x[n:]
            tau = controller.torque(q, v) if controller is not None else np.zeros(n)
            return np.concatenate([v, plant.forward_dynamics(q, v, tau + tau_e)])

        k0 = int(np.ceil(t0 * samples_per_second - 1e-9))
        k1 = int(np.floor(t1 * samples_per_second + 1e-9))
        t_eval = np.unique(np.concatenate([[t0], np.arange(k0, k1 + 1) / samples_per_second, [t1]]))
        t_eval = t_eval[(t_eval >= t0) & (t_eval <= t1)]
        sol = solve_ivp(rhs, (t0, t1), state, method=method, rtol=rtol, atol=atol, t_eval=t_eval)
        if not sol.success:
            raise RuntimeError(f"reference integration failed on [{t0}, {t1}]: {sol.message}")
        ts.append(sol.t)
        xs.append(sol.y.T)
        segs.append((t0, t1))
        state = sol.y[:, -1]
    t = np.concatenate(ts)
    x = np.concatenate(xs)
    return Trajectory(t, x[:, :n], x[:, n:], segs)
