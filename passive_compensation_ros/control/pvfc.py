"""
Li and Horowitz's Passive Velocity Field Control (PVFC), the baseline beside the paper's law.

P. Y. Li, R. Horowitz, "Passive velocity field control of mechanical manipulators", IEEE T-RA
15(4), 1999. The robot is augmented with a fictitious flywheel of inertia m_r: q_bar = (q, q_r),
M_bar = diag(M(q), m_r), C_bar = diag(C(q, qdot), 0). The desired velocity V(q) (here the field w)
is augmented with V_r so that the augmented field has constant kinetic energy E_bar:

  V_r = sqrt((2 / m_r) (E_bar - 1/2 V' M V))
  V_bar = (V, V_r),  P_bar = M_bar V_bar,  p_bar = M_bar qdot_bar
  w_bar = M_bar dV_bar/dt + C_bar V_bar,  dV/dt = (dV/dq) qdot
  dV_r/dt = -[(dV/dq)' M V + C(q, V)' V] . qdot / (m_r V_r)
  tau_bar = 1/(2 E_bar) (w_bar P_bar' - P_bar w_bar') qdot_bar
            + gamma (P_bar p_bar' - p_bar P_bar') qdot_bar

Both matrices are skew, so qdot_bar' tau_bar = 0: the augmented kinetic energy
K_bar = 1/2 qdot_bar' M_bar qdot_bar is conserved, and qdot_bar -> beta V_bar with
beta = sqrt(K_bar / E_bar). The robot gets tau = tau_bar[:n]; the flywheel's torque tau_bar[n]
drives the controller's own flywheel.

Sampled data (``SampledPVFC``). A torque held over [t_k, t_k+1] does the work W = tau_k . (q_k+1 -
q_k) on the robot, exactly, whatever happens inside the interval. The flywheel's energy is updated
by -W (the "exchange" update), so K_bar = robot kinetic energy + flywheel energy stays what the
plant's own energy balance makes it: exact under zero-order hold for a frictionless plant, and the
robot can never hold more than K_bar(0) plus the work of external forces. The hold's error goes
into the flywheel's speed (how well qdot_bar follows beta V_bar), not into energy. The "torque"
update integrates the flywheel with its own held torque instead (as a continuous simulation of the
augmented system would, sampled): K_bar then drifts with the hold, like the plain law's U_k.

If the flywheel would have to give more energy than it holds (a push into the field's direction
can do that), it stops at zero and the shortfall is counted (``deficit``): K_bar then grows by it.
"""

from __future__ import annotations

import math

import numpy as np

from .passive import per_joint_limits
from ..fields.base import _positive, CurveField
from ..fields.constant import ConstantField
from ..fields.potential import PotentialField
from ..floats import all_finite, over
from ..model.robot import RobotModel

#: Configurations sampled to check E_bar against max 1/2 V' M(q) V (a grid of this many points per
#: joint on two joints, else this many squared random configurations within the joint limits).
E_BAR_CHECK_POINTS = 64


class PVFCTerms:
    """
    One evaluation of PVFC.

    tau         the robot's command: tau_bar[:n] (+ gravity compensation), within the torque limit
    tau_r       the flywheel's torque tau_bar[n]
    V, V_r      the desired velocity and the flywheel's part of it
    qdot_r      the flywheel's velocity the law was evaluated with
    kinetic     the robot's kinetic energy 1/2 qdot' M qdot [J]
    flywheel    1/2 m_r qdot_r^2 [J]
    augmented   K_bar = kinetic + flywheel [J]
    beta        sqrt(K_bar / E_bar)
    beta_error  |qdot_bar - beta V_bar| / |beta V_bar| in M_bar (0 once it follows beta V_bar)
    power       qdot_bar' tau_bar (zero by skew symmetry, up to rounding) [W]
    saturated   1/2 V' M V >= E_bar here: V_r = 0 (E_bar too small for this configuration)
    limited     the torque limit scaled tau_bar
    """

    __slots__ = (
        'tau', 'tau_r', 'V', 'V_r', 'qdot_r', 'kinetic', 'flywheel', 'augmented', 'beta',
        'beta_error', 'power', 'saturated', 'limited',
    )

    def __init__(self, **values):
        for k, v in values.items():
            setattr(self, k, v)


class PVFController:
    """
    PVFC on a model and a curve field (V = the field's w).

    Parameters
    ----------
    model : the controller's model.
    field : a CurveField; V(q) = field.w(model, q), or -w on a PotentialField (downhill).
    E_bar : > max 1/2 V' M(q) V over the configurations the robot will meet [J].
    gamma : > 0 [1/(J s)], the gain that turns the augmented velocity onto beta V_bar.
    flywheel_inertia : m_r > 0 [kg m^2].
    torque_limit : max |tau_i| [N m] (one number, one per joint) or None; the whole tau_bar is
        scaled (keeps qdot_bar' tau_bar = 0).

    """

    def __init__(
        self,
        model: RobotModel,
        field: CurveField,
        E_bar: float,
        gamma: float = 1.0,
        flywheel_inertia: float = 0.1,
        *,
        torque_limit=None,
        check_E_bar: bool = True,
    ):
        field.check(model)
        self.model, self.field, self.n = model, field, model.n
        self.E_bar = _positive('E_bar', E_bar)
        self.gamma = _positive('gamma', gamma)
        self.m_r = _positive('flywheel_inertia', flywheel_inertia)
        self.torque_limits = per_joint_limits(torque_limit, model.n)
        self._constant = isinstance(field, ConstantField)
        # PVFC has no -dU: on a potential it follows V = -w = -g^-1 dU, downhill, to the minimum
        # (where V = 0 and the arm stops). A constant field is followed as it is.
        self.sign = -1.0 if isinstance(field, PotentialField) else 1.0
        if check_E_bar:
            top = max_field_energy(model, field)
            if not self.E_bar > top:
                raise ValueError(
                    f"E_bar = {self.E_bar:g} J must exceed max 1/2 V'M(q)V = {top:.6g} J over "
                    'the configurations the arm can take (else V_r is undefined there)'
                )

    def _V_r(self, V, MV) -> tuple[float, bool]:
        rest = self.E_bar - 0.5 * float(V.dot(MV))
        return (math.sqrt(2.0 * rest / self.m_r) if rest > 0.0 else 0.0), not rest > 0.0

    def _field_terms(self, q, qdot):
        """
        Return (V, M dV/dt + C(q, qdot) V, 1/2 d(V'MV)/dq): w_bar's robot part and V_r's slope.

        Constant V: C(q, qdot) V and C(q, V)' V. On a potential, V = s w with w = g^-1 dU (s = -1)
        and M dw/dq = H - B, B = d(M w)/dq at frozen w (fields.PotentialField.jacobian); with
        B qdot = (C + C') w for C = C(q, qdot) and B' w = 2 C(q, w)' w this is
        M dV/dt + C V = s (H qdot - C' w) and 1/2 d(V'MV)/dq = H w - C(q, w)' w: two Hessian-vector
        products, no solve, no full Hessian.
        """
        model, field = self.model, self.field
        if self._constant:
            V = field.w(model, q)
            return V, model.coriolis_matrix(q, qdot).dot(V), model.coriolis_matrix(q, V).T.dot(V)
        if isinstance(field, PotentialField):
            U = field.potential
            dU, parts = U.gradient_parts(model, q)
            w = model.inverse_mass_times(q, dU)  # (15)
            C = model.coriolis_matrix(q, qdot)
            w_bar = self.sign * (U.hessian_vector(model, q, qdot, parts) - C.T.dot(w))
            grad = U.hessian_vector(model, q, w, parts) - model.coriolis_matrix(q, w).T.dot(w)
            return self.sign * w, w_bar, grad
        # Any other field: its Jacobian dV/dq.
        M = model.mass_matrix(q)
        V, dVdq = self.sign * field.w(model, q), self.sign * field.jacobian(model, q)
        w_bar = M.dot(dVdq.dot(qdot)) + model.coriolis_matrix(q, qdot).dot(V)
        return V, w_bar, dVdq.T.dot(M.dot(V)) + model.coriolis_matrix(q, V).T.dot(V)

    def evaluate(self, q, qdot, qdot_r: float) -> PVFCTerms:
        """Return PVFC's torques at the robot's (q, qdot) and the flywheel's qdot_r."""
        model, m_r = self.model, self.m_r
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        M = model.mass_matrix(q)
        V, w, grad = self._field_terms(q, qdot)
        MV = M.dot(V)
        V_r, saturated = self._V_r(V, MV)
        w_r = -float(grad.dot(qdot)) / V_r if V_r > 0.0 else 0.0  # m_r dV_r/dt
        P, P_r = MV, m_r * V_r
        p, p_r = M.dot(qdot), m_r * qdot_r
        Pq = float(P.dot(qdot)) + P_r * qdot_r  # P_bar' qdot_bar
        wq = float(w.dot(qdot)) + w_r * qdot_r  # w_bar' qdot_bar
        pq = float(p.dot(qdot)) + p_r * qdot_r  # p_bar' qdot_bar = 2 K_bar
        c, g = 0.5 / self.E_bar, self.gamma
        tau = c * (w * Pq - P * wq) + g * (P * pq - p * Pq)
        tau_r = c * (w_r * Pq - P_r * wq) + g * (P_r * pq - p_r * Pq)
        limited = False
        limits = self.torque_limits
        if limits is not None and (r := over(tau.tolist(), limits)) > 1.0:
            tau, tau_r, limited = tau / r, tau_r / r, True
        if not (all_finite(tau.tolist()) and math.isfinite(tau_r)):
            raise FloatingPointError(f'non-finite PVFC torque at q={q.tolist()}')
        kinetic, flywheel = 0.5 * float(qdot.dot(p)), 0.5 * m_r * qdot_r * qdot_r
        K = kinetic + flywheel
        beta = math.sqrt(K / self.E_bar)
        # |qdot_bar - beta V_bar|^2 in M_bar = 2 K_bar - 2 beta Pq + beta^2 2 E_bar (when V_r is
        # exact); relative to |beta V_bar|^2 = 2 beta^2 E_bar.
        err2 = 2.0 * K - 2.0 * beta * Pq + beta * beta * (float(V.dot(MV)) + m_r * V_r * V_r)
        beta_error = math.sqrt(max(err2, 0.0) / (2.0 * K)) if K > 0.0 else 0.0
        power = float(tau.dot(qdot)) + tau_r * qdot_r
        if model.gravity_enabled:
            tau = tau + model.gravity_torque(q)
        return PVFCTerms(
            tau=tau, tau_r=tau_r, V=V, V_r=V_r, qdot_r=qdot_r, kinetic=kinetic,
            flywheel=flywheel, augmented=K, beta=beta, beta_error=beta_error, power=power,
            saturated=saturated, limited=limited,
        )

    def augmented_rhs(self, x):
        """Time derivative of x = (q, q_r, qdot, qdot_r) of the augmented continuous loop."""
        n = self.n
        q, qdot, qdot_r = x[:n], x[n + 1: 2 * n + 1], x[2 * n + 1]
        t = self.evaluate(q, qdot, qdot_r)
        qddot = self.model.forward_dynamics(q, qdot, t.tau)
        return np.concatenate([qdot, [qdot_r], qddot, [t.tau_r / self.m_r]])


class SampledPVFC:
    """
    PVFC in a sampled loop, with the flywheel's state inside the controller.

    ``update``: 'exchange' (the flywheel gives up the work the held torque did on the robot,
    tau_k . (q_k+1 - q_k): K_bar exact under zero-order hold) or 'torque' (the flywheel integrates
    its own held torque, as a simulation of the augmented system does).

    With 'exchange', the flywheel's energy is a ledger L = E_fly(0) - sum of W: the robot's kinetic
    energy + L is constant (the plant's energy balance). A flywheel at rest cannot pay for an
    interval in which the held torque gives the robot energy (zero-order hold does that: the
    continuous law would have spun the flywheel up first), so where the predicted work
    tau . (qdot h + 1/2 h^2 qddot) exceeds L the command gets a damping term -lambda M qdot that
    hands the difference to the flywheel instead (it changes the robot's speed, not its direction;
    |qdot| changes by at most ``max_speed_change`` per sample). What the prediction misses leaves
    L below zero for a sample (``deficit``): the flywheel stands still, the next command repays it.
    ``period``: the sample period [s] for the first command (later ones use the last interval);
    None: the first command is not corrected.
    """

    def __init__(
        self,
        law: PVFController,
        qdot_r: float = 0.0,
        update: str = 'exchange',
        *,
        max_speed_change: float = 0.05,
        period: float | None = None,
    ):
        if update not in ('exchange', 'torque'):
            raise ValueError(f"flywheel_update must be 'exchange' or 'torque', got {update!r}")
        if not math.isfinite(qdot_r):
            raise ValueError(f'flywheel_velocity must be finite, got {qdot_r}')
        self.law, self.update, self.qdot_r = law, update, float(qdot_r)
        self.max_speed_change = _positive('max_speed_change', max_speed_change)
        self.ledger = 0.5 * law.m_r * self.qdot_r**2  # L [J]; < 0: energy owed
        self.exchange = 0.0  # the work of the last interval's torque on the robot [J]
        self.correction = 0.0  # lambda of the last command [1/s]
        self._prev = None  # (t, q, tau without gravity compensation, tau_r)
        self._h = None if not period else _positive('period', period)  # the last interval [s]

    def restart(self) -> None:
        """Forget the last sample: the next interval is not this loop's exchange."""
        self._prev = None

    def limit_hold(self, q: np.ndarray) -> np.ndarray:
        """Return the command beyond the joint limits: gravity compensation only (restart())."""
        self.restart()
        return self.law.model.gravity_torque(q)

    @property
    def deficit(self) -> float:
        """Energy the flywheel owes the account now [J] (K_bar exceeds its balance by it)."""
        return max(0.0, -self.ledger)

    def command(self, t: float, q, qdot, applied=None) -> PVFCTerms:
        """
        Return the command for the sample at t [s] after updating the flywheel.

        ``applied``: the actuator torque the robot applied over the interval that ends at t (a
        JointState's effort); None = the last command.
        """
        law = self.law
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        t = float(t)
        if self._prev is not None:
            t0, q0, tau0, tau_r0 = self._prev
            if applied is not None:
                tau0 = np.asarray(applied, dtype=float) - law.model.gravity_torque(q0)
            self._h = t - t0
            self._advance(float(tau0.dot(q - q0)), tau_r0 * self._h / law.m_r)
        out = law.evaluate(q, qdot, self.qdot_r)
        self.correction = 0.0
        if self.update == 'exchange' and self._h and out.kinetic > 0.0:
            self._pay_from_robot(q, qdot, out)
        g = law.model.gravity_torque(q) if law.model.gravity_enabled else 0.0
        self._prev = (t, q.copy(), out.tau - g, out.tau_r)
        return out

    def _pay_from_robot(self, q, qdot, out: PVFCTerms) -> None:
        """Damp the robot along qdot where the flywheel could not pay the interval's work."""
        h, model = self._h, self.law.model
        qddot = model.forward_dynamics(q, qdot, out.tau)
        tau = out.tau - model.gravity_torque(q) if model.gravity_enabled else out.tau
        W = h * float(tau.dot(qdot)) + 0.5 * h * h * float(tau.dot(qddot))
        if W <= self.ledger:
            return
        # -lambda M qdot does about -lambda 2 K h of work over the interval.
        lam = min((W - self.ledger) / (2.0 * out.kinetic * h), self.max_speed_change / h)
        self.correction = lam
        out.tau = out.tau - lam * model.mass_matrix(q).dot(qdot)

    def _advance(self, W: float, dqdot_r: float) -> None:
        """Move the flywheel over the last interval: by the exchange W, or by its own torque."""
        self.exchange = W
        naive = self.qdot_r + dqdot_r
        if self.update == 'torque':
            self.qdot_r = naive
            self.ledger = 0.5 * self.law.m_r * naive * naive
            return
        self.ledger -= W
        # The speed from the energy balance, the sign from the flywheel's own torque.
        E = max(self.ledger, 0.0)
        self.qdot_r = math.copysign(math.sqrt(2.0 * E / self.law.m_r), naive)


def max_field_energy(model: RobotModel, field: CurveField, points: int = E_BAR_CHECK_POINTS):
    """
    Return max 1/2 V' M(q) V over configurations within the joint limits ([-pi, pi] where none).

    A grid on two joints, else points^2 seeded random configurations: a sampled maximum; the law
    also reports ``saturated`` where a configuration exceeds E_bar anyway.
    """
    lo = np.where(np.isfinite(model.lower_limits), model.lower_limits, -math.pi)
    hi = np.where(np.isfinite(model.upper_limits), model.upper_limits, math.pi)
    if model.n == 2:
        g0, g1 = np.meshgrid(np.linspace(lo[0], hi[0], points), np.linspace(lo[1], hi[1], points))
        qs = np.column_stack([g0.ravel(), g1.ravel()])
    else:
        qs = np.random.default_rng(0).uniform(lo, hi, size=(points * points, model.n))
    top = 0.0
    for q in qs:
        V = field.w(model, q)
        top = max(top, 0.5 * float(V @ model.mass_matrix(q) @ V))
    return top
