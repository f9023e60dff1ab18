"""
Read a recorded run back (ROS-free).

Reading a recorded run back (ROS-free: mcap + mcap_ros2): arrays of the state, commands and energy
topics, the parameters each node ran with, and the models rebuilt from them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import struct
import warnings

from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pinocchio as pin
import yaml

from . import cdr
from .mcap import message_definition, Recording, SEPARATOR
from ..control.passive import PassiveController
from ..model.robot import RobotModel
from ..params import build, scenario


class TruncatedRecording(UserWarning):
    pass


@dataclass
class Run:
    path: str
    messages: dict = field(default_factory=dict)  # topic -> list of (log_time_ns, decoded msg)
    types: dict = field(default_factory=dict)  # topic -> type name
    parameters: dict = field(default_factory=dict)  # node -> {name: value}
    urdf: dict = field(default_factory=dict)  # node -> the URDF text of its model, if recorded
    complete: bool = True
    problem: str = ''
    mismatched: dict = field(default_factory=dict)  # topic -> how its schema is not the type

    # -- arrays
    def joint_states(self, topic: str = '/joint_states'):
        """Return (t, q, qdot, effort, names) of a JointState topic (qdot empty if not sent)."""
        msgs = [m for _, m in self.messages.get(topic, [])]
        t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs])
        names = list(msgs[0].name) if msgs else []
        q = np.array([list(m.position) for m in msgs])
        qdot = np.array([list(m.velocity) for m in msgs])
        effort = np.array([list(m.effort) for m in msgs])
        return t, q, qdot, effort, names

    def true_states(self):
        """Return the plant's states: robot_sim/true_state if sensing was on, else joint_states."""
        if self.messages.get('/robot_sim/true_state'):
            return self.joint_states('/robot_sim/true_state')
        return self.joint_states()

    @property
    def controller_node(self) -> str:
        """Return the run's controller node: passive_controller, pvfc_controller, ..."""
        for node in ('pvfc_controller', 'passive_ds_controller'):
            if f'/{node}/energy' in self.messages or (
                node in self.parameters and 'passive_controller' not in self.parameters
            ):
                return node
        return 'passive_controller'

    def energy(self):
        return self.labelled(f'/{self.controller_node}/energy')

    def contact(self):
        """Return the robot_sim/contact topic of a run with boxes as {field: array}, else {}."""
        return self.labelled('/robot_sim/contact')

    def labelled(self, topic: str) -> dict:
        """Return a self-describing Float64MultiArray topic as {field: array} ({}: none)."""
        msgs = [m for _, m in self.messages.get(topic, [])]
        if not msgs:
            return {}
        labels = msgs[0].layout.dim[0].label.split(',')
        data = np.array([list(m.data) for m in msgs])
        return {name: data[:, i] for i, name in enumerate(labels)}

    def commands(self):
        return np.array(
            [list(m.data) for _, m in self.messages.get('/effort_controller/commands', [])]
        )

    # -- models from the recorded parameters
    def _model_parameters(self, node: str) -> dict:
        """Return a node's recorded parameters, its model from the recorded URDF text if any."""
        p = dict(self.parameters.get(node, {}))
        if node in self.urdf:
            p['model.robot_description'], p['model.urdf'] = self.urdf[node], ''
        return p

    @property
    def analysis(self) -> dict:
        """Return the scenario's analysis section (``settle``, ...) as recorded, if it is valid."""
        section = self.parameters.get('analysis', {})
        why = scenario.check_analysis(section)
        if why:  # a recording made before the check, or edited: its defaults, and say so
            warnings.warn(f'{self.path}: {why}; the defaults are used', UserWarning)
            return {}
        return section

    def controller_parameters(self) -> dict:
        """Return the controller node's parameters as recorded (its model's resolved)."""
        return self._model_parameters(self.controller_node)

    def plant_model(self) -> RobotModel:
        return build.model(self._model_parameters('robot_sim'))

    def controller(self, model: RobotModel | None = None) -> PassiveController:
        """
        Build the controller as configured at the start (its own model unless ``model``).

        For a pvfc_controller or passive_ds_controller run: the paper's law on the same field and
        model, for the analysis (energies, the angle to w).
        """
        p = self._model_parameters(self.controller_node)
        if self.controller_node != 'passive_controller':
            from ..params import schema as parameter_schema

            ours = parameter_schema.node_schema('passive_controller')
            p = {k: v for k, v in p.items() if k in ours}
        return build.controller(p, metric=model)

    def configuration(self) -> str:
        """One line for titles: the controller, its loop, the model (as recorded)."""
        sim, node = self.parameters.get('robot_sim', {}), self.controller_node
        ctrl = self.parameters.get(node, {})
        if node == 'pvfc_controller':
            law = f'PVFC, {ctrl.get("flywheel_update", "?")} update'
        elif node == 'passive_ds_controller':
            law = (f'passive DS, λ₁ = {ctrl.get("ds.lambda1", 20.0):g}, '
                   f'λ₂ = {ctrl.get("ds.lambda2", 20.0):g} N s/m, tank '
                   f'{ctrl.get("ds.tank_initial", 1.0):g} J (≤ {ctrl.get("ds.tank_max", 2.0):g})')
        else:
            mode = 'energy mode' if ctrl.get('energy_correction.enabled') else 'plain hold'
            law = f'ours, β = {ctrl.get("beta", "?"):g}, {mode}'
            if ctrl.get('beta_auto.enabled'):
                law = (f'ours, β auto ({1 + ctrl.get("beta_auto.margin", 2.0):g} β₀, '
                       f'≥ {ctrl.get("beta_auto.min", 1.0):g}), {mode}')
            if ctrl.get('speed.target'):
                unit = 'J' if ctrl.get('speed.quantity', 'kinetic') == 'kinetic' else 'm/s'
                law += f', speed {ctrl["speed.target"]:.4g} {unit}'
            if ctrl.get('damping.gain'):
                law += f', damped d = {ctrl["damping.gain"]:g}/s ({ctrl.get("damping.space")})'
            if ctrl.get('limits.margin'):
                law += (f', barrier {ctrl["limits.margin"]:g} rad, '
                        f'{ctrl.get("limits.stiffness", 100.0):g} N m/rad')
        try:
            m = self.plant_model()
            robot = f'{m.model.name}, {m.n} joints' + (', gravity' if m.gravity_enabled else '')
        except (ValueError, FileNotFoundError, KeyError):  # no robot_sim parameters recorded
            robot = 'model not recorded'
        rate = sim.get('rate_hz')
        loop = f'{rate:g} Hz {sim.get("mode", "")}'.strip() if rate else 'rate not recorded'
        plant = [] if sim.get('plant.type', 'rk4') == 'rk4' else ['MuJoCo']
        for key, what in (('plant.joint_damping', 'damping'), ('plant.joint_friction', 'Coulomb')):
            if any(sim.get(key) or []):
                plant.append(f'{what} {", ".join(f"{x:g}" for x in sim[key])}')
        return ' · '.join([law, loop, robot] + ([', '.join(plant)] if plant else []))

    def pulses(self):
        """(start, duration) of each scripted disturbance pulse."""
        sim = self.parameters.get('robot_sim', {})
        return [(s, d) for s, d, _ in build.pulses_from_params(sim, self.plant_model().n)]


#: The decoder of a channel left out (its schema is not the type it is named).
_REFUSED = object()


def load(path: str) -> Run:
    """
    Read and decode every message of an MCAP file.

    A truncated or corrupt file gives what is readable, with a TruncatedRecording warning
    (run.complete False, run.problem the reason).
    """
    rec = Recording(str(path))
    run = Run(str(path), complete=rec.complete, problem=rec.problem)
    factory = DecoderFactory()
    decoders = {}
    for cid, ch in rec.channels.items():
        run.types[ch.topic] = rec.type_name(cid)
    bad = 0
    for m in rec.messages:
        # A damaged file may hold a message of an unknown channel, a schema that does not parse, or
        # bytes that do not decode: each such message is counted and left out, never a crash.
        try:
            dec = decoders.get(m.channel_id)
            if dec is None:
                ch = rec.channels[m.channel_id]
                schema = rec.schemas[ch.schema_id]
                why = _schema_mismatch(schema) if schema.name in cdr.DECODERS else None
                if why:  # read as the analysis expects it would mislead; say it, leave it out
                    run.mismatched[ch.topic] = why
                    dec = decoders[m.channel_id] = _REFUSED
                else:
                    dec = decoders[m.channel_id] = _decoder(factory, ch, schema)
            if dec is _REFUSED:
                continue
            if dec is None:
                raise LookupError('no decoder')
            run.messages.setdefault(rec.topic(m.channel_id), []).append((m.log_time, dec(m.data)))
        except Exception:  # noqa: BLE001 - whatever the decoder raises on bytes it cannot read
            bad += 1
    for topic, why in run.mismatched.items():
        run.problem = (run.problem + '; ' if run.problem else '') + f'{topic}: {why}'
    if bad:
        run.complete = False
        run.problem = (
            run.problem + '; ' if run.problem else ''
        ) + f'{bad} message(s) could not be decoded'
    _read_metadata(run, rec)
    if not rec.complete or not run.complete:
        warnings.warn(
            f'{path}: recording is truncated or corrupt ({run.problem}); using the '
            f'{len(rec.messages) - bad} readable messages',
            TruncatedRecording,
        )
    return run


def definition_fields(text: str) -> list:
    """Return the (type, name) fields of a ros2msg definition's own message (not its constants)."""
    own = text.split(SEPARATOR)[0]
    out = []
    for line in own.splitlines():
        line = line.split('#', 1)[0].strip()
        parts = line.split()
        if len(parts) >= 2 and '=' not in parts[1]:
            out.append((parts[0], parts[1]))
    return out


def _schema_mismatch(schema) -> str | None:
    """Say how a channel's schema differs from the type this package reads it as, or None."""
    try:
        expected = definition_fields(message_definition(schema.name))
    except (OSError, LookupError):
        return None  # a type the analysis does not read: decoded as the file defines it
    try:
        got = definition_fields(schema.data.decode())
    except UnicodeDecodeError:
        got = None
    if got == expected:
        return None

    def show(fields):
        return 'unreadable' if fields is None else ', '.join(f'{t} {n}' for t, n in fields)
    return f'its schema defines {schema.name} as ({show(got)}), not as ROS does ({show(expected)})'


def _decoder(factory, channel, schema):
    """
    Return the decoder of a channel's messages.

    cdr's where the schema is the one this package records (the same definition text),
    mcap_ros2's dynamic one otherwise.
    """
    fast = cdr.decoder(schema.name) if channel.message_encoding == 'cdr' else None
    if fast is not None:
        try:
            same = schema.data.decode() == message_definition(schema.name)
        except (OSError, LookupError, UnicodeDecodeError):
            same = False
        if same:
            dynamic = None

            def decode(data):
                nonlocal dynamic
                try:
                    return fast(data)
                except (ValueError, struct.error, UnicodeDecodeError):
                    if dynamic is None:  # e.g. big-endian CDR: the dynamic decoder reads it
                        dynamic = factory.decoder_for(channel.message_encoding, schema)
                    return dynamic(data)
            return decode
    return factory.decoder_for(channel.message_encoding, schema)


def _read_metadata(run: Run, rec: Recording) -> None:
    """
    Read the nodes' parameters and the models' URDF text from the metadata records.

    A value that no longer parses (a damaged file: metadata records carry no CRC of their own) is
    left out and said in run.problem, never a crash.
    """
    bad = []
    for name, data in rec.metadata.items():
        if name.startswith('parameters/'):
            values = {}
            for k, v in data.items():
                try:
                    values[k] = yaml.safe_load(v)
                except yaml.YAMLError:
                    bad.append(f'{name}:{k}')
            run.parameters[name.split('/', 1)[1]] = values
        elif name.startswith('urdf/') and 'text' in data:
            try:  # damaged text would fail later, in the analysis: leave it out now
                pin.buildModelFromXML(data['text'])
            except (RuntimeError, ValueError):
                bad.append(name)
                continue
            run.urdf[name.split('/', 1)[1]] = data['text']
    if bad:
        run.complete = False
        run.problem = (run.problem + '; ' if run.problem else '') + (
            f'{len(bad)} metadata value(s) could not be read ({", ".join(bad[:3])})'
        )
