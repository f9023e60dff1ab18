"""
Keeping the energy promise between samples: a discrete-time power-continuous mode.

The paper's guarantee, <tau_a | qdot> = 0 (eq. 12) and hence a constant U_k (or U_k + U with eq.
14), is continuous-time. A sampled loop holds each command tau_k over [t_k, t_k+1) (zero-order
hold) while qdot keeps changing, so every step exchanges a little energy the continuous law would
not.

Under zero-order hold the energy the actuator exchanged with the robot over the interval is exactly

    E_k = tau_k . (q_k+1 - q_k)              (Stramigioli, Secchi, van der Schaft, Fantuzzi,
                                              IEEE T-RO 21(4), 2005)

whatever the dynamics did inside it, and the continuous controller would have exchanged exactly

    D_k = -(Phi(q_k+1) - Phi(q_k)),   Phi = U - V

(tau_a is workless; -dU does the work -dU; the gravity compensation G = dV/dq of the model, if on,
the work dV). So e = sum_k (E_k - D_k), the *energy error*, is the energy sampling has put into (e
> 0) or taken out of (e < 0) the robot, measured from positions alone, with the torque actually
applied.

The held torque is the law evaluated where the interval is on average (``midpoint``): zero-order
hold delays a command by h/2 on average, so the law (eqs. 12, 14) is evaluated at the state
predicted for t_k + h/2,

    q_m = q_k + 1/2 h qdot_k + 1/8 h^2 qddot_k,   qdot_m = qdot_k + 1/2 h qddot_k,

with qddot_k from the model under the torque held so far. The held command then equals the interval
average of the continuous law to O(h^2) instead of O(h): the steering is no longer late by half a
sample, which at low rates is what keeps the velocity on the field where the field turns quickly
(near
|w| -> 0). It is still tau_a(q_m, qdot_m), workless at the state it was made for; what it exchanges
with the robot is measured like any other command.

Each sample the command is then corrected along the velocity,

    tau' = tau + lambda g qdot,

which adds the acceleration lambda qdot: it changes the speed, never the direction tau_a steers.
lambda solves "e + predicted (E - D) of the coming interval = 0" with the model's prediction
Delta q = qdot h + 1/2 qddot(tau') h^2; what the prediction misses is measured at the next sample
and corrected then, so errors do not accumulate.

Safety
- |lambda| h <= max_speed_change: a sample may change |qdot| by at most that fraction, so the
  correction torque is bounded by (max_speed_change / h) |g qdot| and waits while qdot ~ 0
  (near turnarounds); what it cannot correct yet stays in e.
- The plan never ends the interval above e = 0: energy is given back only as far as the loop lost
  it (the tank, max(0, -e)); removing an excess (e > 0) is always allowed.
- Held for h, a steering torque tau_a does the work ~ 1/2 h^2 |tau_a|^2 (in g^-1) whichever way it
  steers, more than one sample can correct when h is long for the field's curvature (near |w| -> 0
  at 100 Hz). tau_a is then scaled as a whole vector (still power continuous) to keep that work
  within max_speed_change U_k.
- A torque limit of the controller also bounds the corrected command.

Real-time loops: delay, jitter, held commands
A realtime robot applies the newest command that has arrived at its tick. A late command means the
previous one is held again, with the correction planned for its own interval; a deadbeat plan
(remove all of e at once) applied twice overshoots by the whole error, and with commands held for
several ticks the loop oscillates and grows (measured: kinetic energy 0.64 -> 119 J). So:

- Which command was applied over which interval is read off the effort each state reports (the
  robot applies a command bit for bit; a match among the recent commands gives its age a, in
  samples, 0 = on time). D = the longest age seen within ``hold_memory`` seconds (``assumed_delay``
  where the efforts match nothing: a robot reporting measured torque).
- The plan removes only K = 1 / (D + 1) of e per sample. The correction energy of a command applied
  over an interval is ~ K e_j (j the sample it was made for), so the loop is
  e_k+1 = e_k - K e_k-a_k with 0 <= a_k <= D; that is asymptotically stable for any such delays if
  K (D + 1) < 3/2 + 1 / (2 (D + 1)) (the discrete form of Yorke's 3/2 condition), and K (D + 1) = 1
  leaves a margin for the prediction's errors. D = 0 is the deadbeat plan of a lockstep loop.
  |lambda| h (D + 1) <= max_speed_change too: a command held for all D + 1 intervals still changes
  |qdot| by at most that fraction.
- The law (midpoint) and the correction's prediction are made for the interval the command will
  really be held over: it starts d h after the sample, d the median age at which commands were
  first applied. With D > 0 the steering is scaled where it is strong (steering_tolerance):
  sampling errors the plan takes out at 1/(D + 1) per sample build up to ~ (D + 1) times one
  sample's.
- The account takes only intervals the states can explain: a stamp step of at least half the period
  (the period is the median of recent steps, never below MIN_PERIOD), positions that moved as the
  velocities say (within POSITION_TOLERANCE), an effort no larger than EFFORT_FACTOR times the
  recent commands. Anything else (a 2 pi wrap, a corrupt or rogue state, a lying effort) is
  reported with its numbers and left out of e.
- A supervisor falls back to plain hold when e goes non-finite (an internal fault: the account is
  reset), when |e| exceeds ``fallback_error`` of the largest energy seen and grew over the last 2 D
  + 3 samples (the mode is not keeping its promise), or when five intervals within a second were
  left out (the account cannot be trusted). It resumes, with a new account, after ``resume_after``
  seconds without a trip (doubled on each trip after the first, up to 64 times).
- Lost states: the effort a state reports covers only the interval that ends at it. Over a gap the
  intervals before held the last command or an older one, which only the lost states could tell;
  the account takes the last one and adds the most that choice can miss to ``uncertainty`` [J].
- What the account cannot see: an effort that is not what was applied (an interface that echoes
  the command while the drive applies it later). The mode is then no better than plain hold, and no
  worse (test_sampled_realtime).
"""

from .mode import SampledPassiveController
from .settings import check_max_speed_change, DEFAULT_MAX_SPEED_CHANGE, DEFAULTS
from .terms import SampledTerms

__all__ = [
    'SampledPassiveController',
    'SampledTerms',
    'DEFAULTS',
    'DEFAULT_MAX_SPEED_CHANGE',
    'check_max_speed_change',
]
