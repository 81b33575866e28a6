"""What the one-core benchmarks share: one thread in every numeric library, and the pinning.

Import it before numpy or torch (``import one_core`` first: the scripts run from this folder,
so it is on the path); the thread variables only take effect before those libraries load
their thread pools.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def pin_one_core(cpu: int | None) -> int | None:
    """Pin this process to one core (the last allowed one by default); None if not possible."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    allowed = sorted(os.sched_getaffinity(0))
    core = allowed[-1] if cpu is None else cpu
    os.sched_setaffinity(0, {core})
    return core
