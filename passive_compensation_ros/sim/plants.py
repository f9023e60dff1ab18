"""
The plants robot_sim can integrate (ROS-free): our RK4 on Pinocchio, or the MuJoCo physics engine.

Both step (q, qdot) over one sample with the actuator torque held (zero-order hold) and the same
joint friction, so that a scenario runs on either and gives the same motion where the engine adds
nothing (``test_plants``: Fig. 6 and Fig. 7 agree to 1e-9 rad):

  M(q) qddot + C(q, qdot) qdot + G(q) = tau - d qdot - f s(qdot),   s(v) = tanh(v / v_s)

with d the viscous damping [N m s/rad] and f the Coulomb friction [N m] of each joint
(``plant.joint_damping``, ``plant.joint_friction``). Our RK4 plant smooths the Coulomb sign over
v_s (``plant.friction_velocity``); MuJoCo uses its own friction loss, a soft constraint. Those
differ near zero velocity, so the agreement test runs without Coulomb friction.

MuJoCo's plant is built from the model's URDF text (locked joints fixed) with visuals and
collisions discarded, static bodies kept (fusestatic off), inertias as written (inertiafromgeom
off), RK4 at 1 / (rate substeps), gravity as the model's. The pitfalls of MuJoCo's URDF import,
each handled here:

- the URDF's ``<dynamics damping friction>`` and MuJoCo's armature act in MuJoCo only: they are set
  to zero (then to the plant's friction) unless ``plant.urdf_dynamics``;
- MuJoCo enforces joint limits (softly), Pinocchio's ABA does not: off unless ``urdf_dynamics``;
- ``<mimic>`` becomes an equality constraint our plant does not have: refused;
- an effort limit becomes an actuator force range that clamps silently: the torque goes into
  ``qfrc_applied`` (no actuator), so the torque applied is the torque commanded;
- joints are mapped by name, not by order;
- a link without ``<inertial>`` would get its mass from geoms, or none: the joint-space inertia
  M(q) is compared with Pinocchio's at start, and a mismatch is refused with the worst entry.

A user's MJCF (``plant.mjcf``) is taken as it is (its own friction, limits and contacts): the
joints are still mapped by name, and its M(q) against the controller's model is kept in
``mass_matrix_error`` (robot_sim logs it), not refused.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ..model.robot import RobotModel

#: The MuJoCo model of a URDF must match Pinocchio's M(q) to this (relative to max |M|): MuJoCo's
#: and Pinocchio's CRBA agree to ~1e-15; anything above 1e-9 is a different model.
MASS_MATRIX_TOLERANCE = 1e-9


class JointFriction:
    """tau_f(qdot) = -d qdot - f tanh(qdot / v_s), per joint (d, f arrays of n; None: none)."""

    def __init__(self, n: int, damping=(), friction=(), velocity: float = 0.01):
        self.d = _each('plant.joint_damping', list(damping) or [0.0], n, 'joint')
        self.f = _each('plant.joint_friction', list(friction) or [0.0], n, 'joint')
        if not (velocity > 0 and math.isfinite(velocity)):
            raise ValueError(f'plant.friction_velocity must be > 0, got {velocity!r}')
        self.v_s = float(velocity)
        self.on = bool(np.any(self.d) or np.any(self.f))

    def torque(self, qdot: np.ndarray) -> np.ndarray:
        return -self.d * qdot - self.f * np.tanh(qdot / self.v_s)


class JointStops:
    """
    The URDF's position limits as hard stops of our RK4 plant: a stiff one-sided spring-damper.

    Beyond a limit by delta > 0 the stop pushes back with k delta + d (speed into the stop), never
    pulls (it lets go as the joint leaves). k and d make each joint a critically damped oscillator
    of STOP_STEPS integration steps per radian of its period's phase, from its inertia M_ii at the
    start: stiff, yet stable under RK4 at the plant's step. The spring stores what it takes in
    and gives it back; the damper only takes. ``work``: the stops' work on the arm, over each step
    a stop acted in: the arm's energy change (U_k + V) less the held torque's work (the joint
    friction's of those steps, if any, counted in; the stop is a force quadrature cannot integrate
    across its onset). ``deepest``: the furthest any joint went beyond its limit.
    """

    def __init__(self, model: RobotModel, h: float, q0):
        lo, hi = np.asarray(model.lower_limits, float), np.asarray(model.upper_limits, float)
        self.lo, self.hi = lo, hi
        self._lo, self._hi = lo.tolist(), hi.tolist()
        inertia = np.diag(model.mass_matrix(np.clip(np.asarray(q0, float),
                                                    np.where(np.isfinite(lo), lo, -1e3),
                                                    np.where(np.isfinite(hi), hi, 1e3))))
        omega = 1.0 / (STOP_STEPS * h)  # [rad/s]
        self.k, self.d = inertia * omega**2, 2.0 * inertia * omega
        self.on = bool(np.isfinite(lo).any() or np.isfinite(hi).any())
        self.work = 0.0  # the stops' work on the arm so far [J]
        self.deepest = 0.0  # the largest depth beyond a limit so far [rad or m]

    def near(self, q: np.ndarray, v: np.ndarray, dt: float) -> bool:
        """Tell whether a stop may act within a step of dt: its limit within 2 |v| dt + 0.01."""
        for x, y, lo, hi in zip(q.tolist(), v.tolist(), self._lo, self._hi):  # ~1 us a numpy call
            reach = 2.0 * abs(y) * dt + STOP_MARGIN
            if x + reach > hi or x - reach < lo:
                return True
        return False

    def torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        above, below = q - self.hi, self.lo - q
        tau = np.zeros_like(q)
        if (above > 0.0).any():
            tau = np.where(above > 0.0, -np.maximum(self.k * above + self.d * v, 0.0), tau)
        if (below > 0.0).any():
            tau = np.where(below > 0.0, np.maximum(self.k * below - self.d * v, 0.0), tau)
        return tau


#: The stops' stiffness: one radian of a joint's oscillation phase per this many integration steps.
STOP_STEPS = 2.0
#: [rad or m] a step starting nearer a limit than this (plus twice its travel) is integrated with
#: the stops; further away it cannot reach one (1 ms at 1 000 rad/s^2 moves 0.5 mrad).
STOP_MARGIN = 0.01


def _each(name: str, values, n: int, item: str, positive: bool = False) -> np.ndarray:
    """Return one value per item from one value (for every item) or n; finite, >= 0 (or > 0)."""
    v = np.asarray(list(values), dtype=float)
    if v.size == 1:
        v = np.full(n, float(v[0]))
    if v.size != n or not np.all(np.isfinite(v)) or np.any(v <= 0 if positive else v < 0):
        raise ValueError(f'{name} needs one value or one per {item} ({n}), each finite and '
                         f'{">" if positive else ">="} 0; got {list(values)}')
    return v


class Environment:
    """
    Boxes the arm's tip can touch (MuJoCo plant only): a sphere of ``tip_radius`` at the tip.

    Each box: its centre and half sizes [m] in the base frame, MuJoCo's soft-contact time
    constant [s] and damping ratio (solref: a wall of time constant 0.05 s is compliant, 0.002 s
    stiff), and a sliding friction coefficient. One value of a per-box list serves every box.
    """

    def __init__(self, centers=(), sizes=(), timeconst=(0.02,), dampratio=(1.0,), friction=(0.5,),
                 tip_radius: float = 0.02):
        c = np.asarray(list(centers), dtype=float)
        z = np.asarray(list(sizes), dtype=float)
        if c.size % 3 or z.size != c.size:
            raise ValueError('environment.box_center and environment.box_size need 3 numbers per '
                             f'box, as many of each; got {c.size} and {z.size}')
        self.n = c.size // 3
        self.centers, self.sizes = c.reshape(-1, 3), z.reshape(-1, 3)
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(z)) and np.all(z > 0)):
            raise ValueError('environment boxes need finite centres and half sizes > 0')
        self.timeconst = _each('environment.timeconst', timeconst, self.n, 'box', positive=True)
        self.dampratio = _each('environment.dampratio', dampratio, self.n, 'box', positive=True)
        self.friction = _each('environment.friction', friction, self.n, 'box')
        if not (tip_radius > 0 and math.isfinite(tip_radius)):
            raise ValueError(f'environment.tip_radius must be > 0 [m], got {tip_radius!r}')
        self.tip_radius = float(tip_radius)

    @property
    def on(self) -> bool:
        return self.n > 0

    def add_to(self, spec, tip_body: str) -> None:
        """Put the boxes in the world and the tip sphere on ``tip_body`` of a MuJoCo MjSpec."""
        import mujoco

        tip = spec.body(tip_body)
        if tip is None:
            raise ValueError(f'the MuJoCo model has no body {tip_body!r} for the tip sphere')
        g = tip.add_geom()
        g.name, g.type, g.size = 'tip_sphere', mujoco.mjtGeom.mjGEOM_SPHERE, [self.tip_radius,
                                                                              0.0, 0.0]
        for i in range(self.n):
            b = spec.worldbody.add_geom()
            b.name, b.type = f'box{i}', mujoco.mjtGeom.mjGEOM_BOX
            b.pos, b.size = self.centers[i].tolist(), self.sizes[i].tolist()
            b.solref = [float(self.timeconst[i]), float(self.dampratio[i])]
            b.friction = [float(self.friction[i]), 0.005, 0.0001]


class MujocoIntegrator:
    """
    MuJoCo as the plant: step(q, qdot, tau) -> (q, qdot), as RK4Integrator.

    ``urdf_dynamics``: keep the URDF's damping, friction, armature and joint limits (MuJoCo's own
    reading of them). ``mjcf``: a MuJoCo model file to use instead of the URDF text.
    """

    def __init__(self, model: RobotModel, dt: float, substeps: int = 1, *,
                 friction: JointFriction | None = None, urdf_dynamics: bool = False,
                 mjcf: str = '', environment: Environment | None = None,
                 joint_limits: bool = False):
        import mujoco

        if not (dt > 0 and math.isfinite(dt)) or int(substeps) < 1:
            raise ValueError(f'MuJoCo plant: step {dt!r} s and substeps {substeps!r} must be > 0')
        self.mujoco, self.model, self.substeps = mujoco, model, int(substeps)
        self.environment = environment if environment is not None and environment.on else None
        try:
            spec = (mujoco.MjSpec.from_file(mjcf) if mjcf
                    else mujoco.MjSpec.from_string(mujoco_urdf(model.urdf())))
            if self.environment is not None:
                self.environment.add_to(spec, _tip_body(model))
            m = spec.compile()
        except ValueError as exc:  # MuJoCo's compiler errors
            raise ValueError(f'MuJoCo cannot load the plant model: {exc}') from None
        if m.neq:
            raise ValueError(f'the MuJoCo model has {m.neq} equality constraint(s) (a URDF '
                             '<mimic>?): the controller model has none')
        m.opt.timestep = float(dt) / self.substeps
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        m.opt.gravity[:] = (0.0, 0.0, -9.81) if model.gravity_enabled else (0.0, 0.0, 0.0)
        self.qadr, self.vadr = self._map_joints(m, model)
        if not mjcf and not urdf_dynamics:
            m.dof_damping[:] = 0.0
            m.dof_frictionloss[:] = 0.0
            m.dof_armature[:] = 0.0
            if not joint_limits:  # else the URDF's limits, MuJoCo's soft constraint (solref)
                m.jnt_limited[:] = 0
        if friction is not None and friction.on:
            m.dof_damping[self.vadr] += friction.d
            m.dof_frictionloss[self.vadr] += friction.f
        self.friction = friction if friction is not None and friction.on else None
        if self.environment is None:
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.m, self.d = m, mujoco.MjData(m)
        self.contact_force = np.zeros(3)  # on the tip, base frame [N], at the last state
        self.contact_work = 0.0  # the work the contacts did on the arm so far [J]
        self.contacts = 0  # contact points at the last state
        self._tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, 'tip_sphere')
        self.mass_matrix_error = self._compare_mass_matrix()
        if not mjcf and self.mass_matrix_error > MASS_MATRIX_TOLERANCE:
            raise ValueError(
                f"MuJoCo's M(q) differs from Pinocchio's by {self.mass_matrix_error:.2e} "
                '(relative): a link without <inertial>, or a model MuJoCo reads otherwise'
            )

    @staticmethod
    def _map_joints(m, model: RobotModel):
        import mujoco

        qadr, vadr = [], []
        for name in model.joint_names:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise ValueError(f'the MuJoCo model has no joint {name!r} of the controller model')
            if int(m.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE),
                                            int(mujoco.mjtJoint.mjJNT_SLIDE)):
                raise ValueError(f'MuJoCo joint {name!r} is not a 1-DoF joint')
            qadr.append(int(m.jnt_qposadr[jid]))
            vadr.append(int(m.jnt_dofadr[jid]))
        if m.nv != len(vadr):
            raise ValueError(f'the MuJoCo model has {m.nv} DoF, the controller model {len(vadr)}')
        return np.array(qadr), np.array(vadr)

    def _compare_mass_matrix(self) -> float:
        """Return max |M_mujoco - M_pinocchio| / max |M| over a few configurations."""
        rng = np.random.default_rng(0)
        worst = 0.0
        for _ in range(4):
            q = rng.uniform(-1.5, 1.5, self.model.n)
            self.d.qpos[self.qadr] = q
            self.mujoco.mj_forward(self.m, self.d)
            M = np.zeros((self.m.nv, self.m.nv))
            self.mujoco.mj_fullM(self.m, self.d, M)  # MuJoCo 4: (model, data, dst)
            M = M[np.ix_(self.vadr, self.vadr)]
            P = self.model.mass_matrix(q)
            worst = max(worst, float(np.abs(M - P).max() / np.abs(P).max()))
        return worst

    def step(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray):
        """Advance (q, qdot) by one sample under the constant joint torque tau."""
        d = self.d
        d.qpos[self.qadr] = q
        d.qvel[self.vadr] = qdot
        d.qfrc_applied[self.vadr] = tau
        if self.environment is None:
            for _ in range(self.substeps):
                self.mujoco.mj_step(self.m, d)
            return d.qpos[self.qadr].copy(), d.qvel[self.vadr].copy()
        mj, h = self.mujoco, self.m.opt.timestep
        mj.mj_forward(self.m, d)
        force, power = self._tip_contact()
        for _ in range(self.substeps):
            mj.mj_step(self.m, d)
            mj.mj_forward(self.m, d)  # contacts of the new state (after RK4: its last stage's)
            force, power_next = self._tip_contact()
            self.contact_work += 0.5 * h * (power + power_next)  # trapezoidal in time
            power = power_next
        self.contact_force = force
        return d.qpos[self.qadr].copy(), d.qvel[self.vadr].copy()

    def _tip_contact(self):
        """
        Return the contacts' total force on the tip sphere [N, base frame] and their power [W].

        The power of each contact is its force times the velocity of the tip body's point at the
        contact (friction included: the sphere turns with the link).
        """
        mj, m, d = self.mujoco, self.m, self.d
        f6, total, power, n = np.zeros(6), np.zeros(3), 0.0, 0
        body = m.geom_bodyid[self._tip]
        jacp = np.zeros((3, m.nv))
        for i in range(d.ncon):
            c = d.contact[i]
            if self._tip not in (c.geom1, c.geom2):
                continue
            mj.mj_contactForce(m, d, i, f6)
            f = np.asarray(c.frame).reshape(3, 3).T @ f6[:3]  # contact frame -> world
            f = f if c.geom2 == self._tip else -f  # the force geom1 exerts on geom2
            mj.mj_jac(m, d, jacp, None, np.asarray(c.pos), body)
            total += f
            power += float(f @ (jacp @ d.qvel))
            n += 1
        self.contacts = n
        return total, power


def _tip_body(model: RobotModel) -> str:
    """Return the URDF link the tip frame is on (MuJoCo keeps each link a body)."""
    import pinocchio as pin

    urdf = pin.buildModelFromXML(model.urdf())
    if not urdf.existFrame(model.tip_frame):
        raise ValueError(f'the tip frame {model.tip_frame!r} is not in the URDF text')
    frame = urdf.frames[urdf.getFrameId(model.tip_frame)]
    while not str(frame.type).endswith('BODY'):  # an operational frame: the link it is on
        frame = urdf.frames[frame.parentFrame]
    return frame.name


def mujoco_urdf(urdf: str) -> str:
    """Return URDF text for MuJoCo's compiler: visuals and collisions dropped, bodies kept."""
    text = re.sub(r'<visual\b.*?</visual>', '', urdf, flags=re.S)
    text = re.sub(r'<collision\b.*?</collision>', '', text, flags=re.S)
    text = re.sub(r'<mujoco\b.*?</mujoco>', '', text, flags=re.S)
    extension = ('<mujoco><compiler fusestatic="false" discardvisual="true" '
                 'inertiafromgeom="false" angle="radian"/></mujoco>')
    return re.sub(r'(<robot\b[^>]*>)', r'\1' + extension, text, count=1)
