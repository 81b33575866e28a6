"""Stop signals where SLURM sends them: before the training processes are ready (an early
time-limit signal), twice (a cancel reaches every process and the job script passes its own
on), and the learner's drain of the actors' last episodes after the STOP file."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from adp.checkpoints import read_latest
from adp.config import load_config
from adp.rundir import RunDir
from learner.state import IngestState

REPO = Path(__file__).resolve().parents[1]
ADP = [sys.executable, "-m", "adp.cli"]
SMALL = [
    "learner.batch_size=32",
    "learner.warmup_transitions=64",
    "learner.critic_hidden=[64, 64]",
    "learner.feature_hidden=[32]",
    "learner.ingest_interval=0.2",
]


def make_run(tmp_path: Path, worlds: Path, *extra: str) -> RunDir:
    cfg = load_config(
        REPO / "configs" / "debug.yaml",
        [*SMALL, f"run.worlds={worlds}", "run.world_ids=[0, 1]", *extra],
    )
    return RunDir.create(tmp_path / "run", cfg)


@pytest.mark.slow
def test_signal_caught_while_starting_stops_actor_and_learner_cleanly(
    tmp_path: Path, generated_worlds: Path
) -> None:
    from actors.actor import Actor
    from learner.service import LearnerService

    rd = make_run(tmp_path, generated_worlds)
    actor = Actor(rd.path, 0)
    assert actor.run([signal.SIGUSR1]) == 0  # what actors.cli hands on after an early signal
    beat = json.loads(rd.heartbeat_path(0).read_text())
    assert beat["state"] == "stopped" and beat["episodes_written"] == 0
    assert LearnerService(rd.path).run([signal.SIGUSR1]) == 0
    assert (rd.learner_state_dir / "model.pt").exists()
    assert IngestState.load(rd.learner_state_dir) is not None


@pytest.mark.slow
def test_actor_survives_a_second_signal_while_stopping(
    tmp_path: Path, generated_worlds: Path
) -> None:
    rd = make_run(tmp_path, generated_worlds)
    p = subprocess.Popen([*ADP, "actor", "--run-dir", str(rd.path), "--actor-id", "0"])
    deadline = time.monotonic() + 90
    while not rd.heartbeat_path(0).exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    # SLURM's cancel: SIGTERM to every process of the job, and the job script passes its own on.
    p.send_signal(signal.SIGTERM)
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=30) == 0
    assert json.loads(rd.heartbeat_path(0).read_text())["state"] == "stopped"


@pytest.mark.slow
def test_learner_stopped_by_file_takes_in_the_actors_last_episodes(
    tmp_path: Path, generated_worlds: Path
) -> None:
    rd = make_run(tmp_path, generated_worlds, "actors.episodes_per_policy=1")
    learner = subprocess.Popen([*ADP, "learner", "--run-dir", str(rd.path)])
    actor = subprocess.Popen([*ADP, "actor", "--run-dir", str(rd.path), "--actor-id", "0"])
    folder = rd.actor_transitions_dir(0)
    deadline = time.monotonic() + 120
    # STOP while an episode is being written (a temp file): the actor finishes it after STOP,
    # and the learner must still take it in before it exits.
    while time.monotonic() < deadline:
        st = IngestState.load(rd.learner_state_dir)
        writing = folder.is_dir() and any(f.name.startswith(".") for f in folder.iterdir())
        if st is not None and st.episodes >= 1 and writing:
            break
        time.sleep(0.02)
    rd.stop_path.touch()
    assert actor.wait(timeout=60) == 0
    assert learner.wait(timeout=60) == 0
    beat = json.loads(rd.heartbeat_path(0).read_text())
    st = IngestState.load(rd.learner_state_dir)
    assert st is not None and st.episodes == beat["episodes_written"] >= 1
    assert rd.ready_episodes() == []


def _signalled_while_exiting(
    argv: list[str], done: Callable[[], bool], err: Path
) -> tuple[int, int, str]:
    """Run ``argv``; from the moment ``done()`` says its work is over, send it SIGUSR1 every
    2 ms until it has exited, as the job script passes on a time-limit signal that comes right
    after STOP.  Returns the exit code, the signals sent and the standard error."""
    with open(err, "w") as stderr:
        p = subprocess.Popen(argv, stderr=stderr)
    try:
        deadline = time.monotonic() + 120
        while not done():
            assert p.poll() is None, f"exited ({p.returncode}) first: {err.read_text()}"
            assert time.monotonic() < deadline, f"not done within 120 s: {err.read_text()}"
            time.sleep(0.005)
        sent = 0
        while p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(p.pid, signal.SIGUSR1)
                sent += 1
            time.sleep(0.002)
    finally:
        if p.poll() is None:
            p.kill()
        p.wait()
    return p.returncode, sent, err.read_text()


@pytest.mark.slow
def test_a_signal_while_exiting_after_stop_leaves_actor_and_learner_exit_0(
    tmp_path: Path, generated_worlds: Path
) -> None:
    """A stop signal that reaches a process after its work ended (STOP, then the time-limit
    signal passed on by the job script) changes nothing: no Stop raised in the actor's cleanup,
    and no death in the interpreter's exit, where Python puts back the default action of the
    signals it handled (before: the actor exited 1 or was killed by the signal, the learner
    killed, and the job was recorded FAILED with exit 138 instead of TIMEOUT)."""
    rd = make_run(tmp_path / "a", generated_worlds)
    rd.stop_path.touch()

    def actor_stopped() -> bool:
        path = rd.heartbeat_path(0)
        return path.exists() and json.loads(path.read_text()).get("state") == "stopped"

    argv = [*ADP, "actor", "--run-dir", str(rd.path), "--actor-id", "0"]
    rc, sent, err = _signalled_while_exiting(argv, actor_stopped, tmp_path / "actor.err")
    assert (rc, "Traceback" in err) == (0, False), err
    assert sent >= 1

    rd = make_run(tmp_path / "l", generated_worlds)
    rd.stop_path.touch()
    saved = rd.learner_state_dir / "model.pt"
    argv = [*ADP, "learner", "--run-dir", str(rd.path)]
    rc, sent, err = _signalled_while_exiting(argv, saved.exists, tmp_path / "learner.err")
    assert (rc, "Traceback" in err) == (0, False), err
    assert sent >= 1


def _eval_workers(pid: int) -> list[int]:
    """The worker processes of the `adp eval` process `pid` (not its resource tracker)."""
    kids = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    return [int(k) for k in kids if b"spawn_main" in Path(f"/proc/{k}/cmdline").read_bytes()]


EVAL_RUNS = 24
"""Runs of the evaluation below: six worlds, four seeds each."""


@dataclass
class RunningEval:
    args: list[str]
    out: Path
    process: subprocess.Popen[str]
    workers: list[int]

    def finish(self) -> tuple[int, str]:
        """Wait for the evaluation to end: its exit code and standard error."""
        _, err = self.process.communicate(timeout=120)
        return self.process.returncode, err

    def records_whole_and_rerun_completes(self) -> None:
        lines = self.out.read_text().splitlines()
        records = [json.loads(line) for line in lines]  # every line complete
        assert 1 <= len(records) < EVAL_RUNS
        rerun = subprocess.run(self.args, capture_output=True, text=True, timeout=300)
        assert rerun.returncode == 0, rerun.stderr
        lines = self.out.read_text().splitlines()
        keys = [(r["world_id"], r["seed"]) for r in map(json.loads, lines)]
        assert len(keys) == EVAL_RUNS and len(set(keys)) == EVAL_RUNS


def _running_eval(worlds: Path, out: Path) -> RunningEval:
    """`adp eval` of EVAL_RUNS runs with two workers, once it has recorded its first run."""
    args = [*ADP, "eval", "--method", "DWA", "--worlds", str(worlds), "--ids", "0-5",
            "--speeds", "2.0", "--runs", "4", "--workers", "2", "--out", str(out)]  # fmt: skip
    p = subprocess.Popen(args, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not out.exists() or not out.read_text().strip()):
        time.sleep(0.2)
    if not out.exists():
        p.kill()
        pytest.fail(f"no run recorded within 2 minutes: {p.communicate()[1]}")
    workers = _eval_workers(p.pid)
    assert len(workers) == 2
    return RunningEval(args, out, p, workers)


@pytest.mark.slow
def test_eval_stops_after_the_runs_in_flight_and_resumes(
    tmp_path: Path, generated_worlds: Path
) -> None:
    # SLURM's time-limit signal (passed on by the job script) reaches `adp eval`, and a cancel's
    # SIGTERM every process of the job: it starts no new run, records those in flight (the
    # workers outlive the signal), exits 0 (so the job requeues), and the rerun goes on.
    ev = _running_eval(generated_worlds, tmp_path / "r.jsonl")
    for w in ev.workers:
        os.kill(w, signal.SIGTERM)
    ev.process.send_signal(signal.SIGUSR1)
    rc, err = ev.finish()
    assert rc == 0, err
    assert "stopped by SIGUSR1" in err
    ev.records_whole_and_rerun_completes()


@pytest.mark.slow
def test_eval_whose_worker_dies_stops_with_an_error_and_resumes(
    tmp_path: Path, generated_worlds: Path
) -> None:
    # A worker killed mid-run (the OOM killer, a crash in the simulator): the evaluation ends
    # with an error naming the worker instead of waiting for it forever; what was recorded
    # stays whole and the rerun goes on.
    ev = _running_eval(generated_worlds, tmp_path / "r.jsonl")
    os.kill(ev.workers[0], signal.SIGKILL)
    rc, err = ev.finish()
    assert rc == 2, err
    # (The run it names is whichever it had: tests/test_eval_workers.py checks that.)
    assert f"worker (pid {ev.workers[0]}) died while" in err and "exit code -9" in err
    with pytest.raises(ProcessLookupError):
        os.kill(ev.workers[1], 0)  # the other worker went with it
    ev.records_whole_and_rerun_completes()


def test_eval_with_a_stop_already_requested_starts_nothing(
    tmp_path: Path, generated_worlds: Path
) -> None:
    import io

    from adp.evaluation.runner import EvalPlan, StopRequest, run_eval

    plan = EvalPlan(
        method="DWA", world_dir=generated_worlds, world_dir_name="gen", world_ids=(0, 1),
        max_speeds=(2.0,), runs=1,
    )  # fmt: skip
    err = io.StringIO()
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGUSR1)}
    assert run_eval(plan, tmp_path / "r.jsonl", stop=StopRequest("SIGUSR1"), stream=err) == []
    assert "stopped by SIGUSR1" in err.getvalue() and "2 runs left" in err.getvalue()
    assert {s: signal.getsignal(s) for s in before} == before  # handlers restored


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (none once it is gone)."""
    try:
        return [int(k) for k in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _ignoring(*signals: signal.Signals) -> Callable[[], None]:
    """A preexec_fn: the child starts with these signals ignored, as a shell leaves them."""

    def preexec() -> None:
        for s in signals:
            signal.signal(s, signal.SIG_IGN)

    return preexec


@pytest.mark.slow
def test_adp_local_started_in_the_background_stops_cleanly_on_sigterm(
    tmp_path: Path, generated_worlds: Path
) -> None:
    # A non-interactive shell starts `adp local ... &` with SIGINT ignored (no Ctrl-C), `nohup`
    # with SIGHUP ignored too: SIGTERM must stop it as Ctrl-C does, learner and actor included
    # (they run in their own sessions, so nothing else reaches them), and an ignored SIGHUP
    # must stay ignored.
    run = tmp_path / "run"
    args = [*ADP, "local", "--config", str(REPO / "configs/debug.yaml"), "--run-dir", str(run),
            "--budget", "10m", "--actors", "1", *SMALL, f"run.worlds={generated_worlds}",
            "run.world_ids=[0, 1]"]  # fmt: skip
    p = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_ignoring(signal.SIGINT, signal.SIGHUP),
    )
    rd = RunDir(run)
    kids: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while not (rd.heartbeat_path(0).exists() and read_latest(rd.checkpoints_dir)):
            assert p.poll() is None and time.monotonic() < deadline, "the run did not start"
            time.sleep(0.1)
        kids = _children(p.pid)
        assert len(kids) == 2  # the learner and the actor
        p.send_signal(signal.SIGHUP)
        time.sleep(1.0)
        assert p.poll() is None and not rd.stop_path.exists()
        p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 30
        while not rd.stop_path.exists():  # the stop has begun: a second signal lands in it
            assert time.monotonic() < deadline, "no STOP file 30 s after SIGTERM"
            time.sleep(0.01)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=90)
        assert p.returncode == 128 + signal.SIGTERM, err
        assert "SIGTERM received; stopping" in err and "checkpoints in" in err
        assert not [k for k in kids if Path(f"/proc/{k}").exists()], "a child outlived adp local"
        assert json.loads(rd.heartbeat_path(0).read_text())["state"] == "stopped"
        assert IngestState.load(rd.learner_state_dir) is not None
    finally:
        if p.poll() is None:
            kids = kids or _children(p.pid)
            p.kill()
            p.wait()
        for k in kids:  # a failed test leaves no orphan running
            with contextlib.suppress(ProcessLookupError):
                os.kill(k, signal.SIGKILL)


@pytest.mark.slow
def test_actor_signal_as_its_writer_is_made_leaves_no_temporary_file(
    tmp_path: Path, generated_worlds: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The stop signal lands right after the episode's temporary file is made, before the
    # block that discards it on a stop (a loaded machine's timing, made certain here).
    import actors.actor as actor_module
    from actors.actor import STOP_SIGNALS, Actor
    from adp.transport import EpisodeWriter

    class SignalledWriter(EpisodeWriter):
        def __init__(self, *args: object, **kwargs: object) -> None:
            super().__init__(*args, **kwargs)  # type: ignore[arg-type]
            assert self.temp_path.exists()
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(actor_module, "EpisodeWriter", SignalledWriter)
    saved = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    rd = make_run(tmp_path, generated_worlds)
    try:
        assert Actor(rd.path, 0).run() == 0
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
    assert list(rd.actor_transitions_dir(0).iterdir()) == []
    assert json.loads(rd.heartbeat_path(0).read_text())["state"] == "stopped"


class _LostTerminal:
    """A stderr whose writes fail once the terminal has gone (EIO), as after a hang-up."""

    def __init__(self) -> None:
        self.gone = False
        self.text: list[str] = []

    def isatty(self) -> bool:
        return False

    def write(self, text: str) -> int:
        if self.gone:
            raise OSError(5, "Input/output error")
        self.text.append(text)
        return len(text)

    def flush(self) -> None:
        if self.gone:
            raise OSError(5, "Input/output error")


def test_adp_local_stops_its_processes_when_the_terminal_is_gone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # SIGHUP because the terminal hung up: the writes of the stop path fail, and the learner
    # and actors (their own sessions: nothing else reaches them) must still be stopped.
    import cluster.local as local

    out = _LostTerminal()
    stopped: list[bool] = []

    class Run:
        def __init__(self, rd: RunDir, actors: int) -> None:
            self.procs: list[object] = []

        def start(self) -> None:
            out.gone = True  # the terminal hangs up
            os.kill(os.getpid(), signal.SIGHUP)  # held back until every process is started
            self.procs.append("learner")

        def failed(self) -> None:
            return None

        def all_exited(self) -> bool:
            return False

        def refresh(self) -> local.LocalStatus:
            return local.LocalStatus()

        def stop(self, _out: object) -> None:
            stopped.append(bool(self.procs))

    monkeypatch.setattr(local, "LocalRun", Run)
    saved = {s: signal.signal(s, signal.SIG_DFL) for s in local.STOP_SIGNALS}
    try:
        cfg = load_config(REPO / "configs" / "debug.yaml")
        rc = local.run_local(cfg, tmp_path / "run", budget=600.0, out=out)  # type: ignore[arg-type]
        after = {s: signal.getsignal(s) for s in local.STOP_SIGNALS}
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
    assert stopped == [True]  # once, with the process started before the signal was raised
    assert out.text and not any("stopp" in t for t in out.text)  # said after the terminal went
    assert rc == 128 + signal.SIGHUP
    assert after == {s: signal.SIG_DFL for s in local.STOP_SIGNALS}  # put back (a library call)
