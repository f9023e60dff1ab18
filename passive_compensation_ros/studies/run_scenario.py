"""
run_scenario: the main job, one scenario YAML run through the nodes.

robot_sim + passive_controller + mcap_recorder in one process, in lockstep (as fast as the loop
allows), for one scenario YAML; writes runs/<scenario>/run.mcap, the figures and metrics.json, and
prints a metrics summary.

  run_scenario config/fig6_lines.yaml [--out runs/fig6_lines] [--force] [--rate-hz 1000]
               [--duration 20] [--set passive_controller:energy_correction.enabled=false]
               [--controller pvfc_controller|passive_ds_controller]
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import json
import os
import random
import sys
import time

from rclpy.parameter import Parameter
import yaml

from . import live_path
from .batch import exit_code, free_folder, positive_number, RunFailed
from ..analysis import metrics
from ..analysis.figures import plot as plot_figures
from ..nodes.parameters import ConfigError, parameters_from_dict
from ..nodes.runtime import frozen_heap, isolated_graph, stop_signals
from ..params import build, scenario
from ..recording import runs


def _spin_until(executor, predicate, timeout):
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            return False
        executor.spin_once(timeout_sec=0.01)
    return True


def run(
    config: str,
    out_dir: str | None = None,
    rate_hz: float | None = None,
    duration: float | None = None,
    domain_id: int | None = None,
    figures: bool = True,
    quiet: bool = False,
    overrides: dict | None = None,
    stop: list | None = None,
    controller: str = 'passive_controller',
) -> dict:
    """
    Run one scenario; ``overrides`` = {node: {parameter: value}} on top of the YAML.

    ``stop``: a list a signal handler appends to (common.stop_signals): the run ends early, its
    recording complete, without metrics or figures. ``controller``: or 'pvfc_controller' or
    'passive_ds_controller' (model and field from the passive_controller section, the rest its
    own).
    """
    stop = [] if stop is None else stop
    from ..nodes.robot_sim import RobotSim

    name, sim_p, ctl_p = _node_parameters(config, overrides, rate_hz, duration, controller)
    out_dir = out_dir or os.path.join('runs', name)
    os.makedirs(out_dir, exist_ok=True)
    bag_path = os.path.join(out_dir, 'run.mcap')
    with contextlib.suppress(FileNotFoundError):
        os.remove(bag_path)
    domain_id = _own_graph(domain_id)
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    with isolated_graph(domain_id) as (ctx, executor, nodes):
        rec = _start_controller_and_recorder(
            ctx, executor, nodes, controller, ctl_p, bag_path, stop
        )
        _record_run_metadata(rec, config, sim_p, ctl_p, controller)
        if stop:
            say(f'{name}: {stop[0]} before the run started; {bag_path} is complete and empty')
            return {'stopped': stop[0], 't': 0.0, 'path': bag_path}
        # The recorder subscribes to joint_states and /clock, and its sim-time clock to /clock too.
        waits = [Parameter(f'wait_for{x}_subscribers', value=2) for x in ('', '_clock')]
        sim = RobotSim(context=ctx, parameter_overrides=parameters_from_dict(sim_p) + waits)
        nodes.append(sim)
        executor.add_node(sim)
        t_wall = time.monotonic()
        tick = live_path.publisher(rec, config, controller, ctl_p)
        with frozen_heap():
            _spin_loop(executor, sim, say, name, sim_p, t_wall, stop, tick)
        wall = time.monotonic() - t_wall
        _close_recording(executor, sim, rec, stop, say, controller)
    if stop:
        t = sim.k / sim.rate_hz
        n = rec.bag.count
        say(f'{name}: {stop[0]} at t = {t:.3f} s: stopped; {bag_path} is complete ({n} messages)')
        return {'stopped': stop[0], 't': t, 'path': bag_path}
    if sim.failed:
        raise RunFailed(f'robot_sim {sim.failed}; the recording up to then is {bag_path}')
    return _report(bag_path, out_dir, name, sim, wall, figures, say, rec.bag.count)


def _node_parameters(config, overrides, rate_hz, duration, controller='passive_controller'):
    """Return (scenario name, robot_sim parameters, the controller's parameters) of a run."""
    params = scenario.load(config)
    _check_sections(config, params)
    why = scenario.check_analysis(params.get(ANALYSIS, {})) or live_path.check(
        params.get(live_path.SECTION))
    if why:  # before the run: a bad section used to fail after it, with no metrics
        raise ConfigError(f'{config}: {why}')
    for node, values in (overrides or {}).items():
        if node not in RUN_NODES:
            raise ConfigError(f"--set: unknown node '{node}' ({', '.join(RUN_NODES)})")
        params.setdefault(node, {}).update(values)
    name = os.path.splitext(os.path.basename(config))[0]
    sim_p = dict(params.get('robot_sim', {}))
    sim_p['mode'] = 'lockstep'
    if rate_hz is not None:
        sim_p['rate_hz'] = float(rate_hz)
    if duration is not None:
        sim_p['duration'] = float(duration)
    ctl_p = dict(params.get('passive_controller', {}))
    # The controller learns the period from the stamps; told it, it corrects the very first
    # command too.
    period = 1.0 / float(sim_p.get('rate_hz', 1000.0))
    if controller in ('pvfc_controller', 'passive_ds_controller'):
        from ..params import schema as parameter_schema

        shared = parameter_schema.node_schema(controller)
        ctl_p = {k: v for k, v in ctl_p.items() if k in shared}  # model, field, limits
        ctl_p.update(params.get(controller, {}))
        if controller == 'pvfc_controller':
            ctl_p.setdefault('period', period)
    elif controller == 'passive_controller':
        ctl_p.setdefault('energy_correction.period', period)
    else:
        raise ConfigError(f"unknown controller '{controller}' ({', '.join(CONTROLLERS)})")
    if not sim_p.get('duration', 0) > 0:
        raise ConfigError(f'{config}: robot_sim.duration must be > 0 for a run')
    return name, sim_p, ctl_p


def _start_controller_and_recorder(ctx, executor, nodes, controller, ctl_p, bag_path, stop):
    """Start the controller and the recorder; return the recorder once it hears both."""
    from ..nodes.mcap_recorder import McapRecorder

    if controller == 'pvfc_controller':
        from ..nodes.pvfc_controller import PVFCControllerNode as Controller
    elif controller == 'passive_ds_controller':
        from ..nodes.passive_ds_controller import PassiveDSControllerNode as Controller
    else:
        from ..nodes.passive_controller import PassiveControllerNode as Controller
    ctl = Controller(context=ctx, parameter_overrides=parameters_from_dict(ctl_p))
    rec = McapRecorder(
        context=ctx,
        parameter_overrides=[
            Parameter('path', value=bag_path),
            Parameter('use_sim_time', value=True),
            Parameter('topics', value=_recorded_topics(controller)),
            Parameter('record_parameters_of', value=['robot_sim', controller]),
        ],
    )
    nodes += [ctl, rec]
    for n in nodes:
        executor.add_node(n)
    topics = ['effort_controller/commands', f'{controller}/energy']
    if not _spin_until(executor, lambda: stop or rec.ready(topics), 20):
        raise RunFailed(
            "the recorder did not match the controller's topics within 20 s"
            + (f': {rec.problems}' if rec.problems else '')
        )
    return rec


def _record_run_metadata(rec, config, sim_p, ctl_p, controller) -> None:
    """
    Record the scenario's analysis section and the URDF text of each node's model.

    With the URDF in the recording, plot_run and the analysis rebuild the models without the
    file (another machine, a moved package).
    """
    analysis_p = scenario.load(config).get(ANALYSIS, {})
    values = {k: yaml.safe_dump(v, default_flow_style=True).strip() for k, v in analysis_p.items()}
    rec.bag.metadata(f'parameters/{ANALYSIS}', values)
    for node, p in (('robot_sim', sim_p), (controller, ctl_p)):
        urdf = p.get('model.urdf', '')
        if urdf:
            with open(build.urdf_file(urdf)) as f:
                rec.bag.metadata(f'urdf/{node}', {'text': f.read()})


def _recorded_topics(controller: str) -> list:
    """Return the recorder's default topics with the run's controller's energy topic."""
    from ..params import schema as parameter_schema

    topics = parameter_schema.defaults('mcap_recorder')['topics']
    return [f'{controller}/energy' if t == 'passive_controller/energy' else t for t in topics]


def _close_recording(executor, sim, rec, stop, say, controller):
    """Let the recorder take the last messages and the nodes' parameters, then close the file."""
    n_states = sim.k + 1
    topics = ('/joint_states', '/effort_controller/commands', f'/{controller}/energy')

    def complete():
        return all(rec.bag.messages_on(t) >= n_states for t in topics) and {
            controller,
            'robot_sim',
        } <= rec.parameters_recorded

    if stop:
        _spin_until(executor, lambda: False, 0.2)  # the messages on their way, then close
    elif not sim.failed and not _spin_until(executor, complete, 10):
        say('  warning: the recording may lack the last messages or the parameters')
    rec.close()


def _report(bag_path, out_dir, name, sim, wall, figures, say, count) -> dict:
    """Write metrics.json and the figures of a finished run; print them; return the metrics."""
    run_ = runs.load(bag_path)
    s = metrics.series(run_)
    m = metrics.metrics(run_, s)
    m['wall_time_s'] = wall
    m['real_time_factor'] = (sim.k / sim.rate_hz) / wall
    m['steps_per_second'] = sim.k / wall
    m['rate_hz'] = sim.rate_hz
    m['lockstep_timeouts'] = sim.stats['timeouts']
    path = os.path.join(out_dir, 'metrics.json')
    try:
        with open(path, 'w') as f:
            json.dump(m, f, indent=2)
    except OSError as exc:  # a full disk: name the file (the bare error named none)
        raise OSError(f'cannot write {path}: {exc.strerror or exc}') from None
    paths = plot_figures(run_, out_dir, name, s)[0] if figures else []
    say(f'{name}: {bag_path} ({os.path.getsize(bag_path) / 1e6:.1f} MB, {count} messages)')
    for p in paths:
        say(f'  figure {p}')
    say(metrics.format_metrics(m))
    return m


CONTROLLERS = ('passive_controller', 'pvfc_controller', 'passive_ds_controller')
RUN_NODES = ('robot_sim',) + CONTROLLERS
#: Not a node: what the metrics and figures measure (``settle``), recorded with the run.
ANALYSIS = 'analysis'


def _check_sections(config: str, params: dict) -> None:
    """
    Refuse node sections of the file that the run does not start.

    Every node section of the file must be one the run starts ('/**' applies to all of them, as
    in ROS): a misspelled one would otherwise be ignored and the run use the defaults.
    """
    wildcard = params.pop('**', None)
    for node in params:
        if node not in RUN_NODES + (ANALYSIS, live_path.SECTION):
            near = difflib.get_close_matches(node, RUN_NODES, n=1)
            raise ConfigError(
                f"{config}: node section '{node}' is not a node of the run "
                f'({", ".join(RUN_NODES)})' + (f"; did you mean '{near[0]}'?" if near else '')
            )
    if wildcard:
        for node in RUN_NODES:
            params[node] = dict(wildcard, **params.get(node, {}))


def _own_graph(domain_id):
    """
    Return the run's domain id: our own graph, with localhost-only discovery.

    ROS_DOMAIN_ID or --domain-id give it, else a random one: concurrent runs and other ROS
    graphs never cross-talk.
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if domain_id is None:
        domain_id = int(os.environ.get('ROS_DOMAIN_ID') or random.randint(120, 230))
    return domain_id


def _spin_loop(executor, sim, say, name, sim_p, t_wall, stop, tick=None):
    """Spin until the sim's duration is reached (or a stop signal); a progress line every 2 s."""
    last_report = t_wall
    total = sim.steps_total
    while not sim.finished.done() and not stop:
        executor.spin_once(timeout_sec=0.05)
        if tick is not None:
            tick(sim.k / sim.rate_hz)
        now = time.monotonic()
        if now - last_report > 2.0:
            last_report = now
            say(
                f'  {name}: t = {sim.k / sim.rate_hz:6.2f} / {sim_p["duration"]:g} s '
                f'({100 * sim.k / total:3.0f}%, {sim.k / sim.rate_hz / (now - t_wall):.1f}x real '
                'time)'
            )
        if sim.stats['timeouts'] > 10:
            raise RunFailed('the loop is not closing (more than 10 lockstep timeouts)')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='run_scenario',
        description=__doc__,
        allow_abbrev=False,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument('config', nargs='+', help='scenario YAML file(s), e.g. config/fig6_lines.yaml')
    ap.add_argument('--out', help='output folder (default runs/<scenario>; one scenario only)')
    ap.add_argument(
        '--force',
        action='store_true',
        help="overwrite the output folder's run (default: a new numbered folder next to it)",
    )
    ap.add_argument('--rate-hz', type=positive_number, help='override robot_sim.rate_hz')
    ap.add_argument('--duration', type=positive_number, help='override robot_sim.duration [s]')
    ap.add_argument(
        '--domain-id', type=int, help='ROS domain id of the run (default: ROS_DOMAIN_ID or random)'
    )
    ap.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='NODE:NAME=VALUE',
        help='override a parameter, e.g. passive_controller:energy_correction.enabled=false',
    )
    ap.add_argument(
        '--controller',
        choices=CONTROLLERS,
        default='passive_controller',
        help='the controller node of the run (pvfc_controller: the Li-Horowitz baseline; '
             'passive_ds_controller: Kronander-Billard passive DS, task-space fields only)',
    )
    ap.add_argument('--no-figures', action='store_true')
    a = ap.parse_args(argv)
    overrides = {}
    for item in a.set:
        node, sep, rest = item.partition(':')
        name, eq, text = rest.partition('=')
        if not (sep and eq and name):
            ap.error(f'--set {item!r}: expected NODE:NAME=VALUE')
        overrides.setdefault(node, {})[name] = yaml.safe_load(text)
    if a.out and len(a.config) > 1:
        ap.error('--out takes one scenario')
    with stop_signals() as stop:  # SIGINT/SIGTERM: finish the file, exit 0
        return _run_all(a, overrides, stop)


def _run_all(a, overrides, stop) -> int:
    for cfg in a.config:
        if stop:
            break
        out = a.out or os.path.join('runs', os.path.splitext(os.path.basename(cfg))[0])
        try:  # a bad file is said before any folder is chosen
            _node_parameters(cfg, overrides, a.rate_hz, a.duration, a.controller)
        except (ConfigError, scenario.ScenarioError) as exc:
            print(f'[ERROR] {exc}', file=sys.stderr)
            return 2
        if not a.force:
            free = free_folder(out)
            if free != out:
                print(
                    f'{out} holds a run already: writing {free} (--force overwrites)', flush=True
                )
                out = free
        rc = exit_code(
            lambda cfg=cfg, out=out: run(
                cfg, out, a.rate_hz, a.duration, a.domain_id, not a.no_figures,
                overrides=overrides, stop=stop, controller=a.controller,
            )
        )
        if rc:
            return rc
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
