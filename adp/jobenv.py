"""The job context of a process, read from SLURM's environment variables in one place.

Actors and the learner call :meth:`JobContext.from_env` once at start; outside SLURM every
field is None (restart count 0).  One table (:data:`SLURM_VARIABLES`) maps variables to fields.
The stop signals and the heap settling below are the other things every long-running process
of a job shares.
"""

from __future__ import annotations

import atexit
import dataclasses
import gc
import os
import signal
import threading
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any


def _int(name: str, text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"environment variable {name}={text!r} is not an integer") from None


def _cpus(name: str, text: str) -> int:
    # SLURM_CPUS_ON_NODE may read "2(x3)" on heterogeneous allocations; the count comes first.
    return _int(name, text.split("(", 1)[0])


@dataclass(frozen=True)
class JobContext:
    """Where this process runs: SLURM job, array task, node, CPUs and requeue count."""

    job_id: str | None = None
    array_job_id: str | None = None
    array_task_id: int | None = None
    array_task_count: int | None = None
    job_name: str | None = None
    node: str | None = None
    cpus: int | None = None
    restart_count: int = 0
    submit_dir: str | None = None
    partition: str | None = None

    @property
    def in_slurm(self) -> bool:
        return self.job_id is not None

    @property
    def label(self) -> str:
        """``<array job>_<task>`` for an array task, the job id otherwise, ``local`` outside SLURM."""
        if self.array_job_id is not None and self.array_task_id is not None:
            return f"{self.array_job_id}_{self.array_task_id}"
        return self.job_id if self.job_id is not None else "local"

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> JobContext:
        """Read the context from ``env`` (default ``os.environ``); bad numbers raise ValueError."""
        env = os.environ if env is None else env
        values: dict[str, object] = {}
        for name, (field, parse) in SLURM_VARIABLES.items():
            text = env.get(name)
            # Earlier table rows win: SLURM_CPUS_PER_TASK before SLURM_CPUS_ON_NODE.
            if text is None or text == "" or field in values:
                continue
            values[field] = parse(name, text) if parse else text
        return cls(**values)  # type: ignore[arg-type]

    def as_dict(self) -> dict[str, object]:
        """Plain data, e.g. for a heartbeat file."""
        return dataclasses.asdict(self)


SLURM_VARIABLES: dict[str, tuple[str, Callable[[str, str], int] | None]] = {
    "SLURM_JOB_ID": ("job_id", None),
    "SLURM_ARRAY_JOB_ID": ("array_job_id", None),
    "SLURM_ARRAY_TASK_ID": ("array_task_id", _int),
    "SLURM_ARRAY_TASK_COUNT": ("array_task_count", _int),
    "SLURM_JOB_NAME": ("job_name", None),
    "SLURMD_NODENAME": ("node", None),
    "SLURM_CPUS_PER_TASK": ("cpus", _int),
    "SLURM_CPUS_ON_NODE": ("cpus", _cpus),
    "SLURM_RESTART_COUNT": ("restart_count", _int),
    "SLURM_SUBMIT_DIR": ("submit_dir", None),
    "SLURM_JOB_PARTITION": ("partition", None),
}
"""SLURM variable -> (JobContext field, parser or None for a string), in priority order."""


STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGTERM, signal.SIGUSR1, signal.SIGUSR2)
"""The signals that ask a job's process to stop cleanly: SIGTERM (cancel, preemption) and the
time-limit signals ``slurm.signal`` may name (the job script passes them on)."""


def catch_stop_signals() -> list[int]:
    """Note STOP_SIGNALS from now on, before the seconds of heavy imports: SLURM may send its
    time-limit signal early, and the default action would kill the process.  The process
    stops at once if the returned list is not empty once its own handlers are installed."""
    caught: list[int] = []
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda signum, _frame: caught.append(signum))
    return caught


def ignore_stop_signals() -> None:
    """Ignore STOP_SIGNALS from now on: for a process whose command has returned and that is
    exiting.  Python's finalization puts the default action, termination, back for every signal
    that had a Python handler, and the job script passes each signal it gets on to its
    processes (SLURM's time-limit signal can follow a stop request within the second): a
    process that had stopped cleanly was then killed while exiting (exit 128 + signal), and
    its job recorded as failed.  An ignored signal stays ignored through the finalization.
    Outside the main thread, where handlers cannot be set, it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)


_EXITING_IGNORES = False
"""Whether this process is the ``adp`` program (:func:`exit_ignoring_stop_signals`): a command's
block of handled stop signals then ends in ignoring them, not in their default action."""


def exit_ignoring_stop_signals() -> None:
    """Called by the ``adp`` program before its command: a command whose stop signals are
    handled in a block (:func:`stop_signals_handled`, which wraps the whole command) has
    finished its work when the block ends, so a signal after it must not kill the process
    on its way out (see :func:`ignore_stop_signals`); the default action would be back
    between the block's end and the program's exit."""
    global _EXITING_IGNORES
    _EXITING_IGNORES = True


@contextmanager
def stop_signals_handled(handler: Callable[[int], None]) -> Iterator[None]:
    """``handler(signum)`` for STOP_SIGNALS during a block, the previous handlers restored
    after it (for commands that also run inside other programs, such as the tests), except
    that in the ``adp`` program a default action is replaced by ignoring the signal
    (:func:`exit_ignoring_stop_signals`).  Outside the main thread, where handlers cannot be
    set, it installs nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, lambda signum, _frame: handler(signum)) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, handler_to_restore(h))


def handler_to_restore(handler: Any) -> Any:
    """The handler to put back after a command's block of handled signals: ``handler``, except
    that in the ``adp`` program a default action becomes ignoring the signal
    (:func:`exit_ignoring_stop_signals`)."""
    if _EXITING_IGNORES and handler in (signal.SIG_DFL, None):
        return signal.SIG_IGN
    return handler


@contextmanager
def stop_signals_noted() -> Iterator[list[int]]:
    """catch_stop_signals for the duration of a block (see stop_signals_handled)."""
    caught: list[int] = []
    with stop_signals_handled(caught.append):
        yield caught


_UNFREEZE_AT_EXIT = False
"""Whether settle_heap has registered ``gc.unfreeze`` to run at exit."""


def settle_heap() -> None:
    """Collect once, then exempt every object alive now from the cyclic garbage collector.

    For a process that has built what it keeps for its life (imports, environment, policy)
    and now runs episodes: otherwise every full collection re-traverses those objects (some
    200,000 in an eval worker, torch's mostly), tens of milliseconds each, a few times a
    minute of episodes.  Objects made later are collected as usual; those alive now
    are never freed by the collector, only by reference counting, so call it once, after the
    setup, not per episode.

    At interpreter exit they are handed back to the collector (``gc.unfreeze``), so that the
    shutdown collection frees them as it would have: otherwise extension modules that check
    for leaks at shutdown report every object still alive (nanobind, in triton, which torchrl
    imports: pages of "nanobind: leaked ..." after a pytest run that had both)."""
    global _UNFREEZE_AT_EXIT
    gc.collect()
    gc.freeze()
    if not _UNFREEZE_AT_EXIT:
        atexit.register(gc.unfreeze)
        _UNFREEZE_AT_EXIT = True
