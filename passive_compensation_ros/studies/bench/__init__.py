"""
Benchmarks: each figure a ratio against a baseline run side by side.

The baseline runs in the same process, so a figure means something on a noisy shared machine.

  python -m passive_compensation_ros.studies.bench [--only 1,2,3,4] [--steps N]
      [--realtime-seconds S]

  1  control-law cost: PassiveController.torque vs a plain impedance law -dU - D qdot, per DOF
  2  closed loop in lockstep, one process: sim + controller (+ recorder) vs the messaging ceiling
  3  real time across processes: robot_sim (realtime, 1 kHz) + passive_controller vs a bare echo
  4  energy accuracy vs rate: the Fig. 6 run (no push) in lockstep vs the continuous reference
  5  energy under delay and jitter: Fig. 6 and Fig. 7 (20 s, 1 kHz) through robot_sim's lockstep
     command_delay / late_probability / late_burst, the energy mode vs plain hold
  6  real time under load: Fig. 6 across processes (robot_sim realtime + passive_controller) at
     100 Hz, 500 Hz and 1 kHz while two busy loops keep both cores busy
  7  the PVFC baseline's law per call beside ours
  8  one plant step: our RK4 against MuJoCo's
  9  the deadline: the nodes' console scripts in realtime with their default scheduling and
     without, beside a recorder, an energy subscriber and two busy loops (deadline.py)
 10  the controller callback from the JointState to the command, against the period
 11  studies: one offline run against the plant step; a 200-run study on 1 and 2 Dask workers
 12  the energy mode's command per sample against the bare law at the same states
 13  the energy message's parts (the state, beta_0, the distance, the record) beside the command
"""

from __future__ import annotations

import argparse
import os

from . import callback, deadline
from .common import machine
from .energy import section_4, section_5
from .law import section_1, section_12, section_13, section_7
from .loop import section_2
from .plants import section_8
from .realtime import echo_main, section_3, section_6
from .scale import section_11


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='passive_compensation_ros.studies.bench',
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument('--only', default=','.join(map(str, SECTIONS)),
                    help='sections to run, e.g. 1,2')
    ap.add_argument('--steps', type=int, default=5000, help='section 2: steps per measurement')
    ap.add_argument(
        '--realtime-seconds', type=float, default=20.0, help='section 3: run length [s]'
    )
    ap.add_argument('--repeat', type=int, default=1, help='section 9: runs of each case')
    ap.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--echo-priority', type=int, default=0, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.echo:
        echo_main(a.echo_priority)
        return 0
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    only = {int(x) for x in a.only.split(',')}
    unknown = only - set(SECTIONS)
    if unknown:
        ap.error(f'--only: no section(s) {sorted(unknown)} (1 to {len(SECTIONS)})')
    print(
        f'machine: {machine()}; executor: {os.environ.get("PCR_EXECUTOR", "events")}', flush=True
    )
    for k in sorted(only):
        SECTIONS[k](a)
    return 0


SECTIONS = {
    1: section_1,
    2: section_2,
    3: section_3,
    4: section_4,
    5: section_5,
    6: section_6,
    7: section_7,
    8: section_8,
    9: deadline.section_9,
    10: callback.section_10,
    11: section_11,
    12: section_12,
    13: section_13,
}
