"""Run a snippet as a machine without numba runs it: NUMBA_DISABLE_JIT, in a subprocess."""

import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

_PRELUDE = """
import json, sys
import numpy as np
from passive_compensation_ros.fields import kernels
assert kernels.COMPILED is False or __import__('numba').config.DISABLE_JIT
sys.path.insert(0, sys.argv[1])
"""


def run_uncompiled(code: str):
    """Return what ``code`` leaves in ``out``, as JSON, run with every kernel as plain Python."""
    env = dict(os.environ, NUMBA_DISABLE_JIT='1')
    run = subprocess.run(
        [sys.executable, '-c', _PRELUDE + code + '\nprint(json.dumps(out))', HERE], env=env,
        capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout.strip().splitlines()[-1])
