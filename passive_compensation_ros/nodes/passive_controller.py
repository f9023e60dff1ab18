"""
passive_controller: the law of eq. (12) or (14) as a ROS node.

On each joint_states message, tau = PassiveController.torque(q, qdot) (eq. 12
or 14) published on effort_controller/commands in the order of the ``joints`` parameter, plus one
passive_controller/energy message per sample.

The energy message is a std_msgs/Float64MultiArray whose layout.dim[0].label lists the field names
(``ENERGY_FIELDS``), so a recording explains itself; data[i] is the value of field i.
"""

from __future__ import annotations

from array import array
import math

from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from visualization_msgs.msg import MarkerArray

from .effort_controller import EffortControllerNode
from .markers import base_frame, Markers
from .parameters import ConfigError, guard_declared_ranges, value
from .runtime import run, thread_priority
from ..control import energy_record
from ..control.passive import PassiveController
from ..control.velocity import VelocityEstimator
from ..fields.geometry import DesiredDistance
from ..params import build, schema as parameter_schema

ENERGY_FIELDS = energy_record.ENERGY_FIELDS
_ENERGY_VALUES = energy_record.values_function(energy_record.PASSIVE)
#: How often [ns of the stamps] beta is checked against beta_0 when no energy message is built.
BETA_CHECK_NS = 100_000_000


#: What may change while the node runs: the schema's parameters that are not read_only, by part.
CORRECTION_LIVE = parameter_schema.live('passive_controller', 'energy_correction.')
VELOCITY_LIVE = parameter_schema.live('passive_controller', 'velocity.')
SPEED_LIVE = parameter_schema.live('passive_controller', 'speed.')
DAMPING_LIVE = parameter_schema.live('passive_controller', 'damping.')
BETA_AUTO_LIVE = parameter_schema.live('passive_controller', 'beta_auto.')
#: The energy mode's parts that are not the law: each set live through its own configure().
PARTS_LIVE = {'speed.': SPEED_LIVE, 'damping.': DAMPING_LIVE, 'beta_auto.': BETA_AUTO_LIVE}
PARAMETERS_LIVE = tuple(  # the law's: beta, the field, w_min, torque_limit, enabled
    n for n in parameter_schema.live('passive_controller')
    if n not in CORRECTION_LIVE + VELOCITY_LIVE + SPEED_LIVE + DAMPING_LIVE + BETA_AUTO_LIVE
)


class PassiveControllerNode(EffortControllerNode):

    ENERGY_FIELDS = ENERGY_FIELDS

    def __init__(self, **kwargs):
        super().__init__('passive_controller', **kwargs)  # parameters, checks, model, then _setup

    def _setup(self) -> None:
        try:
            names = (CORRECTION_LIVE + SPEED_LIVE + DAMPING_LIVE + BETA_AUTO_LIVE
                     + ('speed.tank', 'state_timeout'))
            self.sampled = build.sampled({n: value(self, n) for n in names}, self._build({}))
        except ValueError as exc:
            raise ConfigError(f'parameter {exc}') from None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        guard_declared_ranges(self)
        self.beta0_seen, self.beta_warned = 0.0, False
        self.velocity = self._estimator({})
        self._start_io()
        self.reader.need_velocity = self.velocity.needs_velocity
        self.markers = Markers(self.model, value(self, 'markers_rate'))
        self._desired = None  # the tip's distance to the field's curve or target (energy message)
        self._out = None  # the energy mode's terms of the last sample the law commanded
        self._beta_check_ns = 0
        self.thread_priority = float(thread_priority())
        self.markers_pub = self.create_publisher(MarkerArray, '~/markers', 10)  # <node>/markers
        self.path_sub = self.create_subscription(Path, '~/path', self._on_path, 1)
        ctrl = self.controller
        self.get_logger().info(
            f'{self.model.describe()}; field {ctrl.field!r}, beta = {ctrl.beta:g}, torque limits '
            f'{[round(x, 6) for x in ctrl.torque_limits]} N m'
            + ('' if value(self, 'torque_limit') else " (the model's; raise it with torque_limit)")
            + f'; commands in order {self.joints}'
            + ('' if ctrl.barrier is None else f'; {ctrl.barrier.describe()}')
        )

    # ------------------------------------------------------------------ parameters
    def _build(self, changes: dict) -> PassiveController:
        """Build the law from the current parameters overlaid with ``changes`` (build)."""
        p = {n: changes[n] if n in changes else value(self, n) for n in PARAMETERS_LIVE}
        return build.controller(p, self.model, changed=changes)

    def _correction_settings(self, changes: dict) -> dict:
        # The schema guard (guard_declared_ranges) has refused non-finite and out-of-range values.
        p = {n: changes[n] if n in changes else value(self, n) for n in CORRECTION_LIVE}
        return build.correction_settings(p)

    def _estimator(self, changes: dict) -> VelocityEstimator:
        p = {n: changes[n] if n in changes else value(self, n) for n in VELOCITY_LIVE}
        return VelocityEstimator(
            self.model, p['velocity.source'], p['velocity.cutoff_hz'], p['velocity.bandwidth']
        )

    @property
    def controller(self) -> PassiveController:
        return self.sampled.controller

    def _on_set_parameters(self, params) -> SetParametersResult:
        live = PARAMETERS_LIVE + CORRECTION_LIVE + VELOCITY_LIVE + sum(PARTS_LIVE.values(), ())
        changes = {p.name: p.value for p in params if p.name in live}
        if not changes:
            return SetParametersResult(successful=True)
        law = {k: v for k, v in changes.items() if k in PARAMETERS_LIVE}
        velocity = self.velocity
        # Takes effect at the next sample. (Single-threaded executor: no sample is in flight.) The
        # energy account goes on: e is energy in the robot, whatever law put it there.
        try:
            ctrl = self._build(law) if law else self.controller
            if any(k in VELOCITY_LIVE for k in changes):
                velocity = self._estimator(changes)
            parts = self._parts(changes)  # checked on copies: nothing changes unless all is valid
            self.sampled.configure(
                **self._correction_settings(changes)
            )  # validates before it changes
        except ValueError as exc:
            self.get_logger().warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        self.sampled.controller = ctrl
        for prefix, settings in parts.items():
            getattr(self.sampled, prefix[:-1]).configure(**settings)
        if 'beta_auto.enabled' in changes or ('beta' in law and self.sampled.beta_auto.enabled):
            self.sampled.beta_auto.beta = None  # auto: beta_0 sets beta anew; off: beta as set
            ctrl.beta = value(self, 'beta') if 'beta' not in law else law['beta']
        self.velocity = velocity
        self.reader.need_velocity = velocity.needs_velocity
        self.get_logger().info(
            'parameters set: ' + ', '.join(f'{k} = {v}' for k, v in changes.items())
            + ('' if ctrl.barrier is None or not any(k.startswith('limits.') for k in changes)
               else f'; {ctrl.barrier.describe()}')
        )
        if 'beta' in changes:
            self.beta_warned = False  # a new beta is judged again
            self._check_beta(ctrl.beta, math.nan)
        return SetParametersResult(successful=True)

    def _parts(self, changes: dict) -> dict:
        """Return {prefix: settings} of speed.*, damping.*, beta_auto.* being set, each checked."""
        builders = {'speed.': build.speed, 'damping.': build.damping,
                    'beta_auto.': build.beta_auto}
        parts = {}
        for prefix, names in PARTS_LIVE.items():
            settings = {k[len(prefix):]: v for k, v in changes.items() if k in names}
            if settings:  # on a copy built from the current values
                builders[prefix]({n: value(self, n) for n in names}).configure(**settings)
                parts[prefix] = settings
        return parts

    def _on_path(self, msg: Path) -> None:
        """
        ~/path (nav_msgs/Path, the model's base frame): follow it from the next sample on.

        It becomes the parameters field.type task_curve, curve.shape path, curve.points (and
        curve.dimension, curve.closed), set at once and checked as any parameter change is: ros2
        param get shows the path followed. A path whose first and last poses coincide is closed.
        """
        params = self._path_parameters(msg)
        if isinstance(params, str):
            self.log('warning', 'path', f'~/path refused: {params}')
            return
        r = self.set_parameters_atomically(params)
        if not r.successful:
            self.log('warning', 'path', f'~/path refused: {r.reason}')
            return
        self.get_logger().info(f'following ~/path: {self.controller.field!r}')

    def _path_parameters(self, msg: Path):
        """Return the parameters of a path message, or why it cannot be followed."""
        frame, base = msg.header.frame_id, base_frame(self.model)
        if frame != base:
            return (f"its frame '{frame}' is not the model's base frame '{base}' (transform it "
                    'first: this node does not listen to /tf)')
        pts = [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in msg.poses]
        field = self.controller.field  # a curve's dimension stays; else 3-D for a URDF arm
        dim = field.m if hasattr(field, 'm') else (2 if self.model.n == 2 and not
                                                   value(self, 'model.urdf') else 3)
        closed = value(self, 'curve.closed')
        if len(pts) > 2 and math.dist(pts[0], pts[-1]) < 1e-6:
            pts, closed = pts[:-1], True
        if len(pts) < (3 if closed else 2):
            return f'{len(pts)} poses: a path needs at least {3 if closed else 2}'
        flat = [float(x) for p in pts for x in p[:dim]]
        return [Parameter('field.type', value='task_curve'),
                Parameter('curve.shape', value='path'),
                Parameter('curve.dimension', value=int(dim)),
                Parameter('curve.closed', value=bool(closed)),
                Parameter('curve.points', value=flat)]

    # ------------------------------------------------------------------ the loop
    def _log_event(self, kind: str, text: str):
        if kind == 'skipped':  # one per bad interval: a rogue publisher makes many
            self.log('warning', 'skipped', text)
        elif kind == 'warning':  # fallbacks: one per transition
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    def _command(self, stamp_ns: int, r):
        # The actuator torque applied over the interval that ends at this stamp (the sim's effort;
        # a robot without effort: our own last command).
        t = stamp_ns * 1e-9
        applied = r.effort
        if applied is None and self._out is not None:  # a robot without effort: our last one
            applied = self._out.tau
        self._qdot = self.velocity.estimate(t, r.q, r.qdot, applied)
        if self._qdot is None:  # cannot happen: the reader refuses it while the source is measured
            return self._refuse('joint_states has no velocities (velocity.source: measured)')
        # The energy account takes the reported effort as it is (None: our last command).
        try:
            out = self.sampled.command(t, r.q, self._qdot, r.effort)
        except ValueError as exc:
            return self._refuse(str(exc))
        except FloatingPointError as exc:
            return self._internal(str(exc))
        for level, text in out.events:
            self._log_event(level, text)
        self._out = out
        return out.tau

    def _after_command(self, stamp_ns: int, r) -> None:
        self.sampled.after_command()  # beta_auto's beta_0, now that the command is out
        out = self._out
        if self.markers.period_ns:
            markers = self.markers.update(stamp_ns, r.q, self.controller.field,
                                          lambda: out.state.w)
            if markers is not None:
                self.markers_pub.publish(markers)
        # Without energy messages, beta against beta_0 (eq. 13) is still watched, at 10 Hz.
        if stamp_ns >= self._beta_check_ns:
            self._beta_check_ns = stamp_ns + BETA_CHECK_NS
            if not self._energy_listeners:
                ctrl = self.controller
                self._check_beta(ctrl.beta, ctrl.beta0(r.q, out.state))

    def _check_beta(self, beta: float, beta0: float) -> None:
        """
        Warn once when beta is below the largest beta_0 seen (eq. 13).

        Theorem 2 needs beta > beta_0(q) along the motion: say so once when beta is below the
        largest beta_0 seen (the law stays passive; p may then grow). With beta_auto, beta follows
        beta_0 where the arm is: it is judged against the beta_0 of this sample.
        """
        if math.isfinite(beta0):
            self.beta0_seen = max(self.beta0_seen, beta0)
        auto = self.sampled.beta_auto is not None and self.sampled.beta_auto.enabled
        below = beta < beta0 if auto else beta < self.beta0_seen
        if below and not self.beta_warned:
            self.beta_warned = True
            self.get_logger().warning(
                f'beta = {beta:g} is below beta_0 = {beta0 if auto else self.beta0_seen:.3g} '
                f'{"here" if auto else "seen along the motion"} (eq. 13): Theorem 2\'s '
                'convergence to the curves is no longer guaranteed'
            )

    def _distance(self, ctrl, q) -> float:
        if self._desired is None or self._desired.field is not ctrl.field:  # new field or model
            self._desired = DesiredDistance(ctrl.field, ctrl.model)
        return self._desired(q)

    def _publish_energy(self, stamp_ns, r):
        s, out, q, qdot = self.sampled, self._out, r.q, self._qdot
        ctrl, at = s.controller, out.state  # the sample's own state (the law: maybe the midpoint)
        e = ctrl.energies(q, qdot, at)
        auto = s.beta_auto is not None and s.beta_auto.enabled
        beta0 = s.beta0_last if auto else ctrl.beta0(q, at)  # auto: after_command took it
        self._check_beta(ctrl.beta, beta0)
        distance, prio = self._distance(ctrl, q), self.thread_priority
        self.energy.data = array(
            'd', _ENERGY_VALUES(stamp_ns, e, beta0, ctrl, out, s, q, qdot, distance, prio)
        )
        self.energy_pub.publish(self.energy)


def main(args=None):
    raise SystemExit(run(PassiveControllerNode, args, schema='passive_controller', doc=__doc__))


if __name__ == '__main__':
    main()
