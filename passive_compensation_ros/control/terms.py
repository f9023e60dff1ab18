"""The law's records (ROS-free): what depends on the state, the terms of eqs. 11-15, energies."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class Metric(NamedTuple):
    """What depends on the state alone, computed once per sample: g = M(q), g qdot, <qdot,qdot>."""

    q: np.ndarray
    qdot: np.ndarray
    M: np.ndarray
    g_qdot: np.ndarray
    qq: float


@dataclass(slots=True, kw_only=True)
class Sample:
    """The per-sample state, computed once and passed to the law, energies(), beta0(), angle()."""

    q: np.ndarray
    qdot: np.ndarray
    M: np.ndarray  # g = M(q)
    g_qdot: np.ndarray  # g qdot
    qq: float  # <qdot, qdot>
    w: np.ndarray  # the field w(q)
    gw: np.ndarray  # g w
    ww: float  # <w, w>
    w_norm: float  # |w|
    qw: float  # <qdot, w>


@dataclass(slots=True, kw_only=True)
class ControlTerms(Sample):
    """One evaluation of the control law at a Sample: every term of eqs. (11)-(15)."""

    tau: np.ndarray  # what is commanded: scale * (tau_a - dU) + gravity compensation
    tau_a: np.ndarray  # eq. (12), after the torque limit (still power continuous)
    dU: np.ndarray  # potential force (zeros for a pure curve field)
    alpha: float  # qdot = alpha w + p
    switched_off: bool  # |w| < w_min: tau_a = 0 (footnote 1)
    limited: bool  # the torque limit acted
    # tau_n = a g nabla_w w - b g w, eq. (11): kept as its parts, made only on access
    g_nww: np.ndarray
    a: float
    b: float
    gravity: np.ndarray | None = None  # G(q), the gravity compensation in tau (None: off)

    @property
    def tau_n(self) -> np.ndarray:
        """Return eq. (11), the nominal term (reported also while enabled is False)."""
        if self.switched_off:
            return np.zeros_like(self.w)
        return self.a * self.g_nww - self.b * self.gw  # (11)

    @property
    def p(self) -> np.ndarray:
        """Return p = qdot - alpha w: the velocity across w."""
        return self.qdot - self.alpha * self.w


@dataclass
class Energies:
    """The quantities of the paper's energy plots (Fig. 6-8, lower panels)."""

    kinetic: float  # U_k = 1/2 <qdot, qdot>, eq. (7)
    kinetic_w: float  # 1/2 alpha^2 <w, w>: kinetic energy along w (NaN where |w| < w_min)
    kinetic_p: float  # 1/2 <p, p>: kinetic energy across w (NaN where |w| < w_min)
    potential: float  # U
    total: float  # U_k + U
