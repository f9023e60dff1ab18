"""
The energy mode's per-sample arithmetic, compiled (numba): the interval, the prediction, lambda.

The interval's check and work (account.py), the Taylor prediction, the steering bound and the
correction (plan.py). The steering bound and the correction's motion take g^-1 from the Cholesky
factor of g = M(q), which the metric has already, instead of a Pinocchio ABA for each.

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
def cholesky(M, L):
    """Write the lower Cholesky factor L of the symmetric positive definite M (M = L L')."""
    n = M.shape[0]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]


@njit(cache=True, error_model='numpy')
def solve(L, b, x):
    """Write x = M^-1 b, L the Cholesky factor of M (forward, then back substitution)."""
    n = b.size
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True, error_model='numpy')
def accelerate(M, bias, tau, L, qddot):
    """
    Write L, the Cholesky factor of M, and qddot = M^-1 (tau - bias): eq. (8) solved for qddot.

    bias = C(q, qdot) qdot + G(q), Pinocchio's nonLinearEffects: one RNEA pass and this factor,
    which the steering takes too, instead of an ABA.
    """
    cholesky(M, L)
    for i in range(tau.size):
        qddot[i] = tau[i] - bias[i]
    solve(L, qddot, qddot)  # in place: each entry is read before it is written


@njit(cache=True, error_model='numpy')
def steer(h, D, kinetic, max_speed_change, steering_tolerance, on, M, factored, q, qdot, a,
          tau_ref, tau, tau_a, G, limits, L, V, tau_out, dq0, q_out):
    """
    Return the steering scale s (see Plan._steer_and_correct) and write the command tau_out.

    Also the interval's motion under tau_out: dq0 = h qdot + 1/2 h^2 qddot(tau_out) and q_out =
    q + dq0. ``a`` is qddot(tau_ref) at (q, qdot), for any torque tau_ref: qddot is affine in the
    torque, so qddot(tau_out) = a + M^-1 (tau_out - tau_ref), M^-1 by the Cholesky factor of M (no
    ABA at the command). ``factored``: L is M's factor already (accelerate's). G is the gravity
    compensation in tau (empty: none); L (n x n) and V (2 x n) are scratch.
    """
    n = q.size
    m, d = V[0], V[1]
    if not factored:
        cholesky(M, L)
    s = 1.0
    for i in range(n):
        tau_out[i] = tau[i]
    if on:
        solve(L, tau_a, m)  # m = g^-1 tau_a
        work = 0.5 * h * h * dot(tau_a, m)  # held for h: 1/2 h^2 <tau_a, tau_a>
        if work > max_speed_change * kinetic:
            s = math.sqrt(max_speed_change * kinetic / work)
        if D > 0 and (D + 1) * work > steering_tolerance * kinetic:
            s = pmin(s, math.sqrt(steering_tolerance * kinetic / ((D + 1) * work)))
    if s != 1.0:
        for i in range(n):
            tau_out[i] = tau[i] - (1.0 - s) * tau_a[i]
        if limits.size:  # less tau_a may uncover more of -dU: limit again
            r = 0.0
            for i in range(n):
                r = pmax(r, abs(tau_out[i] - (G[i] if G.size else 0.0)) / limits[i])
            if r > 1.0:
                inv = 1.0 / r
                for i in range(n):
                    g_i = G[i] if G.size else 0.0
                    tau_out[i] = g_i + (tau_out[i] - g_i) * inv
    for i in range(n):
        d[i] = tau_out[i] - tau_ref[i]
    solve(L, d, m)
    hh2 = 0.5 * h * h
    for i in range(n):
        dq0[i] = h * qdot[i] + hh2 * (a[i] + m[i])
        q_out[i] = q[i] + dq0[i]
    return s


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


@njit(cache=True, error_model='numpy')
def predict(M, bias, held, L, qddot, q, qdot, s, q_s, qdot_s):
    """Write accelerate(M, bias, held, L, qddot), then taylor(q, qdot, qddot, s, q_s, qdot_s)."""
    accelerate(M, bias, held, L, qddot)
    taylor(q, qdot, qddot, s, q_s, qdot_s)


@njit(cache=True, error_model='numpy')
def command(h, D, kinetic, max_speed_change, steering_tolerance, on, M, factored, q, qdot, a,
            tau_ref, tau, tau_a, G, limits, L, V, tau_s, dq0, q1, lam_max, e, K, qq, g_qdot,
            tau_out):
    """
    Return (s, lambda, clipped, finite): steer(), then correction() with dphi0 = 0, in one call.

    For a law that stores no energy (Phi = 0: Plan._correction's dPhi is zero); tau_s is the
    steered command, tau_out the corrected one; finite: lambda and every tau_out_i are.
    """
    s = steer(h, D, kinetic, max_speed_change, steering_tolerance, on, M, factored, q, qdot, a,
              tau_ref, tau, tau_a, G, limits, L, V, tau_s, dq0, q1)
    lam, clipped = correction(h, lam_max, e, K, qq, qdot, tau_s, g_qdot, dq0, 0.0, limits,
                              tau_out)
    finite = math.isfinite(lam)
    for i in range(tau_out.size):
        finite = finite and math.isfinite(tau_out[i])
    return s, lam, clipped, finite


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels of this module, outside any sample."""
    x, y = np.ones(2), np.empty(2)
    interval(x, x, x, x, 1e-3, 1e-3, x, y)
    taylor(x, x, x, 1e-3, y, np.empty(2))
    M, L, V = np.eye(2), np.empty((2, 2)), np.empty((2, 2))
    accelerate(M, x, x, L, y)
    predict(M, x, x, L, y, x, x, 1e-3, np.empty(2), np.empty(2))
    for limits in (x, x[:0]):
        for G in (x, x[:0]):
            steer(1e-3, 1, 1.0, 0.05, 0.05, True, M, False, x, x, x, x, x, x, G, limits, L, V, y,
                  np.empty(2), np.empty(2))
    for limits in (x, x[:0]):
        correction(1e-3, 1.0, 0.1, 1.0, 1.0, x, x, x, x, 0.0, limits, y)
        for G in (x, x[:0]):
            command(1e-3, 1, 1.0, 0.05, 0.05, True, M, False, x, x, x, x, x, x, G, limits, L, V,
                    y, np.empty(2), np.empty(2), 1.0, 0.1, 1.0, 1.0, x, np.empty(2))
