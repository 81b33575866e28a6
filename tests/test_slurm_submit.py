"""adp submit / status / cancel / resume and submit_eval against the real single-node cluster.

The training processes do not exist yet, so these runs' processes are real adp commands
(``adp config show <run>``), started by the rendered scripts through the ``command`` template
value; a "learner" that must stay running waits for the run's STOP file first.  Everything
else (rendering, sbatch, squeue, scancel, the records, jobs.json) is what a training run uses.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from slurm_cluster import SlurmCluster, slurm_cluster_fixture, wait_until  # noqa: F401

from adp.config import Config, config_hash, load_config
from adp.rundir import RunDir
from cluster.jobs import JobsRecord
from cluster.paths import JobPaths
from cluster.render import WORLD_ID, ShellVar
from cluster.slurmcli import SlurmError, squeue_all
from cluster.status import NOT_QUEUED, RunStatus, run_status
from cluster.submit import cancel_run, submit_eval, submit_run

pytestmark = pytest.mark.slurm
REPO = Path(__file__).resolve().parents[1]
ADP = [sys.executable, "-m", "adp.cli"]
SMALL = [
    "actors.count=3",
    "slurm.time=0:10:00",
    "slurm.mem=200M",
    "slurm.learner_mem=200M",
]


def make_config(*overrides: str) -> Config:
    return load_config(REPO / "configs" / "debug.yaml", [*SMALL, *overrides])


def config_show(run_path: Path) -> list[str]:
    return [*ADP, "config", "show", str(run_path)]


def after_stop_file(run_path: Path, command: list[str]) -> list[str]:
    """``command``, once the run's STOP file exists: a process that runs until it is stopped."""
    wait = 'while [ ! -e "$1" ]; do sleep 0.2; done; shift; exec "$@"'
    return ["sh", "-c", wait, "sh", str(RunDir(run_path).stop_path), *command]


def adp(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*ADP, *args], capture_output=True, text=True, timeout=120)


def queued_ids() -> set[str]:
    return {i.job_id for i in squeue_all()}


def settled(run: RunDir) -> RunStatus | None:
    """The run's status once no part is pending or running."""
    status = run_status(run)
    return None if any(p.active for p in [status.learner, *status.tasks]) else status


@pytest.fixture
def run_path(tmp_path: Path, slurm_cluster: SlurmCluster) -> Iterator[Path]:
    """A run directory path whose jobs are cancelled after the test, whatever happened."""
    path = tmp_path / "run"
    yield path
    if RunDir(path).slurm_jobs_path.exists():
        try:
            cancel_run(path, echo=lambda _: None)
        except SlurmError:
            pass


def test_submit_runs_the_processes_and_status_reports_them(run_path: Path) -> None:
    cfg = make_config()
    lines: list[str] = []
    jobs = submit_run(
        cfg,
        run_path,
        learner_command=config_show(run_path),
        actor_command=config_show(run_path),
        echo=lines.append,
    )
    assert jobs is not None and jobs.learner is not None
    run = RunDir.open(run_path)
    assert run.config == cfg  # the config was snapshot into the run directory
    assert jobs.actor_tasks == dict.fromkeys(range(3), jobs.job_ids()[1])
    assert JobsRecord.load(run) == jobs
    assert f"submitted learner: job {jobs.learner}" in lines[0]
    assert f"adp status {run_path}" in lines[0]
    status = wait_until(lambda: settled(run), 90, "the run's jobs to end")
    for part in [status.learner, *status.tasks]:
        assert (part.state, part.exit_code, part.source) == ("COMPLETED", 0, "squeue")
    # Each process really ran: its SLURM log holds the printed config.
    expected = f"# config hash {config_hash(cfg)}"
    assert expected in JobPaths.learner(run).stdout(jobs.learner).read_text()
    array = jobs.actor_tasks[0]
    for task in range(3):
        assert expected in JobPaths.actors(run).stdout(array, task).read_text()
        record = json.loads(JobPaths.actors(run).record(task).read_text())
        assert record["state"] == "COMPLETED" and record["array_job_id"] == array
    text = adp("status", str(run_path))
    assert text.returncode == 0, text.stderr
    assert f"learner    job {jobs.learner:<10} COMPLETED  [squeue]" in text.stdout
    assert f"actor 2    job {array}_2" in text.stdout and "3 COMPLETED" in text.stdout
    data = json.loads(adp("status", str(run_path), "--json").stdout)
    assert [t["state"] for t in data["tasks"]] == ["COMPLETED"] * 3
    # Finished parts are not resubmitted.
    again = adp("resume", str(run_path))
    assert again.returncode == 0 and "nothing to resume" in again.stdout


def test_status_after_slurm_forgot_the_jobs(
    run_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Once MinJobAge has passed, squeue no longer shows finished jobs; the states then come from
    # the filetxt job-completion log (`sacct -c`, by raw job id: the tasks' ids are in their
    # records).  The test cluster keeps jobs for an hour, so an empty squeue stands in for that.
    jobs = submit_run(
        make_config("actors.count=2"),
        run_path,
        learner_command=config_show(run_path),
        actor_command=[*ADP, "config", "show", "no-such-file.yaml"],  # fails: exit code 2
        echo=lambda _: None,
    )
    assert jobs is not None
    run = RunDir.open(run_path)
    wait_until(lambda: settled(run), 90, "the run's jobs to end")
    monkeypatch.setattr("cluster.status.squeue_all", lambda: [])
    status = run_status(run)
    assert (status.learner.state, status.learner.source) == ("COMPLETED", "sacct -c")
    assert [(t.state, t.exit_code, t.source) for t in status.tasks] == [
        ("FAILED", 2, "sacct -c")
    ] * 2


def test_cancelled_task_is_resubmitted_alone(run_path: Path) -> None:
    # The learner takes both CPUs until the STOP file appears, so the actor tasks stay pending.
    cfg = make_config("slurm.learner_cpus=2")
    jobs = submit_run(
        cfg,
        run_path,
        learner_command=after_stop_file(run_path, config_show(run_path)),
        actor_command=config_show(run_path),
        echo=lambda _: None,
    )
    assert jobs is not None and jobs.learner is not None
    run = RunDir.open(run_path)
    array = jobs.actor_tasks[0]
    wait_until(lambda: run_status(run).learner.state == "RUNNING", 60, "the learner to run")
    status = run_status(run)
    assert [t.state for t in status.tasks] == ["PENDING"] * 3
    text = adp("status", str(run_path)).stdout
    assert "RUNNING" in text and "actor tasks: 3 PENDING" in text

    subprocess.run(["scancel", f"{array}_1"], check=True)
    # A task cancelled while pending leaves no trace in SLURM: the run sees it as not queued.
    wait_until(lambda: run_status(run).tasks[1].state == NOT_QUEUED, 30, "task 1 to go")
    resumed = adp("resume", str(run_path))
    assert resumed.returncode == 0, resumed.stderr
    jobs = JobsRecord.load(run)
    assert jobs is not None
    new_array = jobs.actor_tasks[1]
    assert new_array != array and jobs.actor_tasks[0] == jobs.actor_tasks[2] == array
    assert f"array job {new_array}, tasks 1" in resumed.stdout
    assert [s.reason for s in jobs.submissions] == ["submit", "submit", "resume"]
    assert jobs.submissions[-1].tasks == (1,)
    pending = [i for i in squeue_all() if i.array_job_id == new_array]
    assert [(sorted(i.tasks), i.task) for i in pending] == [([1], None)]  # exactly that task
    status = run_status(run)
    assert status.learner.job == jobs.learner and status.learner.state == "RUNNING"
    assert [t.job for t in status.tasks] == [f"{array}_0", f"{new_array}_1", f"{array}_2"]

    run.stop_path.touch()
    status = wait_until(lambda: settled(run), 90, "the run to end after STOP")
    assert [p.state for p in [status.learner, *status.tasks]] == ["COMPLETED"] * 4
    refused = adp("resume", str(run_path))
    assert refused.returncode == 2 and "STOP" in refused.stderr


def test_cancel_then_resume_everything(run_path: Path) -> None:
    cfg = make_config("actors.count=2")
    command = after_stop_file(run_path, config_show(run_path))
    jobs = submit_run(
        cfg, run_path, learner_command=command, actor_command=command, echo=lambda _: None
    )
    assert jobs is not None
    run = RunDir.open(run_path)
    wait_until(lambda: run_status(run).learner.state == "RUNNING", 60, "the learner to run")
    again = adp("submit", "--config", str(run.config_path), "--run-dir", str(run_path))
    assert again.returncode == 2 and "already has" in again.stderr  # no second submission
    cancelled = adp("cancel", str(run_path))
    assert cancelled.returncode == 0, cancelled.stderr
    status = wait_until(lambda: settled(run), 60, "the cancelled jobs to end")
    assert [p.state for p in [status.learner, *status.tasks]] == ["CANCELLED"] * 3
    resumed = adp("resume", str(run_path))
    assert resumed.returncode == 0, resumed.stderr
    jobs = JobsRecord.load(run)
    assert jobs is not None
    assert [(s.role, s.tasks) for s in jobs.submissions[2:]] == [
        ("learner", None),
        ("actors", (0, 1)),
    ]
    run.stop_path.touch()
    status = wait_until(lambda: settled(run), 90, "the resumed run to end")
    assert [p.state for p in [status.learner, *status.tasks]] == ["COMPLETED"] * 3
    assert status.learner.job == jobs.learner


def test_unknown_partition_is_refused_before_anything(
    tmp_path: Path, slurm_cluster: SlurmCluster
) -> None:
    before = queued_ids()
    path = tmp_path / "run"
    out = adp(
        "submit",
        "--config",
        str(REPO / "configs" / "debug.yaml"),
        "--run-dir",
        str(path),
        "slurm.partition=nosuch",
    )
    assert out.returncode == 2
    assert (
        "slurm.partition = 'nosuch' is not a partition of this cluster (partitions: debug)"
        in out.stderr
    )
    assert not path.exists() and queued_ids() == before


def test_run_dir_with_a_different_config_is_refused(
    tmp_path: Path, slurm_cluster: SlurmCluster
) -> None:
    path = tmp_path / "run"
    RunDir.create(path, make_config())
    before = queued_ids()
    config_file = tmp_path / "other.yaml"
    config_file.write_text("run:\n  name: debug\n  seed: 5\n")
    out = adp("submit", "--config", str(config_file), "--run-dir", str(path), *SMALL)
    assert out.returncode == 2
    assert (
        "already holds a different configuration" in out.stderr and "run.seed: 0 -> 5" in out.stderr
    )
    assert queued_ids() == before and not RunDir(path).slurm_jobs_path.exists()


def test_dry_run_submits_nothing(tmp_path: Path, slurm_cluster: SlurmCluster) -> None:
    before = queued_ids()
    path = tmp_path / "run"
    out = adp(
        "submit",
        "--config",
        str(REPO / "configs" / "debug.yaml"),
        "--actors",
        "4",
        "--run-dir",
        str(path),
        "--dry-run",
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("#!/bin/bash") == 2
    assert (
        "#SBATCH --array=0-3\n" in out.stdout and "#SBATCH --job-name=debug-learner" in out.stdout
    )
    assert queued_ids() == before and not path.exists()


def test_rejected_actor_array_cancels_the_learner(run_path: Path) -> None:
    cfg = make_config("slurm.mem=100T")  # more than the node has: sbatch refuses the actors
    with pytest.raises(
        SlurmError, match=r"Memory specification.*the learner job (\d+) was cancelled"
    ) as err:
        submit_run(cfg, run_path, learner_command=config_show(run_path), echo=lambda _: None)
    learner = err.value.args[0].rsplit("learner job ", 1)[1].split()[0]
    info = wait_until(
        lambda: next((i for i in squeue_all() if i.job_id == learner and not i.active), None),
        30,
        "the learner to be cancelled",
    )
    assert info.state == "CANCELLED"
    assert not RunDir(run_path).slurm_jobs_path.exists()


def test_submit_eval_runs_one_task_per_world(tmp_path: Path, slurm_cluster: SlurmCluster) -> None:
    folder = tmp_path / "eval"
    command: list[str | ShellVar] = ["sh", "-c", 'echo "world $1"', "sh", WORLD_ID]
    job_id = submit_eval(
        make_config(),
        folder,
        name="smoke",
        worlds=[4, 17, 299],
        command=command,
        echo=lambda _: None,
    )
    assert job_id is not None
    paths = JobPaths.evaluation(folder, "smoke")
    for task, world in enumerate([4, 17, 299]):
        info = wait_until(
            lambda t=task: next(  # type: ignore[misc]
                (
                    i
                    for i in squeue_all()
                    if i.array_job_id == job_id and i.task == t and not i.active
                ),
                None,
            ),
            60,
            f"evaluation task {task}",
        )
        assert info.state == "COMPLETED"
        assert paths.stdout(job_id, task).read_text() == f"world {world}\n"
        assert json.loads(paths.record(task).read_text())["state"] == "COMPLETED"
