"""The project's one import of pybullet, without the banner its C module prints.

pybullet's module initialisation writes ``pybullet build time: <date> <time>`` to the C-level
stderr (file descriptor 2) of every process that imports it: the parent of ``adp eval`` and
each of its workers, every actor.  The line says nothing about the run, so this module imports
pybullet with descriptor 2 pointed at a temporary file, then writes back to the real stderr
everything the import wrote except that line: a warning or an error of the import still shows
(and an import that fails still raises).  The rest of the project imports pybullet from here,
``from adp.sim.bullet import pybullet as p``; tests/test_quickstart.py checks that no other file
imports it.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

BANNER = b"pybullet build time:"
"""Start of the line pybullet prints when imported."""


@contextmanager
def _banner_dropped() -> Iterator[None]:
    """Run the block with fd 2 captured, then pass on what it wrote, minus pybullet's banner."""
    if "pybullet" in sys.modules:  # imported already: nothing will be printed
        yield
        return
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to keep clean
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        if sys.stderr is not None:
            sys.stderr.flush()
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            if sys.stderr is not None:
                sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines = tmp.read().splitlines(keepends=True)
            kept = b"".join(line for line in lines if not line.startswith(BANNER))
            if kept:
                os.write(2, kept)


with _banner_dropped():
    import pybullet

__all__ = ["pybullet"]
