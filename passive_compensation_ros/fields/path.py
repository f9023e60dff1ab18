"""
Your own path (ROS-free): a smooth curve through waypoints, its guiding field (TaskCurveField).

The waypoints p_0 .. p_N-1 (2-D in the base x-y plane, or 3-D) are joined by a cubic spline c(s) in
the chord length s (scipy's CubicSpline): C^2 and periodic for a closed path (p_N = p_0), C^2 with
natural ends for an open one, of length about L. At the task position x, s* is the curve's closest
point, (x - c(s*)) . c'(s*) = 0, and with e = x - c(s*), t = c' / |c'|:

  v(x) = sigma phi(s*) t - k e

as the circle's field is (for a circle it is the same v). phi = 1 on a closed path; on an open one
it falls smoothly (C^1) from 1 to 0 over the last END_FRACTION of the length, and past the ends s*
stays at the end: there v = -k e converges to the end point, where v = 0, so w = 0 and the law's
footnote-1 switch-off applies: the tip comes to the end and the field stops.

dv/dx, needed times one vector a (g nabla_w w, as for the circle), is exact: from the closest-point
condition, ds*/dx a = (c'.a) / (|c'|^2 - e.c''), and

  dv/dx a = sigma (phi' t + phi dt/ds) (ds*/dx a) - k (a - c' (ds*/dx a)),
  dt/ds = (c'' - t (t.c'')) / |c'|,

with ds*/dx = 0 where s* is held at an end. s* is found by a search over the spline sampled
densely, then Newton steps on the condition: a function of x alone, unique wherever x is nearer
to one point of the curve than to any other (the field is undefined on the set of points
equidistant from two, as the circle's is on its axis, and ds*/dx grows without bound towards the
centres of curvature: keep the tip nearer the path than its tightest radius).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

#: An open path's field slows to zero over this fraction of its length before the end.
END_FRACTION = 0.1
#: Spline samples per waypoint interval for the closest-point search (then Newton).
SAMPLES_PER_SEGMENT = 16
NEWTON_STEPS = 4


class PathSpline:
    """A C^2 cubic spline through waypoints (N x 3), closed or open, in its chord length."""

    def __init__(self, points, closed: bool):
        from scipy.interpolate import CubicSpline

        P = np.asarray(points, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < (3 if closed else 2):
            raise ValueError(f'curve.points: a {"closed" if closed else "open"} path needs at '
                             f'least {3 if closed else 2} waypoints, got {P.shape[0]}')
        if not np.all(np.isfinite(P)):
            raise ValueError('curve.points must be finite numbers')
        if closed:
            P = np.vstack([P, P[:1]])
        step = np.linalg.norm(np.diff(P, axis=0), axis=1)
        if np.any(step < 1e-6):
            raise ValueError('curve.points: two consecutive waypoints coincide (closer than 1 um)')
        knots = np.concatenate([[0.0], np.cumsum(step)])
        self.closed, self.length = bool(closed), float(knots[-1])
        self.spline = CubicSpline(knots, P, bc_type='periodic' if closed else 'natural')
        # the pieces' coefficients as Python floats: one evaluation is ~40 flops, and a scipy or
        # numpy call costs ~1-10 us here
        self._knots = self.spline.x.tolist()
        c = self.spline.c  # (4, intervals, 3): a (s - s_i)^3 + b (s - s_i)^2 + c (s - s_i) + d
        self._coef = [[c[:, i, j].tolist() for j in range(3)] for i in range(c.shape[1])]
        n = max(SAMPLES_PER_SEGMENT * (len(P) - 1), 64)
        self._s = np.linspace(0.0, self.length, n + 1)
        self._pts = self.spline(self._s)
        self._pp = np.einsum('ij,ij->i', self._pts, self._pts)  # |p|^2 - 2 p.x: the same argmin
        self._ds = self.length / n

    def points(self, count: int) -> np.ndarray:
        """Return ``count`` points of the path (count x 3)."""
        return self.spline(np.linspace(0.0, self.length, count))

    def jet(self, s: float):
        """Return (c, c', c'') at s, each a list of 3."""
        i = min(max(bisect.bisect_right(self._knots, s) - 1, 0), len(self._coef) - 1)
        h = s - self._knots[i]
        c, c1, c2 = [], [], []
        for a, b, k, d in self._coef[i]:
            c.append(((a * h + b) * h + k) * h + d)
            c1.append((3.0 * a * h + 2.0 * b) * h + k)
            c2.append(6.0 * a * h + 2.0 * b)
        return c, c1, c2

    def _wrap(self, s: float) -> float:
        return s % self.length if self.closed else min(max(s, 0.0), self.length)

    def closest(self, x: np.ndarray) -> float:
        """Return s* of the point of the path nearest to x (3-D)."""
        s = float(self._s[int(np.argmin(self._pp - 2.0 * (self._pts @ x)))])
        x = x.tolist()
        for _ in range(NEWTON_STEPS):
            c, c1, c2 = self.jet(s)
            e = [x[0] - c[0], x[1] - c[1], x[2] - c[2]]
            f = _dot(e, c1)  # the closest-point condition
            df = _dot(e, c2) - _dot(c1, c1)  # its slope in s
            if df >= 0.0:  # not a minimum of the distance here: keep the point
                break
            s_new = self._wrap(s - f / df)
            done = abs(s_new - s) < 1e-13 * max(self.length, 1.0)
            s = s_new
            if done:
                break
        return s

    def held(self, s: float) -> bool:
        """Tell whether s* is held at an open path's end (x beyond it)."""
        return not self.closed and (s <= 0.0 or s >= self.length)

    def phi(self, s: float):
        """Return (phi, dphi/ds): 1 on a closed path, a C^1 ramp to 0 at an open path's end."""
        if self.closed:
            return 1.0, 0.0
        ell = END_FRACTION * self.length
        r = (self.length - s) / ell
        if r >= 1.0:
            return 1.0, 0.0
        r = max(r, 0.0)
        return r * r * (3.0 - 2.0 * r), -6.0 * r * (1.0 - r) / ell  # smoothstep

    def direction(self, x3: np.ndarray, sigma: float, k: float):
        """Return (v as a list, jet) at x3: the module's v and what dv/dx times a vector needs."""
        s = self.closest(x3)
        c, c1, c2 = self.jet(s)
        speed = math.sqrt(_dot(c1, c1))
        t = [y / speed for y in c1]
        e = [a - b for a, b in zip(x3.tolist(), c)]
        phi, dphi = self.phi(s)
        v = [sigma * phi * ti - k * ei for ti, ei in zip(t, e)]
        return v, (s, e, c1, c2, t, speed, phi, dphi)

    def dv_times(self, jet, a: list, sigma: float, k: float) -> list:
        """Return (dv/dx) a for a 3-vector a (module text)."""
        s, e, c1, c2, t, speed, phi, dphi = jet
        if self.held(s):
            return [-k * y for y in a]
        ds = _dot(c1, a) / (_dot(c1, c1) - _dot(e, c2))  # ds*/dx a
        tc2 = _dot(t, c2)
        dt = [(y - ti * tc2) / speed for y, ti in zip(c2, t)]
        return [sigma * (dphi * ti + phi * dti) * ds - k * (ai - ci * ds)
                for ti, dti, ai, ci in zip(t, dt, a, c1)]

    def distance(self, x3: np.ndarray) -> float:
        """Return the distance from x3 to the path [m]."""
        c = self.jet(self.closest(x3))[0]
        return math.dist(x3.tolist(), c)


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
