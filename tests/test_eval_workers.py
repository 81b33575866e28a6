"""The evaluation's worker processes (adp.evaluation.workers): every result, errors and deaths
named with their task, the stop signals outlived, and a pool that always ends its workers."""

from __future__ import annotations

import os
import signal
import time

import pytest

from adp.evaluation.workers import IGNORED_SIGNALS, WorkerDied, WorkerPool

# The workers are spawned: what they run must be importable, hence module-level functions.
_state: dict[str, object] = {}


def _init(tag: str) -> None:
    _state["tag"] = tag


def _bad_init(tag: str) -> None:
    raise OSError(f"no such world directory: {tag}")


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


def _sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def _kill(pid: int) -> int:
    os.kill(pid, signal.SIGKILL)
    time.sleep(1.0)
    return pid


def _signalled(x: int) -> int:
    # SLURM signals every process of a cancelled job; the parent decides when a run stops.
    for s in IGNORED_SIGNALS:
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
    # hung now and then in its terminate; these are told to exit and do (0: not killed).
    for _ in range(4):
        with WorkerPool(2, _init, ("t",), _square) as pool:
            got = sorted(pool.results(range(10)))
        assert got == [x * x for x in range(10)]
        assert [code for _, code in pool.ended] == [0, 0]


def test_the_initializer_runs_in_each_worker() -> None:
    with WorkerPool(2, _init, ("hello",), _tagged) as pool:
        assert sorted(pool.results(range(4))) == [("hello", x) for x in range(4)]


def test_an_initializer_error_comes_back_as_it_was() -> None:
    with pytest.raises(OSError, match="no such world directory: /nope") as info:
        with WorkerPool(1, _bad_init, ("/nope",), _square) as pool:
            list(pool.results([1]))
    assert "in its initializer" in "\n".join(getattr(info.value, "__notes__", []))


def test_a_task_error_is_raised_with_its_task_and_the_worker_traceback() -> None:
    with pytest.raises(ValueError, match="bad task 3") as info:
        with WorkerPool(2, _init, ("t",), _fail_on_3) as pool:
            list(pool.results(range(6)))
    note = "\n".join(getattr(info.value, "__notes__", []))
    assert "running 3" in note and "_fail_on_3" in note
    assert len(pool.ended) == 2  # the pool ended the other worker too


def test_a_worker_that_dies_is_reported_with_its_task() -> None:
    with pytest.raises(WorkerDied, match=r"died while running 2, exit code -9") as info:
        with WorkerPool(2, _init, ("t",), _die_on_2) as pool:
            list(pool.results(range(6)))
    assert "pid" in str(info.value)
    assert len(pool.ended) == 2


def test_an_idle_worker_that_dies_is_reported_too() -> None:
    # Something killed it: no run is lost, but the evaluation should not go on as if not.
    with pytest.raises(WorkerDied, match=r"died while idle, exit code -9"):
        with WorkerPool(2, _init, ("t",), _kill) as pool:
            list(pool.results([pool.pids()[1]]))  # worker 0 runs it and kills worker 1


def test_a_result_that_does_not_pickle_is_an_error_not_a_hang() -> None:
    with pytest.raises(RuntimeError, match="result of 0 could not be sent back"):
        with WorkerPool(1, _init, ("t",), _unpicklable) as pool:
            list(pool.results([0]))


def test_an_exception_that_does_not_unpickle_comes_back_as_its_text() -> None:
    with pytest.raises(RuntimeError, match=r"_OddError: odd failure \(7\)"):
        with WorkerPool(1, _init, ("t",), _odd_failure) as pool:
            list(pool.results([7]))


def test_workers_finish_their_task_through_the_stop_signals() -> None:
    with WorkerPool(2, _init, ("t",), _signalled) as pool:
        assert sorted(pool.results(range(4))) == [0, 1, 2, 3]


def test_workers_outlive_the_stop_signals_while_they_start() -> None:
    # A cancel can come while a worker's interpreter is still starting (at the job's start,
    # or when a worker is replaced): it must not kill it either.
    with WorkerPool(2, _init, ("t",), _square) as pool:
        for pid in pool.pids():
            for s in IGNORED_SIGNALS:
                os.kill(pid, s)
        assert sorted(pool.results(range(4))) == [0, 1, 4, 9]


def test_after_stop_no_task_starts_and_those_in_flight_finish() -> None:
    stopped = []
    with WorkerPool(2, _init, ("t",), _square) as pool:
        got = []
        for r in pool.results(range(10), stop=lambda: bool(stopped)):
            got.append(r)
            stopped.append(True)
    assert len(got) == 2  # the two in flight when the stop came
    assert [code for _, code in pool.ended] == [0, 0]


def test_a_worker_is_replaced_after_max_tasks_and_told_to_exit() -> None:
    with WorkerPool(1, _init, ("t",), _pid, max_tasks=2) as pool:
        pids = list(pool.results(range(5)))
    assert pids[0] == pids[1] != pids[2] == pids[3] != pids[4]
    assert pool.ended == [(pids[0], 0), (pids[2], 0), (pids[4], 0)]


def test_leaving_early_kills_the_workers_in_flight() -> None:
    # Not waited for: told to exit, they would finish their 3 s first and exit with 0.
    with WorkerPool(2, _init, ("t",), _sleep) as pool:
        for _ in pool.results([0.0, 3.0, 3.0]):
            break
    assert [code for _, code in pool.ended] == [-9, -9]


def test_an_error_in_the_caller_kills_the_workers() -> None:
    with pytest.raises(KeyError):
        with WorkerPool(2, _init, ("t",), _sleep) as pool:
            for _ in pool.results([0.0, 3.0, 3.0]):
                raise KeyError("caller")
    assert [code for _, code in pool.ended] == [-9, -9]


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match="not 0, 200"):
        WorkerPool(0, _init, ("t",), _square)


def test_a_pool_left_open_does_not_hold_up_the_interpreter_exit(tmp_path) -> None:
    # multiprocessing's exit handler would SIGTERM the (daemonic) workers and join them: they
    # ignore SIGTERM, so the pool's own finalizer must kill them first.
    import ast
    import subprocess
    import sys

    code = (
        "from adp.evaluation.workers import WorkerPool\n"
        "from test_eval_workers import _init, _sleep\n"
        "pool = WorkerPool(2, _init, ('t',), _sleep)\n"
        "next(pool.results([0.0, 30.0]))\n"
        "print(pool.pids(), flush=True)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.path.dirname(__file__), *sys.path])}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=25)  # fmt: skip
    assert p.returncode == 0, p.stderr
    for pid in ast.literal_eval(p.stdout):
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
