"""``adp local``: the local debug mode, the same processes a cluster run starts, on this machine.

One learner and the actors run as subprocesses with the same command lines and the same run
directory a SLURM run uses (``cluster.render.learner_command`` / ``actor_command``); this module
only starts them, shows a status line, and stops them.  It never imports actors/ or learner/.

Stopping (budget spent, Ctrl-C, SIGTERM or SIGHUP, or a process failing): the STOP file is
written so that nothing restarts, every process gets SIGTERM (the learner saves its state and
publishes, actors drop the episode in flight), and after a grace period SIGKILL.  SIGTERM is
the way to stop a run started in the background: a non-interactive shell starts a background
job with SIGINT ignored, and the children run in their own sessions, so without it ``kill`` of
``adp local`` would leave its learner and actors running.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from adp.checkpoints import read_latest
from adp.config.schema import Config
from adp.jobenv import handler_to_restore
from adp.rundir import RunDir
from adp.runstate import LEARNER_METRICS, MetricsFollower
from cluster.render import ACTOR_ID, actor_command, learner_command

GRACE_S = 30.0
"""Seconds the processes get to exit after SIGTERM before they are killed."""

STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
"""Signals that stop a local run as Ctrl-C does, where they have their default action (one
ignored on purpose, as by ``nohup``, stays ignored)."""


class StopSignal(Exception):
    """A stop signal reached ``adp local``; raised from its handler where the main thread is."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _StopHandler:
    """The stop signals' handler for one ``run_local``: raises StopSignal where the main thread
    is, holds it back while ``holding`` (a child being started: raised at the Popen's return
    or before it, the process would run on unsupervised) until :meth:`release`, and does
    nothing once the stop has begun (a second signal must not cut the stop short; it is bounded
    by GRACE_S)."""

    def __init__(self) -> None:
        self.stopping = False
        self.holding = False
        self.held: int | None = None
        self.old: dict[int, object] = {}

    def __call__(self, signum: int, _frame: object) -> None:
        if self.stopping or self.held is not None:
            return
        if self.holding:
            self.held = signum
            return
        self.begin_stop()
        raise StopSignal(signum)

    def begin_stop(self) -> None:
        """From now on every stop signal, and Ctrl-C (SIGINT with Python's default handler),
        is ignored until :meth:`restore`: the stop is bounded by GRACE_S."""
        if self.stopping:
            return
        self.stopping = True
        if threading.current_thread() is threading.main_thread():
            if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
                self.old[signal.SIGINT] = signal.signal(signal.SIGINT, self)

    def release(self) -> None:
        """End the hold; a signal held back is raised now."""
        self.holding = False
        if self.held is not None and not self.stopping:
            self.begin_stop()
            raise StopSignal(self.held)

    def install(self) -> None:
        """Where a stop signal has its default action; signal handlers can be set only in the
        main thread (a caller's other thread keeps the defaults)."""
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in STOP_SIGNALS:
            if signal.getsignal(sig) is signal.SIG_DFL:
                self.old[sig] = signal.signal(sig, self)

    def restore(self) -> None:
        """The handlers found, except that in the ``adp`` program, which is exiting, a default
        action becomes ignoring the signal (adp.jobenv.handler_to_restore)."""
        for sig, handler in self.old.items():
            signal.signal(sig, handler_to_restore(handler))


def _say(out: TextIO, text: str) -> None:
    """Write to the terminal or log, best effort: in the stop path a hung-up terminal (EIO) or
    a closed pipe (a `| tee` killed with the job) must not keep the processes from stopping."""
    with contextlib.suppress(OSError, ValueError):
        out.write(text)
        out.flush()


@dataclass
class Proc:
    name: str
    popen: subprocess.Popen[bytes]
    log: Path


@dataclass
class LocalStatus:
    """What the status line shows, from the run directory's files."""

    updates: int = 0
    transitions: int = 0
    version: int | None = None
    episodes: int = 0
    recent: list[bool] = field(default_factory=list)

    def line(self, elapsed: float, budget: float) -> str:
        rate = 100.0 * sum(self.recent) / len(self.recent) if self.recent else float("nan")
        succ = "-" if not self.recent else f"{rate:.0f}% of last {len(self.recent)}"
        ver = "-" if self.version is None else str(self.version)
        ratio = f"{self.updates / self.transitions:.2f}" if self.transitions else "-"
        return (
            f"[{elapsed:5.0f}/{budget:.0f} s] updates {self.updates}  transitions {self.transitions}"
            f" ({ratio} per transition)  checkpoint v{ver}  episodes {self.episodes}"
            f"  success {succ}"
        )


class LocalRun:
    """The learner and actors of one run directory as local subprocesses."""

    def __init__(self, rd: RunDir, actors: int, launcher: Sequence[str] | None = None) -> None:
        self.rd = rd
        self.actors = actors
        self.launcher = list(launcher or [sys.executable, "-m", "adp.cli"])
        self.procs: list[Proc] = []
        self.status = LocalStatus()
        self.follower = MetricsFollower(rd.metrics_path(LEARNER_METRICS))

    def start(self) -> None:
        self.rd.clear_stop()  # a new local session of an existing run
        self.rd.logs_dir.mkdir(parents=True, exist_ok=True)
        self._spawn("learner", [str(a) for a in learner_command(self.rd.path, self.launcher)], {})
        for i in range(self.actors):
            argv = [
                str(i) if a is ACTOR_ID else str(a)
                for a in actor_command(self.rd.path, self.launcher)
            ]
            self._spawn(f"actor-{i:03d}", argv, {"ADP_ACTOR_ID": str(i)})

    def _spawn(self, name: str, argv: list[str], env: dict[str, str]) -> None:
        log = self.rd.log_path(f"local-{name}")
        fh = open(log, "ab")
        popen = subprocess.Popen(
            argv,
            stdout=fh,
            stderr=subprocess.STDOUT,
            env={**os.environ, **env, "PYTHONUNBUFFERED": "1"},
            start_new_session=True,  # Ctrl-C reaches only us; we stop the children in order
        )
        fh.close()
        self.procs.append(Proc(name, popen, log))

    def failed(self) -> Proc | None:
        """A process that exited with an error while the run should be going on."""
        for p in self.procs:
            rc = p.popen.poll()
            if rc not in (None, 0):
                return p
        return None

    def all_exited(self) -> bool:
        return all(p.popen.poll() is not None for p in self.procs)

    def refresh(self) -> LocalStatus:
        s = self.status
        for rec in self.follower.poll().records:
            kind = type(rec).KIND  # type: ignore[union-attr]
            if kind == "update":
                s.updates = rec.updates  # type: ignore[union-attr]
                s.transitions = rec.transitions_ingested  # type: ignore[union-attr]
            elif kind == "episode":
                s.episodes += 1
                s.recent = (s.recent + [bool(rec.success)])[-20:]  # type: ignore[union-attr]
        latest = read_latest(self.rd.checkpoints_dir)
        if latest is not None:
            s.version = int(latest["version"])
        return s

    def stop(self, out: TextIO) -> None:
        self.rd.request_stop()
        for p in self.procs:
            if p.popen.poll() is None:
                p.popen.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + GRACE_S
        for p in self.procs:
            left = max(0.1, deadline - time.monotonic())
            try:
                p.popen.wait(timeout=left)
            except subprocess.TimeoutExpired:
                p.popen.kill()
                p.popen.wait()
                _say(out, f"adp local: {p.name} did not stop within {GRACE_S:.0f} s; killed it\n")


def run_local(
    cfg: Config,
    run_path: Path,
    *,
    actors: int | None = None,
    budget: float | None = None,
    out: TextIO | None = None,
) -> int:
    """Create (or reopen) the run directory, run until the budget is spent, stop cleanly."""
    out = out or sys.stderr
    rd = RunDir.create(run_path, cfg)
    n = actors or cfg.local.actors or cfg.actors.count
    seconds = cfg.local.budget_seconds() if budget is None else budget
    run = LocalRun(rd, n)
    tty = out.isatty()
    out.write(
        f"adp local: run directory {rd.path}; 1 learner + {n} actor(s); budget {seconds:.0f} s\n"
    )
    t0 = time.monotonic()
    rc = 0
    handler = _StopHandler()
    last = 0.0
    try:
        try:
            handler.holding = True  # until every process is in run.procs, where the stop is
            handler.install()
            run.start()
            handler.release()
            while True:
                elapsed = time.monotonic() - t0
                bad = run.failed()
                if bad is not None:
                    out.write(
                        f"\nadp local: {bad.name} failed (exit {bad.popen.returncode}); "
                        f"see {bad.log}\n"
                    )
                    _tail(bad.log, out)
                    rc = 1
                    break
                if elapsed >= seconds or run.all_exited():
                    if run.all_exited():
                        out.write("\nadp local: the run is over (the learner's stop criterion)\n")
                    break
                if time.monotonic() - last >= cfg.local.status_refresh:
                    last = time.monotonic()
                    line = run.refresh().line(elapsed, seconds)
                    out.write(("\r" + line) if tty else (line + "\n"))
                    out.flush()
                time.sleep(0.2)
        except KeyboardInterrupt:
            handler.begin_stop()
            rc = 130
            _say(out, "\nadp local: interrupted; stopping\n")
        except StopSignal as e:
            handler.begin_stop()
            rc = 128 + e.signum
            _say(out, f"\nadp local: {e} received; stopping\n")
        finally:
            handler.begin_stop()
            run.stop(out)  # before any write: the terminal may be gone
            _say(out, "\nadp local: stopped the learner and actors\n")
        return _summary(rd, run, out, rc, time.monotonic() - t0, seconds)
    finally:
        handler.restore()


def _summary(
    rd: RunDir, run: LocalRun, out: TextIO, rc: int, elapsed: float, seconds: float
) -> int:
    """The last status line and where the checkpoints are; the exit code."""
    _say(out, run.refresh().line(elapsed, seconds) + "\n")
    latest = read_latest(rd.checkpoints_dir)
    if latest is None:
        _say(out, f"adp local: no checkpoint was published; logs in {rd.logs_dir}\n")
        return rc or 1
    _say(
        out,
        f"adp local: checkpoints in {rd.checkpoints_dir} (latest: {latest['file']}, "
        f"version {latest['version']})\n",
    )
    return rc


def _tail(path: Path, out: TextIO, lines: int = 15) -> None:
    try:
        text = path.read_text(errors="replace").splitlines()[-lines:]
    except OSError:
        return
    for line in text:
        out.write(f"  | {line}\n")
