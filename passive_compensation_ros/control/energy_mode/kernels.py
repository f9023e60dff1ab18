"""
The energy mode's per-sample arithmetic, compiled (numba): the interval, the prediction, lambda.

The interval's check and work (account.py), the Taylor prediction and the correction (plan.py).

plan.py and account.py hold the math and why; this module is the same equations as loops over
floats, in the order the Python floats took them (``pmax``/``pmin`` are Python's max/min). In
Python the lists between the operations cost more than the Pinocchio passes of a sample; compiled,
each of these is one call of ~1 us. Without numba they run as plain Python, with equal results
(test_task_curve runs every kernel uncompiled against the compiled one).
"""

from __future__ import annotations

import math

import numpy as np

from ..kernels import dot
from ...fields.kernels import njit


@njit(cache=True, error_model='numpy')
def pmax(a, b):
    """Return Python's max(a, b): a unless b > a."""
    return b if b > a else a


@njit(cache=True, error_model='numpy')
def pmin(a, b):
    """Return Python's min(a, b): a unless b < a."""
    return b if b < a else a


@njit(cache=True, error_model='numpy')
def interval(q, prev_q, prev_qdot, qdot, dt, tolerance, tau, dq):
    """
    Write dq = q - prev_q; return (the first joint the velocities cannot explain or -1, tau . dq).

    Joint i is unexplained if |dq_i - 1/2 (a + b) dt| > max(|a|, |b|) dt + tolerance, a and b its
    velocities at the interval's ends (the trapezoid's error bound, a wrap or a corrupt state
    beyond it).
    """
    bad = -1
    work = 0.0
    for i in range(q.size):
        x = q[i] - prev_q[i]
        dq[i] = x
        a, b = prev_qdot[i], qdot[i]
        if bad < 0 and abs(x - 0.5 * (a + b) * dt) > pmax(abs(a), abs(b)) * dt + tolerance:
            bad = i
        work += tau[i] * x
    return bad, work


@njit(cache=True, error_model='numpy')
def taylor(q, qdot, qddot, s, q_out, qdot_out):
    """Write the state s seconds on: q + s qdot + 1/2 s^2 qddot, qdot + s qddot."""
    hs = 0.5 * s * s
    for i in range(q.size):
        q_out[i] = q[i] + s * qdot[i] + hs * qddot[i]
        qdot_out[i] = qdot[i] + s * qddot[i]


@njit(cache=True, error_model='numpy')
def advance(q, qdot, qddot, h, dq0, q_out):
    """Write dq0 = h qdot + 1/2 h^2 qddot (the interval's motion under tau) and q + dq0."""
    hh2 = 0.5 * h * h
    for i in range(q.size):
        dq0[i] = h * qdot[i] + hh2 * qddot[i]
        q_out[i] = q[i] + dq0[i]


@njit(cache=True, error_model='numpy')
def correction(h, lam_max, e, K, qq, qdot, tau, g_qdot, dq0, dphi0, limits, tau_out):
    """
    Return (lambda, clipped) and write tau_out = tau + lambda g qdot: see Plan._correction.

    Solves K e + f(lambda) = 0 for the predicted interval error
    f(lambda) ~ c0 + b lambda + a lambda^2, within |lambda| <= lam_max and the torque limits.
    """
    n = tau.size
    for i in range(n):
        tau_out[i] = tau[i]
    if not qq > 0.0:
        return 0.0, e != 0.0
    hh2 = 0.5 * h * h
    a = hh2 * qq
    b = dot(g_qdot, dq0) + hh2 * dot(tau, qdot) + 0.5 * h * dphi0
    c = dot(tau, dq0) + dphi0 + K * e
    if not b > 0.0:
        return 0.0, True
    disc = b * b - 4.0 * a * c
    lam = -2.0 * c / (b + math.sqrt(disc)) if disc >= 0.0 else -c / b
    lo, hi = -lam_max, lam_max
    for i in range(limits.size):
        g_i, t_i = g_qdot[i], tau[i]
        if g_i != 0.0:
            # |tau_i + lambda (g qdot)_i| <= max(limit_i, |tau_i|): never adds to an excess
            bound = pmax(limits[i], abs(t_i))
            l1, l2 = (-bound - t_i) / g_i, (bound - t_i) / g_i
            lo, hi = pmax(lo, pmin(l1, l2)), pmin(hi, pmax(l1, l2))
    clipped = not (lo <= lam <= hi)
    lam = pmin(pmax(lam, lo), hi)
    if lam != 0.0:
        for i in range(n):
            tau_out[i] = tau[i] + lam * g_qdot[i]
    return lam, clipped


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels of this module, outside any sample."""
    x, y = np.ones(2), np.empty(2)
    interval(x, x, x, x, 1e-3, 1e-3, x, y)
    taylor(x, x, x, 1e-3, y, np.empty(2))
    advance(x, x, x, 1e-3, y, np.empty(2))
    for limits in (x, x[:0]):
        correction(1e-3, 1.0, 0.1, 1.0, 1.0, x, x, x, x, 0.0, limits, y)
