"""The energy account: each interval's E_k - D_k added to e if the states explain it."""

from __future__ import annotations

import numpy as np

from . import ledger
from .settings import EFFORT_FACTOR, MIN_PERIOD


class Account:
    """The energy account: each interval's E_k - D_k added to e if the states explain it."""

    def _account(self, t: float, q: np.ndarray, qdot: np.ndarray, applied, events, phi: float):
        """
        Add the interval that ended at t to e if the states explain it (phi: Phi(q) now).

        Left out: a joint whose velocities cannot explain its motion, a reported effort larger
        than EFFORT_FACTOR times every recent command, a step shorter than half the period (h as
        it was before this step). The bookkeeping is the ledger's (ledger.account).
        """
        prev = self._prev
        if prev is None:
            return False, None
        dt = t - prev.t
        if not (0.0 < dt <= self.max_gap):
            self._charge_unmeasured(dt, prev)
            return False, None  # a repeated state, or the loop was not running
        tau = prev.tau if applied is None else np.ascontiguousarray(applied, dtype=float)
        if tau.shape != q.shape:
            raise ValueError(f'applied torque must be {q.size} finite numbers, got {tau.tolist()}')
        # Phi at the end, of the controller that made the command (parameters may change)
        end = phi if prev.controller is self.controller else prev.controller.storage(q)
        led, dq = self._ledger, np.empty(q.size)
        while (found := ledger.account(
            led.F, led.N, led.sent_t, led.sent_tau, led.sent_peak, led.steps, led.ages,
            led.ident, led.wk, led.wv, t, dt, q, prev.q, prev.qdot, qdot, tau,
            applied is not None, float(self.position_tolerance), self._period_given,
            float(end - prev.phi), dq,
        )) == ledger.NEEDS_ROOM:
            led.grow()
        if found == ledger.NONFINITE_EFFORT:
            raise ValueError(f'applied torque must be {q.size} finite numbers, got {tau.tolist()}')
        if found == ledger.NONFINITE_ENERGY:
            # Cannot come from checked states and torques: say so as ours.
            self._trip(
                t,
                f'internal: non-finite interval energy {led.F[ledger.ENERGY]} from checked '
                'states; the account is reset',
                events,
                reset=True,
            )
            return False, None
        if found != ledger.ACCOUNTED_OK:
            return False, self._leave_out(found, t, dt, dq, qdot, prev, tau, events)
        F = led.F
        dE = float(F[ledger.ENERGY]) - self._meant_work(dq)
        # E_k - D_k, with D_k from the controller that made the command (parameters may change).
        self.energy_error += dE
        self.max_energy_error = max(self.max_energy_error, self.energy_error)
        if applied is not None:
            N, h = led.N, F[ledger.H_BEFORE]
            if N[ledger.HAD_BEFORE] and h > 0.0 and dt > 1.5 * h:
                j, j_before = self._applied_stamp(), float(F[ledger.J_BEFORE])
                if j != j_before:
                    self.uncertainty += self._gap_uncertainty(dt, tau, prev.qdot.tolist(),
                                                              qdot.tolist(), j_before, j)
        return True, None

    def _applied_stamp(self):
        """Return the stamp of the command the ledger identified as applied (None: none)."""
        led = self._ledger
        return float(led.F[ledger.J]) if led.N[ledger.HAS_J] else None

    def _meant_work(self, dq) -> float:
        """
        Return the work of the interval that is meant, not an error (the command applied's).

        The speed regulator's (charged to its tank) and the damping's where it took energy out
        (a positive damping work stays in e, to be taken out again). None of it where neither was
        in a command sent.
        """
        if not (self._speed_sent or self._damping_sent or self._last_speed is not None
                or self._last_damping is not None):
            return 0.0
        j, meant = self._applied_stamp(), 0.0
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
        cands = [c for tj, c in self._ledger.sent() if j_before <= tj and (j is None or tj < j)]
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

    def _leave_out(self, found: int, t: float, dt: float, dq, qdot, prev, tau, events) -> str:
        """Leave the interval out of e (ledger.account's finding); return why, in words."""
        why = self._left_out(found, dt, dq, qdot, prev, tau)
        self._charge_unmeasured(dt, prev)
        self._n_skipped += 1
        self._skipped_at.append(t)
        span = f'[{prev.t:.6f}, {t:.6f}] s'
        events.append(('skipped', f'interval {span} left out of the energy account: {why}'))
        return why

    def _left_out(self, found: int, dt: float, dq, qdot, prev, tau) -> str:
        """Why the ledger left the interval out (ledger.account's finding), in words."""
        F = self._ledger.F
        if found == ledger.UNEXPLAINED:
            bad = int(self._ledger.N[ledger.BAD])
            x, a, b = float(dq[bad]), float(prev.qdot[bad]), float(qdot[bad])
            return (
                f'joint {bad} moved {x:.6g} but its velocities ({a:.6g}, {b:.6g}) explain '
                f'{0.5 * (a + b) * dt:.6g} over {dt:.3g} s (a wrap, re-homing or a corrupt '
                'state?)'
            )
        if found == ledger.EFFORT_TOO_LARGE:
            return (
                f'the reported effort {tau.tolist()} (largest {F[ledger.PEAK]:.6g} N m) is more '
                f'than {EFFORT_FACTOR:g} times every recent command (largest '
                f'{F[ledger.BIGGEST]:.6g} N m)'
            )
        h = F[ledger.H_BEFORE]
        return (
            f'stamp step {dt:.3g} s is shorter than half the period '
            f'({h if h > 0.0 else MIN_PERIOD:.3g} s)'
        )


def _sent_torque(sent, last, j):
    """Return the part (tau_s, tau_d) of the command applied (stamp j; None: the last), or None."""
    if j is None:
        return last
    if not sent or not sent[0][0] <= j <= sent[-1][0]:  # that command had none
        return None
    return next((x for tj, x in reversed(sent) if tj == j), None)
