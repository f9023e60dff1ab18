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

import math

import numpy as np

from . import kernels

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
        # the spline for the compiled kernels (fields/kernels.py): the pieces' coefficients
        # (a, b, k, d of each axis: a (s - s_i)^3 + b (s - s_i)^2 + k (s - s_i) + d) and samples
        # for the closest-point search, argmin |p|^2 - 2 p.x
        c = self.spline.c  # (4, intervals, 3)
        self.knots = np.ascontiguousarray(self.spline.x, dtype=float)
        self.coef = np.ascontiguousarray(c.transpose(1, 2, 0).reshape(c.shape[1], 12))
        n = max(SAMPLES_PER_SEGMENT * (len(P) - 1), 64)
        self.samples = np.linspace(0.0, self.length, n + 1)
        pts = self.spline(self.samples)
        self.pp, self.pts2 = np.einsum('ij,ij->i', pts, pts), np.ascontiguousarray(-2.0 * pts)
        self.P = kernels.parameters()
        self.P[[kernels.SHAPE, kernels.LENGTH, kernels.CLOSED, kernels.TOLERANCE,
                kernels.END_LENGTH, kernels.NEWTON]] = (
            kernels.PATH, self.length, float(self.closed), 1e-13 * max(self.length, 1.0),
            END_FRACTION * self.length, NEWTON_STEPS)

    def arrays(self) -> tuple:
        """Return the spline as the kernels take it: (knots, coef, pp, pts2, samples)."""
        return self.knots, self.coef, self.pp, self.pts2, self.samples

    def points(self, count: int) -> np.ndarray:
        """Return ``count`` points of the path (count x 3)."""
        return self.spline(np.linspace(0.0, self.length, count))

    def jet(self, s: float):
        """Return (c, c', c'') at s, each a list of 3."""
        out = np.empty(9)
        kernels.spline_jet(self.knots, self.coef, float(s), out)
        out = out.tolist()
        return out[:3], out[3:6], out[6:]

    def closest(self, x) -> float:
        """Return s* of the point of the path nearest to x (3-D)."""
        return kernels.nearest(self.P, *self.arrays(),
                               np.asarray(x, dtype=float), np.empty(9))

    def held(self, s: float) -> bool:
        """Tell whether s* is held at an open path's end (x beyond it)."""
        return not self.closed and (s <= 0.0 or s >= self.length)

    def distance(self, x3) -> float:
        """Return the distance from x3 to the path [m]."""
        x3 = np.asarray(x3, dtype=float)
        return math.dist(x3.tolist(), self.jet(self.closest(x3))[0])
