"""
The law's arithmetic after the field, compiled (numba): eqs. (11), (12) and the limit (14).

control/passive.py holds the math (its docstring and ``tau_a_as_printed``); this module is the same
equations as loops over floats, in the order the Python floats would take them, so the numbers are
the same to the last bit (test_control checks them against ``tau_a_as_printed`` to 1e-12, and
test_task_curve runs every kernel uncompiled against the compiled one). In Python the ~15 float
operations per joint and the lists between them cost ~10 us a sample; compiled, ~1 us.

``out`` carries the scalars back: OUT_WW <w, w>, OUT_NORM |w|, OUT_QW <qdot, w>, OUT_ALPHA,
OUT_A and OUT_B (tau_n = a g nabla_w w - b g w), OUT_OFF (|w| < w_min), OUT_LIMITED (the torque
limit acted), OUT_FINITE (tau is finite).
"""

from __future__ import annotations

import math

import numpy as np

from ..fields.kernels import njit

OUT_WW, OUT_NORM, OUT_QW, OUT_ALPHA, OUT_A, OUT_B, OUT_OFF, OUT_LIMITED, OUT_FINITE = range(9)
OUT_SIZE = 9


@njit(cache=True, error_model='numpy')
def dot(a, b):
    """Return sum_i a_i b_i, in order."""
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i]
    return s


@njit(cache=True, error_model='numpy')
def _over(x, limits):
    """Return max_i |x_i| / limits_i (> 1: x exceeds a limit)."""
    r = abs(x[0]) / limits[0]
    for i in range(1, x.size):
        ri = abs(x[i]) / limits[i]
        if ri > r:
            r = ri
    return r


@njit(cache=True, error_model='numpy')
def _within(x, limits):
    """Scale x as a whole vector into the limits (none if empty); return whether it was."""
    if not limits.size:
        return False
    r = _over(x, limits)
    if not r > 1.0:
        return False
    s = 1.0 / r
    for i in range(x.size):
        x[i] = x[i] * s
    return True


@njit(cache=True, error_model='numpy')
def law(w, gw, g_nww, qdot, g_qdot, qq, dU, beta, w_min, enabled, limits, tau_a, tau, out):
    """
    Write tau_a (12) and tau = tau_a - dU (14), both within the torque limits, and out.

    dU and limits are empty where there are none. tau_a is scaled as a whole vector first (still
    power continuous); if tau_a - dU still exceeds a limit the whole command is scaled.
    """
    n = w.size
    ww = dot(w, gw)  # <w, w>
    qw = dot(qdot, gw)  # <qdot, w>
    w_norm = math.sqrt(ww) if ww > 0.0 else 0.0
    alpha = qw / ww if ww > 0.0 else 0.0
    off = w_norm < w_min
    a = b = 0.0
    for i in range(n):
        tau_a[i] = 0.0
    if not off:
        a = qw * qw / (ww * ww)  # (11): tau_n = a g nabla_w w - b g w
        b = qw * dot(g_nww, qdot) / (ww * ww)
        if enabled:
            # (12) with <p, p> = <qdot, qdot> - <qdot, w>^2 / <w, w>, g p = g qdot - alpha g w:
            #   tau_a = a g nabla_w w + (beta <p,p> sign<qdot,w> / |w| - b + k_p alpha) g w
            #           - k_p g qdot,   k_p = beta |<qdot, w>| / |w|
            # (<tau_a | qdot> = 0 term by term with this <p, p>)
            pp = qq - qw * alpha
            if 0.0 > pp:
                pp = 0.0
            sign = 1.0 if qw > 0.0 else (-1.0 if qw < 0.0 else 0.0)
            k_p = beta * abs(qw) / w_norm
            c = beta * pp * sign / w_norm - b + k_p * alpha
            for i in range(n):
                tau_a[i] = a * g_nww[i] + c * gw[i] - k_p * g_qdot[i]
    limited = _within(tau_a, limits)
    for i in range(n):
        tau[i] = tau_a[i] - dU[i] if dU.size else tau_a[i]
    limited = _within(tau, limits) or limited
    total = 0.0
    for i in range(n):
        total += tau[i]
    out[OUT_WW], out[OUT_NORM], out[OUT_QW], out[OUT_ALPHA] = ww, w_norm, qw, alpha
    out[OUT_A], out[OUT_B], out[OUT_OFF], out[OUT_LIMITED] = a, b, off, limited
    out[OUT_FINITE] = math.isfinite(total) or np.all(np.isfinite(tau))


@njit(cache=True, error_model='numpy')
def metric(M, qdot, g_qdot):
    """Fill M's lower triangle from its upper one (CRBA's), write g_qdot = M qdot; return qq."""
    n = qdot.size
    for i in range(n):
        for j in range(i):
            M[i, j] = M[j, i]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += M[i, j] * qdot[j]
        g_qdot[i] = s
    return dot(qdot, g_qdot)  # <qdot, qdot>


@njit(cache=True, error_model='numpy')
def pencil_spectral_radius(S, M):
    """Return max |lambda| with det(S - lambda M) = 0 (M = L L'): L^-1 S L^-T's eigenvalues."""
    Li = np.linalg.inv(np.linalg.cholesky(M))
    return np.max(np.abs(np.linalg.eigvalsh(Li @ S @ Li.T)))


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels of this module, outside any sample."""
    x = np.ones(2)
    pencil_spectral_radius(np.eye(3), np.eye(3))
    metric(np.eye(2), x, np.empty(2))
    law(x, x, x, x, x, 1.0, x, 1.0, 1e-6, True, x, np.empty(2), np.empty(2), np.empty(OUT_SIZE))
    law(x, x, x, x, x, 1.0, x[:0], 1.0, 1e-6, False, x[:0], np.empty(2), np.empty(2),
        np.empty(OUT_SIZE))
