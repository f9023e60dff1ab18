"""
A speed that holds, passively: a regulator paid from an energy tank (ROS-free).

The paper's law is workless (eq. 12): friction slows the arm to rest along its curve, and nothing
brings the speed back. The regulator adds, beside the law's torque,

    tau_s = lambda_s g qdot,   <tau_s | qdot> = lambda_s <qdot, qdot> = 2 lambda_s U_k,

along the momentum (the energy mode's direction): it changes the speed, never the direction tau_a
steers. lambda_s asks for dU_k/dt = -gain (U_k - U*):

    lambda_s = -gain (U_k - U*) / <qdot, qdot>,

with U* = ``target`` [J] (quantity 'kinetic') or U* = U_k (v* / |J qdot|)^2 for a tip speed v*
[m/s] (quantity 'tip_speed': scaling qdot scales U_k by its square).

The energy it hands out comes from a tank (Secchi, Stramigioli and Fantuzzi's energy tanks) that
starts with ``tank`` [J] and keeps what the regulator takes out. Under zero-order hold the work
the held tau_s did over an interval is exactly W = tau_s . (q_k+1 - q_k), measured from the
positions, and the tank's level is

    T = tank - sum_k W_k = tank + removed - injected.

The regulator never hands out more than the tank holds: it injects (lambda_s > 0) only while its
planned work over the interval, lambda_s <qdot, qdot> h (D + 1) (a command may be held D + 1
intervals), is at most RESERVE T; so T stays >= 0 up to the planning error of one interval on half
the tank, i.e. injected <= tank + removed, always. |lambda_s| h (D + 1) <= max_change bounds the
speed change of a sample, as the energy mode's correction. With an empty tank and the arm below its
target, lambda_s = 0: the command is the law's, bit for bit.

An interval the energy account leaves out (an implausible state) is charged to the tank at the
most the held tau_s could have done, |tau_s . qdot| dt.
"""

from __future__ import annotations

import math

#: The share of the tank one interval's planned injection may take: the rest covers what the
#: plan's Delta q ~ qdot h misses (O(h qddot / qdot) of it).
RESERVE = 0.5
QUANTITIES = ('kinetic', 'tip_speed')


class SpeedRegulator:
    """lambda_s of a sample, and the tank that pays for it (see the module docstring)."""

    def __init__(self, target: float = 0.0, gain: float = 1.0, tank: float = 0.0,
                 quantity: str = 'kinetic', max_change: float = 0.05):
        self.configure(target=target, gain=gain, quantity=quantity, max_change=max_change)
        if not (isinstance(tank, (int, float)) and 0.0 <= tank < math.inf):
            raise ValueError(f'speed.tank must be a finite number >= 0 [J], got {tank!r}')
        self.initial = self.level = float(tank)
        self.injected = self.removed = 0.0  # [J], from the measured work of the held tau_s

    def configure(self, **settings) -> None:
        """Set target, gain, quantity, max_change (live; checked before any is changed)."""
        new = {k: settings.get(k, getattr(self, k, None))
               for k in ('target', 'gain', 'quantity', 'max_change')}
        if new['quantity'] not in QUANTITIES:
            q = new['quantity']
            raise ValueError(f"speed.quantity must be 'kinetic' or 'tip_speed', not {q!r}")
        for name, lo, strict in (('target', 0.0, False), ('gain', 0.0, True),
                                 ('max_change', 0.0, True)):
            v = new[name]
            ok = isinstance(v, (int, float)) and math.isfinite(v) and (
                v > lo if strict else v >= lo)
            if not ok:
                raise ValueError(f"speed.{name} must be a finite number {'>' if strict else '>='}"
                                 f' {lo:g}, got {v!r}')
        if new['max_change'] > 1.0:
            raise ValueError(f"speed.max_change must be <= 1, got {new['max_change']!r}")
        for k, v in new.items():
            setattr(self, k, float(v) if k != 'quantity' else v)

    @property
    def on(self) -> bool:
        return self.target > 0.0

    def plan(self, qq: float, h: float | None, D: int = 0,
             tip_speed: float | None = None) -> float:
        """
        Return lambda_s [1/s] for a sample with <qdot, qdot> = qq (0: none this sample).

        ``h`` the period [s] (None: not known yet, no regulation), ``D`` the longest command age
        seen, ``tip_speed`` |J qdot| [m/s] (quantity 'tip_speed').
        """
        if not self.on or h is None or not qq > 0.0:
            return 0.0
        kinetic = 0.5 * qq
        if self.quantity == 'kinetic':
            goal = self.target
        elif tip_speed is not None and tip_speed > 0.0:
            goal = kinetic * (self.target / tip_speed) ** 2
        else:
            return 0.0
        lam = -self.gain * (kinetic - goal) / qq
        reach = h * (D + 1)
        bound = self.max_change / reach
        lam = max(-bound, min(bound, lam))
        if lam > 0.0:  # injecting: only what the tank can pay, with the reserve
            lam = min(lam, RESERVE * max(self.level, 0.0) / (qq * reach))
        return lam

    def account(self, work: float) -> None:
        """Charge the tank with the work W [J] the held tau_s did over an interval."""
        if work > 0.0:
            self.injected += work
        else:
            self.removed -= work
        self.level -= work
