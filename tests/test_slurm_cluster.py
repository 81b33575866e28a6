"""The single-node test cluster itself, and the job scripts' signal handling under real SLURM.

Marked ``slurm``: they need root (the helper installs slurm-wlm and munge with apt-get when
absent) and take some seconds each.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from slurm_cluster import (  # noqa: F401
    MARKER,
    SlurmCluster,
    release_requeued,
    send_time_limit_signal,
    slurm_cluster_fixture,
    wait_until,
)

from adp.config import load_config
from adp.rundir import RunDir
from cluster.paths import JobPaths
from cluster.render import render_learner
from cluster.slurmcli import JobInfo, sbatch, squeue_all

pytestmark = pytest.mark.slurm
REPO = Path(__file__).resolve().parents[1]
HELPER = Path(__file__).resolve().parent / "slurm_cluster.py"


def job(job_id: str, task: int | None = None) -> JobInfo | None:
    for info in squeue_all():
        if task is None and info.job_id == job_id and info.array_job_id is None:
            return info
        if task is not None and info.array_job_id == job_id and info.task == task:
            return info
    return None


def ended(job_id: str, task: int | None = None) -> JobInfo | None:
    info = job(job_id, task)
    return info if info is not None and not info.active else None


def test_cluster_runs_a_job_and_an_array(slurm_cluster: SlurmCluster, tmp_path: Path) -> None:
    out = subprocess.run(
        [
            "sbatch",
            "--parsable",
            "-o",
            f"{tmp_path}/job-%j.out",
            "--wrap",
            "echo hello $SLURM_JOB_ID",
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    single = out.strip()
    script = tmp_path / "array.sbatch"
    script.write_text(
        f"#!/bin/bash\n#SBATCH --array=0-2\n#SBATCH -o {tmp_path}/arr-%A_%a.out\n"
        'echo "task $SLURM_ARRAY_TASK_ID of $SLURM_ARRAY_TASK_COUNT"\n'
    )
    array = sbatch(script)
    info = wait_until(lambda: ended(single), 60, f"job {single} to end")
    assert info.state == "COMPLETED" and info.exit_code == 0
    assert (tmp_path / f"job-{single}.out").read_text() == f"hello {single}\n"
    for task in range(3):
        info = wait_until(lambda t=task: ended(array, t), 60, f"task {array}_{task} to end")  # type: ignore[misc]
        assert info.state == "COMPLETED"
        text = (tmp_path / f"arr-{array}_{task}.out").read_text()
        assert text == f"task {task} of 3\n"


def test_time_limit_signal_requeues_the_job(slurm_cluster: SlurmCluster, tmp_path: Path) -> None:
    # The signal SLURM sends before the time limit (--signal=B:USR1@s) is sent here by hand, to
    # the batch shell only, as B: does; the job must pass it on, then requeue itself.
    cfg = load_config(REPO / "configs" / "debug.yaml", ["slurm.time=0:10:00"])
    run = RunDir.create(tmp_path / "run", cfg)
    out = tmp_path / "probe"
    out.mkdir()
    command = [sys.executable, str(HELPER), "probe", str(out), "hold"]
    paths = JobPaths.learner(run)
    paths.script.write_text(render_learner(run, cfg, workdir=tmp_path, command=command))
    job_id = sbatch(paths.script)
    probe_log = out / "learner.log"
    wait_until(lambda: probe_log.exists(), 60, "the job's process to start")
    send_time_limit_signal(job_id)

    # Requeued: pending again with one restart, held back (BeginTime) until the test lifts that.
    def requeued() -> JobInfo | None:
        info = job(job_id)
        return info if info is not None and info.restarts == 1 and info.state == "PENDING" else None

    info = wait_until(requeued, 60, "the job to be requeued")
    assert info.state == "PENDING"
    assert json.loads(paths.record().read_text())["state"] == "REQUEUED"
    release_requeued(job_id)
    info = wait_until(lambda: ended(job_id), 60, "the requeued job to end")
    assert info.state == "COMPLETED"
    assert probe_log.read_text().splitlines() == [
        "restart 0: started",
        "restart 0: got SIGUSR1",
        "restart 1: started",
    ]
    record = json.loads(paths.record().read_text())
    assert record["state"] == "COMPLETED" and record["restart_count"] == 1
    assert record["job_id"] == job_id
    err = paths.stderr(job_id).read_text()
    assert "received SIGUSR1" in err and "requeued after the time-limit signal" in err


def test_helper_script_is_safe_to_run_twice(slurm_cluster: SlurmCluster) -> None:
    # A second, separate cluster through the command line, as .ci/run would use it.
    root = Path(tempfile.mkdtemp(prefix="adp-slurm-cli-"))

    def helper(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, str(HELPER), *args, "--dir", str(root)],
            capture_output=True,
            text=True,
            timeout=120,
        )

    try:
        first = helper("start")
        assert first.returncode == 0, first.stderr
        assert first.stdout.strip() == f"export SLURM_CONF={root / 'slurm.conf'}"
        assert (root / "slurm.conf").read_text().splitlines()[0] == MARKER
        cluster = SlurmCluster(root)
        pids = {d: cluster.pid_path(d).read_text() for d in ("munged", "slurmctld", "slurmd")}
        again = helper("start")
        assert again.returncode == 0 and again.stdout == first.stdout
        assert {d: cluster.pid_path(d).read_text() for d in pids} == pids  # nothing restarted
        assert helper("env").stdout == first.stdout
        stopped = helper("stop")
        assert stopped.returncode == 0, stopped.stderr
        assert not any(cluster.daemon_running(d) for d in ("munged", "slurmctld", "slurmd"))
        assert helper("stop").returncode == 0
        assert helper("status").returncode == 1
    finally:
        SlurmCluster(root).stop()  # a no-op unless an assertion above failed
        shutil.rmtree(root, ignore_errors=True)
