"""
One run of a study: a point's parameters through the offline loop or the ROS loop; a row.

A row never raises: a run that fails is a row with ``status: error`` and the reason, so a study
with a bad corner still ends with every point accounted for.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
import traceback

import yaml

from ... import __version__
from ...locks import try_claim

#: robot_sim's lockstep timing parameters: the offline loop's channel when any is set.
CHANNEL = ('command_delay', 'late_probability', 'late_burst', 'late_seed')


def offline(params: dict, timeout: float | None = None) -> dict:
    """
    Run the sampled loop in this process, without DDS; return the metrics.

    The same RK4, law and lockstep timing as robot_sim and passive_controller in lockstep
    (studies.reference.scenario_sampled, equal to the ROS loop to rounding).
    """
    from ..reference import scenario_sampled

    sim = params.get('robot_sim', {})
    ctl = params.get('passive_controller', {})
    channel = {k: sim[k] for k in CHANNEL if k in sim}
    if not (channel.get('command_delay') or channel.get('late_probability')):
        channel = None  # no timing to simulate: the plain lockstep loop
    plant = {k: v for k, v in sim.items() if k.startswith('plant.') or k == 'substeps'}
    deadline = time.perf_counter() + timeout if timeout else None
    m, *_ = scenario_sampled(
        params, sim.get('rate_hz'), correction=bool(ctl.get('energy_correction.enabled', True)),
        channel=channel, plant=plant, deadline=deadline,
    )
    return m


#: The DDS domains of the ROS loop's runs: Fast DDS's valid ones on Linux above the 0..101 a user
#: or a test session uses. Each run holds one with a lock file: runs on one machine, from any
#: number of workers, never hear each other.
DOMAINS = range(215, 233)


@contextlib.contextmanager
def _domain():
    """Hold a free domain of DOMAINS for one run (waiting if every one is in use)."""
    while (held := try_claim('passive_compensation_ros-study', DOMAINS, os.getpid())) is None:
        time.sleep(0.2)
    domain, lock = held
    try:
        yield domain
    finally:
        lock.close()


def ros(params: dict, timeout: float | None = None, controller: str = 'passive_controller',
        keep: str | None = None, measure: str = '') -> dict:
    """
    Run the nodes (run_scenario, a process of its own) and return the metrics.

    Its own DDS domain (_domain) and localhost discovery; the metrics are those run_scenario
    writes to metrics.json, and ``measure``'s ('module:function', called with the recording's
    path) over them. ``keep``: the run's folder, kept (else a temporary one).
    """
    import json

    with tempfile.TemporaryDirectory(prefix='pcr-study-') as tmp, _domain() as domain:
        cfg = os.path.join(tmp, 'scenario.yaml')
        with open(cfg, 'w', encoding='utf-8') as f:
            yaml.safe_dump({node: {'ros__parameters': values} for node, values in params.items()},
                           f)
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        out_dir = keep or os.path.join(tmp, 'run')
        out = subprocess.run(
            [sys.executable, '-m', 'passive_compensation_ros.studies.run_scenario', cfg,
             '--out', out_dir, '--force', '--no-figures', '--domain-id', str(domain),
             '--controller', controller],
            capture_output=True, text=True, env=env, timeout=timeout,
        )
        if out.returncode != 0:
            text = (out.stderr or out.stdout).strip()
            raise RuntimeError(text.splitlines()[-1] if text else
                               f'run_scenario exited with {out.returncode}')
        with open(os.path.join(out_dir, 'metrics.json'), encoding='utf-8') as f:
            m = json.load(f)
        if measure:
            m.update(_function(measure)(os.path.join(out_dir, 'run.mcap')))
        return m


def _function(name: str):
    import importlib

    module, _, function = name.partition(':')
    return getattr(importlib.import_module(module), function)


def row(study, point: dict, keep: str | None = None) -> dict:
    """Run one point of a study (``keep``: its ros run's folder); return its row, always."""
    t0 = time.perf_counter()
    out = {**{k: v for k, v in point.items() if k != 'seed'}, 'seed': int(point.get('seed', 0)),
           'run_key': study.run_key(point), 'status': 'ok', 'error': '',
           'version': __version__, 'git': GIT}
    try:
        params = study.parameters(point)
        if study.loop == 'offline':
            m = offline(params, study.timeout)
        else:
            m = ros(params, study.timeout, study.controller(point), keep, study.measure)
            if keep:
                out['recording'] = os.path.join(keep, 'run.mcap')
        for k, v in m.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                out[k] = float(v)
        missing = [k for k in study.metrics if k not in out]
        if missing:
            raise KeyError(f'the run gave no metric {", ".join(missing)} (it gave '
                           f'{", ".join(sorted(k for k in m if isinstance(m[k], float)))})')
    except (TimeoutError, subprocess.TimeoutExpired):
        out.update(status='timeout', error=f'longer than the time limit ({study.timeout:g} s)')
    except Exception as exc:  # noqa: BLE001 - any failure is this row's, not the study's
        out.update(status='error', error=f'{type(exc).__name__}: {exc}'[:500])
        out['traceback'] = traceback.format_exc(limit=6)[-2000:]
    out['wall_s'] = time.perf_counter() - t0
    return out


def _git_hash() -> str:
    """Return the source tree's commit ('' when not a git checkout, e.g. a ROS install)."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        r = subprocess.run(['git', 'rev-parse', '--short=12', 'HEAD'], cwd=here,
                           capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return ''
    return r.stdout.strip() if r.returncode == 0 else ''


GIT = _git_hash()
