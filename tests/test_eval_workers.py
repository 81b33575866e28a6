"""The evaluation's worker processes (adp.evaluation.workers): every result, errors and deaths
named with their task, the stop signals outlived, and a pool that always ends its workers."""

from __future__ import annotations

import os
import signal
import time

import pytest

from adp.evaluation.workers import WorkerDied, WorkerPool

# The workers are spawned: what they run must be importable, hence module-level functions.
_state: dict[str, object] = {}


def _init(tag: str) -> None:
    _state["tag"] = tag


def _square(x: int) -> int:
    return x * x


def _tagged(x: int) -> tuple[object, int]:
    return _state["tag"], x


def _pid(_x: int) -> int:
    return os.getpid()


def _fail_on_3(x: int) -> int:
    if x == 3:
        raise ValueError(f"bad task {x}")
    return x


def _die_on_2(x: int) -> int:
    if x == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.2)  # so that task 2 is reached while the others are in flight
    return x


def _signalled(x: int) -> int:
    # SLURM signals every process of a cancelled job; the parent decides when a run stops.
    for s in (signal.SIGTERM, signal.SIGUSR1, signal.SIGUSR2, signal.SIGINT):
        os.kill(os.getpid(), s)
    time.sleep(0.05)
    return x


def _unpicklable(_x: int) -> object:
    return lambda: None


class _OddError(Exception):
    def __init__(self, code: int, why: str) -> None:
        super().__init__(f"{why} ({code})")  # pickles its message only: cannot be rebuilt


def _odd_failure(x: int) -> int:
    raise _OddError(x, "odd failure")


def test_every_result_comes_back_and_the_workers_exit_when_told() -> None:
    # Several pools in a row: multiprocessing.Pool with such workers (stop signals ignored)
    # hung now and then in its terminate; these are told to exit and do (exit code 0, not
    # killed).
    for _ in range(4):
        with WorkerPool(2, _init, ("t",), _square) as pool:
            got = sorted(pool.results(range(10)))
            procs = list(pool._workers)
        assert got == [x * x for x in range(10)]
        assert [w.process.exitcode for w in procs] == [0, 0]


def test_the_initializer_runs_in_each_worker() -> None:
    with WorkerPool(2, _init, ("hello",), _tagged) as pool:
        assert sorted(pool.results(range(4))) == [("hello", x) for x in range(4)]


def test_a_task_error_is_raised_with_its_task_and_the_worker_traceback() -> None:
    with pytest.raises(ValueError, match="bad task 3") as info:
        with WorkerPool(2, _init, ("t",), _fail_on_3) as pool:
            procs = list(pool._workers)
            list(pool.results(range(6)))
    note = "\n".join(getattr(info.value, "__notes__", []))
    assert "running 3" in note and "_fail_on_3" in note
    assert all(not w.process.is_alive() for w in procs)  # the pool killed the others


def test_a_worker_that_dies_is_reported_with_its_task() -> None:
    with pytest.raises(WorkerDied, match=r"died while running 2, exit code -9") as info:
        with WorkerPool(2, _init, ("t",), _die_on_2) as pool:
            procs = list(pool._workers)
            list(pool.results(range(6)))
    assert "pid" in str(info.value)
    assert all(not w.process.is_alive() for w in procs)


def test_a_result_that_does_not_pickle_is_an_error_not_a_hang() -> None:
    with pytest.raises(RuntimeError, match="outcome of 0 could not be sent back"):
        with WorkerPool(1, _init, ("t",), _unpicklable) as pool:
            list(pool.results([0]))


def test_an_exception_that_does_not_unpickle_comes_back_as_its_text() -> None:
    with pytest.raises(RuntimeError, match=r"_OddError: odd failure \(7\)"):
        with WorkerPool(1, _init, ("t",), _odd_failure) as pool:
            list(pool.results([7]))


def test_workers_finish_their_task_through_the_stop_signals() -> None:
    with WorkerPool(2, _init, ("t",), _signalled) as pool:
        assert sorted(pool.results(range(4))) == [0, 1, 2, 3]


def test_after_stop_no_task_starts_and_those_in_flight_finish() -> None:
    stopped = []
    with WorkerPool(2, _init, ("t",), _square) as pool:
        got = []
        for r in pool.results(range(10), stop=lambda: bool(stopped)):
            got.append(r)
            stopped.append(True)
        procs = list(pool._workers)
    assert len(got) == 2  # the two in flight when the stop came
    assert [w.process.exitcode for w in procs] == [0, 0]


def test_a_worker_is_replaced_after_max_tasks() -> None:
    with WorkerPool(1, _init, ("t",), _pid, max_tasks=2) as pool:
        pids = list(pool.results(range(5)))
    assert pids[0] == pids[1] != pids[2] == pids[3] != pids[4]


def test_leaving_early_kills_the_workers_in_flight() -> None:
    with WorkerPool(2, _init, ("t",), _die_on_2) as pool:
        procs = list(pool._workers)
        for _ in pool.results([0, 1]):
            break
    assert all(not w.process.is_alive() for w in procs)


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match="not 0, 200"):
        WorkerPool(0, _init, ("t",), _square)
