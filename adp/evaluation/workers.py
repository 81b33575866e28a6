"""The worker processes of ``adp eval``: each runs one task at a time, sent over its own pipe.

Why not ``multiprocessing.Pool``.  The workers must outlive the SIGTERM that SLURM sends to
every process of a cancelled or timed-out job, so that the runs in flight finish and the parent
records them; they ignore the stop signals.  ``Pool.terminate`` ends its workers with that very
SIGTERM and then joins them: with workers that ignore it, it waits forever (it did, now and then,
whenever a pool closed: ``benchmarks/pool_shutdown.py``).  And a Pool worker that dies (a
segfault, the OOM killer) loses its task without a word: the pool waits for the result forever.

Here the parent ends an idle worker with a message, kills with SIGKILL a worker that does not
answer it or when the evaluation fails, and raises WorkerDied, naming the task, when a worker dies.
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
import signal
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing import resource_tracker, util
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from types import TracebackType
from typing import Any, Generic, NoReturn, TypeVar

from adp.errors import EvaluationError
from adp.jobenv import STOP_SIGNALS

T = TypeVar("T")
R = TypeVar("R")

IGNORED_SIGNALS: tuple[signal.Signals, ...] = (*STOP_SIGNALS, signal.SIGINT)
"""What a worker ignores: the stop signals are the parent's to handle (it lets the runs in
flight finish), and so is Ctrl-C (it reaches the whole process group)."""

EXIT_WAIT_S = 10.0
"""Seconds an idle worker gets to exit when told to, before it is killed."""

# Worker -> parent messages: (kind, payload).
_RESULT, _ERROR, _INIT_ERROR = "result", "error", "init-error"


class WorkerDied(EvaluationError):
    """A worker process ended while the evaluation needed it (its task's result is lost)."""


def _worker_main(
    conn: Connection, initializer: Callable[..., None], initargs: tuple[Any, ...],
    func: Callable[[Any], Any],
) -> None:  # fmt: skip
    # Started with these signals blocked (see WorkerPool._spawn), so that none killed it while
    # the interpreter started: ignore them, then let them through (pending ones are dropped).
    for s in IGNORED_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, IGNORED_SIGNALS)
    try:
        initializer(*initargs)
    except Exception as exc:
        _reply(conn, _INIT_ERROR, (_portable(exc), traceback.format_exc()))
        return
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if task is None:
            return
        try:
            msg: tuple[str, Any] = (_RESULT, func(task))
        except Exception as exc:
            msg = (_ERROR, (_portable(exc), traceback.format_exc()))
        try:
            conn.send(msg)
        except OSError:  # the parent is gone
            return
        except Exception as exc:  # a result that does not pickle
            why = RuntimeError(f"the result of {task!r} could not be sent back: {exc!r}")
            if not _reply(conn, _ERROR, (why, traceback.format_exc())):
                return


def _reply(conn: Connection, kind: str, payload: Any) -> bool:
    try:
        conn.send((kind, payload))
    except OSError:
        return False
    return True


def _portable(exc: Exception) -> Exception:
    """`exc`, or a RuntimeError saying what it was if it would not survive the trip to the
    parent (an exception whose constructor takes other arguments than it passes on)."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        return RuntimeError(f"{type(exc).__qualname__}: {exc}")
    return exc


@dataclass
class _Worker:
    process: BaseProcess
    conn: Connection
    task: Any = None
    busy: bool = False
    done: int = 0


def _kill_all(workers: list[_Worker], ended: list[tuple[int, int | None]]) -> None:
    for w in workers:
        w.process.kill()
    for w in workers:
        w.process.join()
        w.conn.close()
        ended.append((w.process.pid or 0, w.process.exitcode))
    workers.clear()


class WorkerPool(Generic[T, R]):
    """`size` processes of the "spawn" context (pybullet clients and torch threads do not survive
    fork well), each running ``initializer(*initargs)`` once and then ``func(task)`` for the tasks
    it is sent; a worker is replaced by a fresh one after `max_tasks` tasks.  Use it as a context
    manager: a clean exit lets the workers exit, an exception kills them (and so does the end of
    the interpreter, for a pool left open: its workers would not heed multiprocessing's
    SIGTERM)."""

    def __init__(
        self, size: int, initializer: Callable[..., None], initargs: tuple[Any, ...],
        func: Callable[[T], R], *, max_tasks: int = 200,
    ) -> None:  # fmt: skip
        if size < 1 or max_tasks < 1:
            raise ValueError(
                f"WorkerPool needs size >= 1 and max_tasks >= 1, not {size}, {max_tasks}"
            )
        self._ctx = mp.get_context("spawn")
        self._start = (initializer, initargs, func)
        self.max_tasks = max_tasks
        self._workers: list[_Worker] = []
        self.ended: list[tuple[int, int | None]] = []
        """(pid, exit code) of every worker that has ended, in the order they did: 0 for one
        that exited when told, -9 for one killed."""
        # Before multiprocessing's own exit handler, which would SIGTERM and join them.
        util.Finalize(self, _kill_all, args=(self._workers, self.ended), exitpriority=10)
        for _ in range(size):
            self._workers.append(self._spawn())

    def _spawn(self) -> _Worker:
        mine, theirs = self._ctx.Pipe(duplex=True)
        p = self._ctx.Process(target=_worker_main, args=(theirs, *self._start), daemon=True)
        # The child inherits the signal mask: blocked, the stop signals cannot kill it before it
        # ignores them.  (The resource tracker, started on first use, unblocks them itself.)
        resource_tracker.ensure_running()
        old = signal.pthread_sigmask(signal.SIG_BLOCK, IGNORED_SIGNALS)
        try:
            p.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        theirs.close()
        return _Worker(p, mine)

    def pids(self) -> list[int]:
        """The worker processes' ids, in worker order."""
        return [w.process.pid or 0 for w in self._workers]

    def results(self, tasks: Iterable[T], stop: Callable[[], bool] = lambda: False) -> Iterator[R]:
        """``func(task)`` of each task, in the order they finish, one task per worker in flight.
        Once ``stop()`` is true no task is started; those in flight are still waited for.  A task
        that raised re-raises here (with the worker's traceback as a note); a worker that dies
        raises WorkerDied (after the results that came with it)."""
        waiting = iter(tasks)
        end = object()
        exhausted = False
        while True:
            for i, w in enumerate(self._workers):
                if w.busy or exhausted or stop():
                    continue
                task = next(waiting, end)
                if task is end:
                    exhausted = True
                    break
                if w.done >= self.max_tasks:
                    self._retire(w)
                    w = self._workers[i] = self._spawn()
                self._send(w, task)  # type: ignore[arg-type]
            if not any(w.busy for w in self._workers):
                return
            by_handle: dict[Any, _Worker] = {}
            for w in self._workers:  # an idle worker's death matters too: something killed it
                by_handle[w.conn] = w
                by_handle[w.process.sentinel] = w
            ready = {id(by_handle[h]): by_handle[h] for h in wait(list(by_handle))}
            came: list[R] = []
            failure: BaseException | None = None
            for w in ready.values():
                try:
                    if w.conn.poll():
                        came.append(self._receive(w))
                    elif not w.process.is_alive():
                        self._died(w)
                except Exception as exc:
                    failure = failure or exc
            yield from came
            if failure is not None:
                raise failure

    def _send(self, w: _Worker, task: T) -> None:
        try:
            w.conn.send(task)
        except OSError:
            if w.conn.poll():
                self._receive(w)  # what it said before it went: its initializer's error
            self._died(w, f"before it got {task!r}")
        w.task, w.busy = task, True

    def _receive(self, w: _Worker) -> R:
        try:
            kind, value = w.conn.recv()
        except (EOFError, OSError):  # OSError: the end of file came inside a message
            self._died(w)
        task, w.task, w.busy = w.task, None, False
        w.done += 1
        if kind == _RESULT:
            return value  # type: ignore[no-any-return]
        exc, tb = value
        where = f"running {task!r}" if kind == _ERROR else "in its initializer"
        exc.add_note(f"in an evaluation worker (pid {w.process.pid}) {where}:\n{tb}")
        raise exc

    def _died(self, w: _Worker, doing: str | None = None) -> NoReturn:
        w.process.join(EXIT_WAIT_S)
        if doing is None:
            doing = f"while running {w.task!r}" if w.busy else "while idle"
        raise WorkerDied(
            f"evaluation worker (pid {w.process.pid}) died {doing}, exit code "
            f"{w.process.exitcode} (a negative code is the killing signal)"
        )

    def _retire(self, w: _Worker) -> None:
        self._tell_exit(w)
        self._reap(w)

    @staticmethod
    def _tell_exit(w: _Worker) -> None:
        try:
            w.conn.send(None)
        except OSError:  # gone already
            pass

    def _reap(self, w: _Worker) -> None:
        w.process.join(EXIT_WAIT_S)
        if w.process.is_alive():
            w.process.kill()
            w.process.join()
        w.conn.close()
        self.ended.append((w.process.pid or 0, w.process.exitcode))

    def close(self) -> None:
        """Tell every worker to exit and wait for them (killing any that has not within
        EXIT_WAIT_S); for when no task is in flight."""
        for w in self._workers:
            self._tell_exit(w)
        for w in self._workers:
            self._reap(w)
        self._workers.clear()

    def kill(self) -> None:
        """Kill every worker at once (the tasks in flight are lost)."""
        _kill_all(self._workers, self.ended)

    def __enter__(self) -> WorkerPool[T, R]:
        return self

    def __exit__(
        self, typ: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if typ is None and not any(w.busy for w in self._workers):
            self.close()
        else:
            self.kill()
