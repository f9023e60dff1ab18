"""The energy account: each interval's E_k - D_k added to e if the states explain it."""

from __future__ import annotations

import math

import numpy as np

from . import kernels
from .settings import COMMAND_MEMORY, EFFORT_FACTOR, MIN_PERIOD
from ...floats import all_finite


class Account:
    """The energy account: each interval's E_k - D_k added to e if the states explain it."""

    def _account(self, t: float, q: np.ndarray, qdot: np.ndarray, applied, events, phi: float):
        """Add the interval that ended at t to e if the states explain it (phi: Phi(q) now)."""
        prev = self._prev
        if prev is None:
            return False, None
        dt = t - prev.t
        if not (0.0 < dt <= self.max_gap):
            self._charge_unmeasured(dt, prev)
            return False, None  # a repeated state, or the loop was not running
        tau = prev.tau if applied is None else np.ascontiguousarray(applied, dtype=float)
        tl = tau.tolist()
        if tau.shape != q.shape or not all_finite(tl):
            raise ValueError(f'applied torque must be {q.size} finite numbers, got {tl}')
        dq = np.empty(q.size)
        bad, work = kernels.interval(q, prev.q, prev.qdot, qdot, dt, self.position_tolerance,
                                     tau, dq)
        h = self.h  # before this step is learned: a short step is judged by the period so far
        why = self._implausible(bad, dt, dq, qdot, prev, tl)
        if why is None:
            self._learn_step(t, dt)
            if dt < MIN_PERIOD or (h is not None and dt < 0.5 * h):
                why = (
                    f'stamp step {dt:.3g} s is shorter than half the period '
                    f'({h or MIN_PERIOD:.3g} s)'
                )
        if why is not None:
            self._charge_unmeasured(dt, prev)
            self.stats['skipped'] += 1
            self._skipped_at.append(t)
            events.append(
                (
                    'skipped',
                    f'interval [{prev.t:.6f}, {t:.6f}] s left out of the energy account: {why}',
                )
            )
            return False, why
        self.stats['accounted'] += 1
        # Phi at the end, of the controller that made the command (parameters may change)
        end = phi if prev.controller is self.controller else prev.controller.storage(q)
        dE = work + (end - prev.phi)
        if not math.isfinite(dE):
            # Cannot come from checked states and torques: say so as ours.
            self._trip(
                t,
                f'internal: non-finite interval energy {dE} from checked states; the account is '
                'reset',
                events,
                reset=True,
            )
            return False, None
        j_before = self._last_applied
        j = self._identify(t, tl if applied is not None else None)
        dE -= self._meant_work(j, dq)
        # E_k - D_k, with D_k from the controller that made the command (parameters may change).
        self.energy_error += dE
        self.max_energy_error = max(self.max_energy_error, self.energy_error)
        if applied is not None and j_before is not None and j != j_before and h and dt > 1.5 * h:
            self.uncertainty += self._gap_uncertainty(dt, tau, prev.qdot.tolist(), qdot.tolist(),
                                                      j_before, j)
        return True, None

    def _meant_work(self, j, dq) -> float:
        """
        Return the work of the interval that is meant, not an error (command j applied).

        The speed regulator's (charged to its tank) and the damping's where it took energy out
        (a positive damping work stays in e, to be taken out again).
        """
        meant = 0.0
        tau_s = self._speed_torque(j) if self.speed is not None else None
        if tau_s is not None:
            work = float(tau_s.dot(dq))
            meant += work
            self.speed.account(work)
        tau_d = (_sent_torque(self._damping_sent, self._last_damping, j)
                 if self.damping is not None else None)
        if tau_d is not None and (work := float(tau_d.dot(dq))) < 0.0:
            meant += work
            self.damped -= work
        return meant

    def _speed_torque(self, j):
        """Return tau_s of the command applied (stamp j; None: the last one sent), or None."""
        return _sent_torque(self._speed_sent, self._last_speed, j)

    def _charge_unmeasured(self, dt: float, prev) -> None:
        """Charge the tank the most tau_s could have done over an interval not measured."""
        tau_s = self._speed_torque(None)
        if tau_s is not None and dt > 0.0:
            self.speed.account(abs(float(tau_s.dot(prev.qdot))) * dt)

    def _gap_uncertainty(self, dt, tau, a, b, j_before, j) -> float:
        """
        Return the most energy the account may have missed over a gap of lost states.

        dt spans m > 1 intervals). The effort covers the last interval only; each of the m
        - 1 before it held one of the commands c from the one applied before the gap
        (j_before) to the last one's (j; any later one if the effort matched none), which
        the lost states would have told. Taking tau for them misses (c - tau) . Delta q_i,
        with Delta q_i = h qdot_i (qdot_i interpolated between the endpoint velocities a,
        b) up to |b - a| h per joint (the velocity's change over the gap bounds its
        departure from the interpolation).
        """
        h = self.h
        m = round(dt / h) if h else 1
        cands = [c for tj, c in self._sent if j_before <= tj and (j is None or tj < j)]
        if m <= 1 or not cands:
            return 0.0
        tl = tau.tolist()
        dv = [abs(y - x) for x, y in zip(a, b)]
        total = 0.0
        for i in range(m - 1):
            f = (i + 0.5) / m
            vi = [x + f * (y - x) for x, y in zip(a, b)]
            total += h * max(
                abs(sum((ci - ti) * wi for ci, ti, wi in zip(c, tl, vi)))
                + sum(abs(ci - ti) * di for ci, ti, di in zip(c, tl, dv))
                for c in cands
            )
        return total

    def _implausible(self, bad: int, dt: float, dq, qdot, prev, tl: list) -> str | None:
        """
        Why the interval cannot be what the states say (positions, effort), or None.

        bad: the first joint whose velocities cannot explain its motion (kernels.interval), or -1.
        """
        if bad >= 0:
            x, a, b = float(dq[bad]), float(prev.qdot[bad]), float(qdot[bad])
            return (
                f'joint {bad} moved {x:.6g} but its velocities ({a:.6g}, {b:.6g}) explain '
                f'{0.5 * (a + b) * dt:.6g} over {dt:.3g} s (a wrap, re-homing or a corrupt '
                'state?)'
            )
        biggest = self._peaks.value(self._n_sent - COMMAND_MEMORY + 1)
        if self._n_sent and (peak := max(map(abs, tl))) > EFFORT_FACTOR * biggest + 1e-9:
            return (
                f'the reported effort {tl} (largest {peak:.6g} N m) is more than '
                f'{EFFORT_FACTOR:g} times every recent command (largest {biggest:.6g} N m)'
            )
        return None


def _sent_torque(sent, last, j):
    """Return the part (tau_s, tau_d) of the command applied (stamp j; None: the last), or None."""
    if j is None:
        return last
    if not sent or not sent[0][0] <= j <= sent[-1][0]:  # that command had none
        return None
    return next((x for tj, x in reversed(sent) if tj == j), None)
