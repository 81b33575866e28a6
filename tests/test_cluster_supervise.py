"""The job scripts' supervision (cluster/slurm/supervise.sh), run by bash directly, without SLURM.

The rendered scripts start stand-in processes (``tests/slurm_cluster.py probe``); the tests
send the batch shell the signals SLURM would send and check that they reach the processes,
that the exit code and the state record say what happened, and that an actor task starts
exactly its actors.  With SLURM: tests/test_slurm_cluster.py (requeue after the signal).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from slurm_cluster import as_slurmstepd_starts_it, wait_until

from adp.config import Config, load_config
from adp.rundir import RunDir
from cluster.paths import JobPaths
from cluster.render import ACTOR_ID, render_actors, render_learner

REPO = Path(__file__).resolve().parents[1]
HELPER = str(Path(__file__).resolve().parent / "slurm_cluster.py")


def config(*overrides: str) -> Config:
    return load_config(REPO / "configs" / "debug.yaml", list(overrides))


def probe_command(out: Path, mode: str) -> list[str]:
    return [sys.executable, HELPER, "probe", str(out), mode]


_started: list[subprocess.Popen[str]] = []


@pytest.fixture(autouse=True)
def _no_leftovers() -> Iterator[None]:
    """Kill what a test started, with its probes (one process group each), even if it failed."""
    yield
    while _started:
        proc = _started.pop()
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def start(script: Path, tmp_path: Path, **env: str) -> subprocess.Popen[str]:
    # No SLURM_* variables from the test's own environment: a bare shell, as on a fresh node.
    base = {k: v for k, v in os.environ.items() if not k.startswith("SLURM")}
    proc = subprocess.Popen(
        ["bash", str(script)],
        cwd=tmp_path,
        env={**base, **env},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=as_slurmstepd_starts_it,  # its signals as slurmstepd leaves them
    )
    _started.append(proc)
    return proc


def log_of(out: Path, name: str = "learner") -> list[str]:
    path = out / f"{name}.log"
    return path.read_text().splitlines() if path.exists() else []


def learner_script(tmp_path: Path, mode: str, *overrides: str) -> tuple[RunDir, Path, Path]:
    cfg = config(*overrides)
    run = RunDir.create(tmp_path / "run", cfg)
    out = tmp_path / "out"
    out.mkdir()
    text = render_learner(run, cfg, workdir=tmp_path, command=probe_command(out, mode))
    script = JobPaths.learner(run).script
    script.write_text(text)
    return run, script, out


def test_time_limit_signal_reaches_the_process_and_exits_124(tmp_path: Path) -> None:
    run, script, out = learner_script(tmp_path, "hold", "slurm.requeue=false")
    proc = start(script, tmp_path)
    wait_until(lambda: "restart 0: started" in log_of(out), 20, "the probe to start")
    record = JobPaths.learner(run).record()
    assert json.loads(record.read_text())["state"] == "RUNNING"
    proc.send_signal(signal.SIGUSR1)
    _, err = proc.communicate(timeout=20)
    assert log_of(out) == ["restart 0: started", "restart 0: got SIGUSR1"]
    assert proc.returncode == 124, err
    data = json.loads(record.read_text())
    assert data["state"] == "TIMEOUT" and data["exit_code"] == 124 and data["signal"] == "USR1"
    assert "received SIGUSR1" in err and "adp resume" in err


def test_stop_file_prevents_requeue(tmp_path: Path) -> None:
    # requeue is on, but the run has a STOP file: no `scontrol requeue`, a plain time-out.
    run, script, out = learner_script(tmp_path, "hold")
    run.stop_path.touch()
    proc = start(script, tmp_path)
    wait_until(lambda: log_of(out), 20, "the probe to start")
    proc.send_signal(signal.SIGUSR1)
    proc.communicate(timeout=20)
    assert proc.returncode == 124
    assert json.loads(JobPaths.learner(run).record().read_text())["state"] == "TIMEOUT"


def test_other_signals_are_passed_on_and_recorded(tmp_path: Path) -> None:
    run, script, out = learner_script(tmp_path, "hold")
    proc = start(script, tmp_path)
    wait_until(lambda: log_of(out), 20, "the probe to start")
    proc.send_signal(signal.SIGTERM)  # what scancel sends
    proc.communicate(timeout=20)
    assert log_of(out)[-1] == "restart 0: got SIGTERM"
    assert proc.returncode == 0
    data = json.loads(JobPaths.learner(run).record().read_text())
    assert data["state"] == "SIGNALLED" and data["signal"] == "TERM"


def test_exit_code_of_the_process_is_the_jobs(tmp_path: Path) -> None:
    run, script, out = learner_script(tmp_path, "exit3")
    proc = start(script, tmp_path, SLURM_JOB_ID="77", SLURM_RESTART_COUNT="2")
    proc.communicate(timeout=20)
    assert proc.returncode == 3
    data = json.loads(JobPaths.learner(run).record().read_text())
    assert data == {
        **data,
        "state": "FAILED",
        "exit_code": 3,
        "job_id": "77",
        "restart_count": 2,
        "role": "learner",
    }
    assert not [p for p in run.slurm_dir.iterdir() if p.name.endswith(".tmp")]


def test_actor_task_starts_its_actors_and_forwards_to_all(tmp_path: Path) -> None:
    # 5 actors, 3 per task: task 1 runs actors 3 and 4 only.
    cfg = config("actors.count=5", "slurm.actors_per_task=3")
    run = RunDir.create(tmp_path / "run", cfg)
    out = tmp_path / "out"
    out.mkdir()
    command = [sys.executable, HELPER, "probe", str(out), "hold"]
    text = render_actors(run, cfg, workdir=tmp_path, command=command)
    assert ACTOR_ID.name in text
    paths = JobPaths.actors(run)
    paths.script.write_text(text)
    proc = start(paths.script, tmp_path, SLURM_ARRAY_TASK_ID="1", SLURM_ARRAY_JOB_ID="50")
    wait_until(lambda: log_of(out, "3") and log_of(out, "4"), 20, "actors 3 and 4 to start")
    time.sleep(0.2)
    assert sorted(p.name for p in out.iterdir()) == ["3.log", "4.log"]
    proc.send_signal(signal.SIGUSR2)
    proc.communicate(timeout=20)
    assert log_of(out, "3")[-1] == log_of(out, "4")[-1] == "restart 0: got SIGUSR2"
    data = json.loads(paths.record(1).read_text())
    assert data["state"] == "SIGNALLED" and data["array_task_id"] == "1"
    assert data["array_job_id"] == "50"
