"""Failpoints: named places where the learner can be made to die (SIGKILL) for crash tests.

``ADP_FAILPOINT=name[:k]`` (names contain colons, e.g. ``ingest:after-save:3``) kills the process the k-th time (default first) it reaches
``failpoint(name)``.  Unset in normal runs, where a failpoint costs one dict lookup.
"""

from __future__ import annotations

import os
import signal

_hits: dict[str, int] = {}


def failpoint(name: str) -> None:
    spec = os.environ.get("ADP_FAILPOINT")
    if not spec:
        return
    target, _, nth = spec.rpartition(":")
    if not nth.isdigit():
        target, nth = spec, "1"
    if target != name:
        return
    _hits[name] = _hits.get(name, 0) + 1
    if _hits[name] >= int(nth):
        os.kill(os.getpid(), signal.SIGKILL)
