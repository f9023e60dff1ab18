"""
Shared fixtures.

DDS isolation: every test session gets its own domain id and localhost-only
discovery, so runs on the same machine (or network) never see each other.
"""

import os
import pathlib

import numpy as np
from passive_compensation_ros.locks import try_claim
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
#: Domain ids a test session may use: 0-101 and 215-232 are the valid Fast DDS domains on Linux;
#: stay in 1..100, away from 0 (the default).
DOMAINS = range(1, 101)
_claimed = []  # (domain, lock file) this session holds, open until released or the exit


def claim_domain() -> int:
    """
    Return a DDS domain id no other test session on this machine uses, and keep it till the end.

    Two sessions at once (two checkouts, a CI run beside a developer's) must not hear each other:
    each domain is claimed with a lock file, held until this process exits.
    """
    held = try_claim('passive_compensation_ros-dds', DOMAINS,
                     os.getpid() ^ int.from_bytes(os.urandom(4), 'little'))
    if held is None:
        raise RuntimeError(f'every DDS domain in {DOMAINS} is held by another test session')
    _claimed.append(held)
    return held[0]


def release_domain(domain: int) -> None:
    """Give back a domain claim_domain() returned (its lock file is closed)."""
    for item in list(_claimed):
        if item[0] == domain:
            _claimed.remove(item)
            item[1].close()


if 'PCR_TEST_DOMAIN_ID' not in os.environ:
    os.environ['PCR_TEST_DOMAIN_ID'] = str(claim_domain())
os.environ['ROS_DOMAIN_ID'] = os.environ['PCR_TEST_DOMAIN_ID']


def pytest_sessionstart(session):
    """
    Compile the kernels once, before any test (fields/, control/ and energy_mode/kernels.py).

    On a clean checkout numba compiles them in ~6 s and caches them; without this the first test
    that builds a task curve, possibly a node in a subprocess with a deadline, would pay it.
    """
    from passive_compensation_ros import RobotModel, TaskCurveField
    from passive_compensation_ros.control import kernels
    from passive_compensation_ros.control.energy_mode import kernels as mode_kernels, ledger

    kernels.warm_up()
    mode_kernels.warm_up()
    ledger.warm_up()
    two = RobotModel.two_link()
    TaskCurveField.circle(two, [0.0, 1.2], 0.4).task_jacobian([0.0, 1.5])
    TaskCurveField(two, 'path', [0.0, 0.0], points=[0.3, 1.0, 0.0, 1.3, -0.3, 1.0],
                   closed=False, dimension=2).distance([0.0, 1.2])


# The paper-reproduction scenarios: q1 absolute, q2 relative, SI units.
FIG6_Q0 = np.array([-0.39082085365120567, 2.636232143305636])
FIG6_QDOT0 = np.array([-0.26619171407038844, -1.9939784398750986])
FIG7_Q0 = np.array([0.034321619544536386, 1.0121957614520958])
FIG7_QDOT0 = np.array([0.04689595420670214, 0.45674046827796966])


@pytest.fixture(autouse=True)
def _realtime_scheduling(request):
    """
    Run a wall-clock test (marked ``realtime``) as the nodes run by default: SCHED_FIFO 50.

    Its sim loop, executor and DDS threads live in this process, at the mercy of whatever else
    the machine runs: with two busy loops beside, the one-process loops of test_faults missed half
    their commands at normal priority. ros2_control's practice, and the nodes' default, is
    SCHED_FIFO 50 (docs/realtime.md); the test asks for it too, before it starts DDS (threads
    inherit it), and gives it back after. Where the kernel refuses (no rtprio for this user) the
    test runs at normal priority and says so in a warning.
    """
    if request.node.get_closest_marker('realtime') is None:
        yield
        return
    from passive_compensation_ros import realtime

    got = realtime.apply(50)
    if got.problems:
        import warnings

        warnings.warn(f'{request.node.name} runs without real-time scheduling: '
                      f'{"; ".join(got.problems)} ({realtime.FIX})', stacklevel=1)
    try:
        yield
    finally:
        for t in os.listdir('/proc/self/task') if got.priority else ():
            try:
                os.sched_setscheduler(int(t), os.SCHED_OTHER, os.sched_param(0))
            except OSError:  # a thread that ended meanwhile
                pass


@pytest.fixture
def rng():
    return np.random.default_rng(20041)


@pytest.fixture
def arm():
    from passive_compensation_ros import RobotModel

    return RobotModel.two_link()


@pytest.fixture(scope='session')
def fig6_recording(tmp_path_factory):
    """Run 0.5 s of Fig. 6 in lockstep through sim + controller + recorder (run_scenario)."""
    from passive_compensation_ros.studies import run_scenario

    out = tmp_path_factory.mktemp('fig6')
    # The loop must be the offline one (test_recording): a first answer slower than the default
    # lockstep_timeout (1 s) would step t_0 with zero torque instead. It came once under the whole
    # suite beside two busy loops, this fixture being its first run (everything cold).
    metrics = run_scenario.run(
        str(ROOT / 'config' / 'fig6_lines.yaml'),
        str(out),
        duration=0.5,
        domain_id=int(os.environ['ROS_DOMAIN_ID']),
        quiet=True,
        overrides={'robot_sim': {'lockstep_timeout': 30.0}},
    )
    return out / 'run.mcap', metrics


#: Fixtures that run the nodes: a test that uses one needs ROS, whatever its module.
ROS_FIXTURES = {'fig6_recording'}


def pytest_collection_modifyitems(items):
    for item in items:
        if ROS_FIXTURES & set(item.fixturenames):
            item.add_marker(pytest.mark.ros)
