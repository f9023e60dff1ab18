"""
One of several numbered resources, held with a lock file (ROS-free; the ground floor).

Processes on one machine that each need their own DDS domain (test sessions, a study's runs) take
one with flock on <tmp>/<prefix>-<number>.lock: held while the file is open, given back when it is
closed or the process ends, whatever way it ends.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile


def try_claim(prefix: str, numbers, seed: int):
    """Return (number, open lock file) of the first free one in a seeded order, or None."""
    order = list(numbers)
    random.Random(seed).shuffle(order)
    for n in order:
        f = open(os.path.join(tempfile.gettempdir(), f'{prefix}-{n}.lock'), 'w')
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        return n, f
    return None
