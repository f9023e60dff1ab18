"""
The task curve's arithmetic, compiled (numba): v(x), dv/dx a, and the lift to the joints.

fields/task_curve.py and fields/path.py hold the math and its derivation; this module is the same
equations as loops over floats, so that one call of the field does one Pinocchio pass for J, one
for C and Jdot, and two compiled calls for everything else (in Python each of the ~60 small vector
operations costs ~0.5-1 us; compiled, the whole lift of a 7-joint arm costs ~1 us). Without numba
the same functions run as plain Python: equal results, slower (test_task_curve checks the two).

The curve's constants travel in one float vector P (layout below), a path's spline in four
arrays (empty for a circle or an ellipse). ``jet`` holds what dv/dx times a vector needs at the
point where v was taken; ``flag`` 0 means v = 0 there (the circle's axis: no jet).
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
    COMPILED = True
except ImportError:  # pragma: no cover - numba is a dependency; without it the source runs as is
    COMPILED = False

    def njit(*args, **kwargs):
        """Return the function itself (numba's decorator where numba is missing)."""
        return args[0] if args and callable(args[0]) else (lambda f: f)

CIRCLE, ELLIPSE, PATH = 0, 1, 2
# P: the curve's constants
CENTER, NORMAL, GAIN, SENSE, SHAPE = 0, 3, 6, 7, 8
RADIUS, AXIS_A, AXIS_B, MAJOR, MINOR = 9, 9, 10, 11, 14  # circle: radius; ellipse: A, B, a, b
AXIS_MIN = 17  # the circle: AXIS_FRACTION r, within which v = 0
LENGTH, CLOSED, TOLERANCE, END_LENGTH, NEWTON = 9, 10, 11, 12, 13  # a path
POSTURE = 18  # k_n
SIZE = 19
JET = 16  # a path's: s, e(3), c'(3), c''(3), t(3), |c'|, phi, phi'


def parameters() -> np.ndarray:
    """Return a zero P vector."""
    return np.zeros(SIZE)


@njit(cache=True, error_model='numpy')
def spline_jet(knots, coef, s, out):
    """Write (c, c', c'') at s into out[0:9]; coef[i] = a, b, k, d of each axis (12)."""
    i = np.searchsorted(knots, s, side='right') - 1
    i = min(max(i, 0), coef.shape[0] - 1)
    h = s - knots[i]
    for j in range(3):
        a, b, k, d = coef[i, 4 * j], coef[i, 4 * j + 1], coef[i, 4 * j + 2], coef[i, 4 * j + 3]
        out[j] = ((a * h + b) * h + k) * h + d
        out[3 + j] = (3.0 * a * h + 2.0 * b) * h + k
        out[6 + j] = 6.0 * a * h + 2.0 * b


@njit(cache=True, error_model='numpy')
def _wrap(P, s):
    L = P[LENGTH]
    if P[CLOSED] > 0.0:
        return s % L
    return min(max(s, 0.0), L)


@njit(cache=True, error_model='numpy')
def nearest(P, knots, coef, pp, pts2, ss, x, c):
    """Return s* of the path point nearest x: the sampled search, then Newton (c: its jet)."""
    best, s = np.inf, 0.0
    for i in range(pp.shape[0]):  # argmin |p|^2 - 2 p.x
        d = pp[i] + pts2[i, 0] * x[0] + pts2[i, 1] * x[1] + pts2[i, 2] * x[2]
        if d < best:
            best, s = d, ss[i]
    for _ in range(int(P[NEWTON])):
        spline_jet(knots, coef, s, c)
        e0, e1, e2 = x[0] - c[0], x[1] - c[1], x[2] - c[2]
        f = e0 * c[3] + e1 * c[4] + e2 * c[5]  # the closest-point condition
        df = e0 * c[6] + e1 * c[7] + e2 * c[8] - (c[3] * c[3] + c[4] * c[4] + c[5] * c[5])
        if df >= 0.0 or abs(f) < P[TOLERANCE] * -df:  # no minimum here, or converged: keep s
            return s
        s = _wrap(P, s - f / df)
    spline_jet(knots, coef, s, c)
    return s


@njit(cache=True, error_model='numpy')
def _phi(P, s):
    """Return (phi, dphi/ds): 1 on a closed path, a C^1 smoothstep to 0 at an open one's end."""
    if P[CLOSED] > 0.0:
        return 1.0, 0.0
    ell = P[END_LENGTH]
    r = (P[LENGTH] - s) / ell
    if r >= 1.0:
        return 1.0, 0.0
    r = max(r, 0.0)
    return r * r * (3.0 - 2.0 * r), -6.0 * r * (1.0 - r) / ell


@njit(cache=True, error_model='numpy')
def direction(P, knots, coef, pp, pts2, ss, x, v, jet):
    """Write v(x) (3) and its jet; return 0 where v = 0 (the circle's axis), else 1."""
    n0, n1, n2 = P[NORMAL], P[NORMAL + 1], P[NORMAL + 2]
    k, sigma, shape = P[GAIN], P[SENSE], int(P[SHAPE])
    if shape == PATH:
        c = np.empty(9)
        s = nearest(P, knots, coef, pp, pts2, ss, x, c)
        speed = math.sqrt(c[3] * c[3] + c[4] * c[4] + c[5] * c[5])
        phi, dphi = _phi(P, s)
        jet[0] = s
        for i in range(3):
            t = c[3 + i] / speed
            e = x[i] - c[i]
            v[i] = sigma * phi * t - k * e
            jet[1 + i], jet[4 + i], jet[7 + i], jet[10 + i] = e, c[3 + i], c[6 + i], t
        jet[13], jet[14], jet[15] = speed, phi, dphi
        return 1
    d0, d1, d2 = x[0] - P[CENTER], x[1] - P[CENTER + 1], x[2] - P[CENTER + 2]
    s = n0 * d0 + n1 * d1 + n2 * d2
    if shape == CIRCLE:
        p0, p1, p2 = d0 - s * n0, d1 - s * n1, d2 - s * n2
        rho = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
        if rho < P[AXIS_MIN]:
            v[0] = v[1] = v[2] = 0.0
            return 0
        u0, u1, u2 = p0 / rho, p1 / rho, p2 / rho
        e = rho - P[RADIUS]
        t0, t1, t2 = n1 * u2 - n2 * u1, n2 * u0 - n0 * u2, n0 * u1 - n1 * u0
        v[0] = sigma * t0 - k * (e * u0 + s * n0)
        v[1] = sigma * t1 - k * (e * u1 + s * n1)
        v[2] = sigma * t2 - k * (e * u2 + s * n2)
        jet[0], jet[1], jet[2], jet[3], jet[4] = u0, u1, u2, rho, e
        return 1
    A, B = P[AXIS_A], P[AXIS_B]
    a0, a1, a2 = P[MAJOR], P[MAJOR + 1], P[MAJOR + 2]
    b0, b1, b2 = P[MINOR], P[MINOR + 1], P[MINOR + 2]
    xi = a0 * d0 + a1 * d1 + a2 * d2
    eta = b0 * d0 + b1 * d1 + b2 * d2
    phi = (xi / A) ** 2 + (eta / B) ** 2 - 1.0
    g0 = 2.0 * (xi / A ** 2 * a0 + eta / B ** 2 * b0)
    g1 = 2.0 * (xi / A ** 2 * a1 + eta / B ** 2 * b1)
    g2 = 2.0 * (xi / A ** 2 * a2 + eta / B ** 2 * b2)
    v[0] = sigma * (n1 * g2 - n2 * g1) - k * phi * g0 - k * s * n0
    v[1] = sigma * (n2 * g0 - n0 * g2) - k * phi * g1 - k * s * n1
    v[2] = sigma * (n0 * g1 - n1 * g0) - k * phi * g2 - k * s * n2
    jet[0], jet[1], jet[2], jet[3] = g0, g1, g2, phi
    return 1


@njit(cache=True, error_model='numpy')
def dv_times(P, jet, flag, a, out):
    """
    Write (dv/dx) a (3) for a task vector a (2 or 3 entries).

    Circle, with du/dx = (P_n - u u') / rho and dt/dx = [n]x du/dx:
      dv/dx a = sigma n x (du a) - k [u (u.a) + (rho - r) du a + n (n.a)].
    Ellipse, with H = d^2 phi/dx^2 = 2 (a a' / A^2 + b b' / B^2) (a, b its axes here):
      dv/dx a = sigma n x (H a) - k [grad (grad.a) + phi H a + n (n.a)].
    Path: fields/path.py's module text (ds*/dx a from the closest-point condition).
    """
    x0, x1 = a[0], a[1]
    x2 = a[2] if a.shape[0] > 2 else 0.0
    if flag == 0:  # on the circle's axis, where v = 0 around it
        out[0] = out[1] = out[2] = 0.0
        return
    n0, n1, n2 = P[NORMAL], P[NORMAL + 1], P[NORMAL + 2]
    k, sigma, shape = P[GAIN], P[SENSE], int(P[SHAPE])
    if shape == PATH:
        s = jet[0]
        if P[CLOSED] == 0.0 and (s <= 0.0 or s >= P[LENGTH]):  # s* held at an end
            out[0], out[1], out[2] = -k * x0, -k * x1, -k * x2
            return
        e0, e1, e2 = jet[1], jet[2], jet[3]
        c0, c1, c2 = jet[4], jet[5], jet[6]
        h0, h1, h2 = jet[7], jet[8], jet[9]  # c''
        t0, t1, t2 = jet[10], jet[11], jet[12]
        speed, phi, dphi = jet[13], jet[14], jet[15]
        slope = c0 * c0 + c1 * c1 + c2 * c2 - (e0 * h0 + e1 * h1 + e2 * h2)
        ds = (c0 * x0 + c1 * x1 + c2 * x2) / slope  # ds*/dx a
        tc2 = t0 * h0 + t1 * h1 + t2 * h2
        out[0] = sigma * (dphi * t0 + phi * (h0 - t0 * tc2) / speed) * ds - k * (x0 - c0 * ds)
        out[1] = sigma * (dphi * t1 + phi * (h1 - t1 * tc2) / speed) * ds - k * (x1 - c1 * ds)
        out[2] = sigma * (dphi * t2 + phi * (h2 - t2 * tc2) / speed) * ds - k * (x2 - c2 * ds)
        return
    nx = n0 * x0 + n1 * x1 + n2 * x2
    if shape == CIRCLE:
        u0, u1, u2, rho, e = jet[0], jet[1], jet[2], jet[3], jet[4]
        ux = u0 * x0 + u1 * x1 + u2 * x2
        d0 = (x0 - n0 * nx - u0 * ux) / rho  # (du/dx) x
        d1 = (x1 - n1 * nx - u1 * ux) / rho
        d2 = (x2 - n2 * nx - u2 * ux) / rho
        out[0] = sigma * (n1 * d2 - n2 * d1) - k * (u0 * ux + e * d0 + n0 * nx)
        out[1] = sigma * (n2 * d0 - n0 * d2) - k * (u1 * ux + e * d1 + n1 * nx)
        out[2] = sigma * (n0 * d1 - n1 * d0) - k * (u2 * ux + e * d2 + n2 * nx)
        return
    g0, g1, g2, phi = jet[0], jet[1], jet[2], jet[3]
    A2, B2 = P[AXIS_A] ** 2, P[AXIS_B] ** 2
    a0, a1, a2_ = P[MAJOR], P[MAJOR + 1], P[MAJOR + 2]
    b0, b1, b2 = P[MINOR], P[MINOR + 1], P[MINOR + 2]
    ax = (a0 * x0 + a1 * x1 + a2_ * x2) / A2
    bx = (b0 * x0 + b1 * x1 + b2 * x2) / B2
    H0, H1, H2 = 2.0 * (a0 * ax + b0 * bx), 2.0 * (a1 * ax + b1 * bx), 2.0 * (a2_ * ax + b2 * bx)
    gx = g0 * x0 + g1 * x1 + g2 * x2
    out[0] = sigma * (n1 * H2 - n2 * H1) - k * (g0 * gx + phi * H0 + n0 * nx)
    out[1] = sigma * (n2 * H0 - n0 * H2) - k * (g1 * gx + phi * H1 + n1 * nx)
    out[2] = sigma * (n0 * H1 - n1 * H0) - k * (g2 * gx + phi * H2 + n2 * nx)


@njit(cache=True, error_model='numpy')
def _operational(J, Minv, Y, Lam):
    """Write Y = g^-1 J' (Minv's upper triangle read) and Lambda = (J Y)^-1 by its adjugate."""
    m, n = J.shape[0], J.shape[1]
    for i in range(n):
        for a in range(m):
            acc = 0.0
            for j in range(n):
                acc += (Minv[i, j] if i <= j else Minv[j, i]) * J[a, j]
            Y[i, a] = acc
    A = np.zeros((3, 3))
    for a in range(m):
        for b in range(m):
            acc = 0.0
            for i in range(n):
                acc += J[a, i] * Y[i, b]
            A[a, b] = acc
    if m == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        r = 1.0 / det if det != 0.0 else math.nan
        Lam[0, 0], Lam[0, 1] = A[1, 1] * r, -A[0, 1] * r
        Lam[1, 0], Lam[1, 1] = -A[1, 0] * r, A[0, 0] * r
    else:
        for a in range(3):  # the adjugate: cofactors of the transpose
            a1, a2 = (a + 1) % 3, (a + 2) % 3
            for b in range(3):
                b1, b2 = (b + 1) % 3, (b + 2) % 3
                Lam[a, b] = A[b1, a1] * A[b2, a2] - A[b1, a2] * A[b2, a1]
        det = A[0, 0] * Lam[0, 0] + A[0, 1] * Lam[1, 0] + A[0, 2] * Lam[2, 0]
        r = 1.0 / det if det != 0.0 else math.nan
        for a in range(3):
            for b in range(3):
                Lam[a, b] *= r


@njit(cache=True, error_model='numpy')
def lift(P, knots, coef, pp, pts2, ss, J, Minv, x, q, pg_rest, Y, Lam, nu, u, v, jet):
    """
    Return (w, flag): w = Y Lambda v + N z (task_curve's module text); the scratch for lift_rate.

    Y = g^-1 J' (Minv: g^-1, its upper triangle read), Lambda = (J Y)^-1, z = k_n q_rest - k_n q,
    nu = Lambda (v - J z) (= lambda - mu), u = Y nu, w = u + z. Where J loses rank Lambda, and so
    w, is NaN: the law reads <w, w> = NaN as |w| = 0 and switches tau_a off (footnote 1).
    """
    m, n = J.shape[0], J.shape[1]
    _operational(J, Minv, Y, Lam)
    x3 = np.empty(3)
    x3[0], x3[1], x3[2] = x[0], x[1], (x[2] if m == 3 else 0.0)
    v3 = np.empty(3)
    flag = direction(P, knots, coef, pp, pts2, ss, x3, v3, jet)
    pg = P[POSTURE]
    w = np.empty(n)
    for i in range(n):
        w[i] = pg_rest[i] - pg * q[i] if pg != 0.0 else 0.0  # z
    r3 = np.empty(3)
    for a in range(m):
        v[a] = v3[a]
        acc = v3[a]
        for i in range(n):
            acc -= J[a, i] * w[i]
        r3[a] = acc  # v - J z
    for a in range(m):
        acc = 0.0
        for b in range(m):
            acc += Lam[a, b] * r3[b]
        nu[a] = acc
    for i in range(n):
        acc = 0.0
        for a in range(m):
            acc += Y[i, a] * nu[a]
        u[i] = acc
        w[i] += acc
    return w, flag


@njit(cache=True, error_model='numpy')
def lift_rate(P, jet, flag, J, Y, Lam, nu, u, w, C, Jdot, Jd, g_delta, coriolis):
    """
    Return g D_delta w (task_curve's _g_derivative), plus C(q, delta) w if ``coriolis``.

    R = Jdot' nu - (C + C') u, K = D v - Jdot w - Y' R + k_n J delta (D v = (dv/dx) J delta),
    g D_delta w = R + J' Lambda K - k_n g delta.
    """
    m, n = J.shape[0], J.shape[1]
    pg = P[POSTURE]
    R = np.empty(n)
    for i in range(n):
        acc = 0.0
        for a in range(m):
            acc += Jdot[a, i] * nu[a]
        for j in range(n):
            acc -= (C[i, j] + C[j, i]) * u[j]
        R[i] = acc
    Dv = np.empty(3)
    dv_times(P, jet, flag, Jd, Dv)
    K = np.empty(3)
    for a in range(m):
        acc = Dv[a] + pg * Jd[a]
        for i in range(n):
            acc -= Jdot[a, i] * w[i] + Y[i, a] * R[i]
        K[a] = acc
    LK = np.empty(3)
    for a in range(m):
        acc = 0.0
        for b in range(m):
            acc += Lam[a, b] * K[b]
        LK[a] = acc
    out = np.empty(n)
    for i in range(n):
        acc = R[i] - pg * g_delta[i]
        for a in range(m):
            acc += J[a, i] * LK[a]
        if coriolis:
            for j in range(n):
                acc += C[i, j] * w[j]
        out[i] = acc
    return out
