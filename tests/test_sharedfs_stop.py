"""STOP across a negative-entry cache: two bindfs views of one run directory on one machine,
each remembering "no such file" for 60 s as an NFS client does (``tests/nfsviews.py``).

Run on two cached FUSE views (no fault injection, no SLURM): the learner's view writes the stop
request, the other view is an actor's node or a job script's.  Before the control file, a STOP
created through one view stayed invisible through the other for up to a minute: the learner had
given up its 30 s drain and exited while the actor started another round with its last version,
and a job hit by the time-limit signal requeued itself despite STOP.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from nfsviews import NfsView
from slurm_cluster import as_slurmstepd_starts_it, catches, signal_state

from adp.config import load_config
from adp.rundir import RunDir
from adp.runstate import by_kind, read_metrics
from cluster.paths import JobPaths
from cluster.render import render_learner

REPO = Path(__file__).resolve().parents[1]
ADP = [sys.executable, "-m", "adp.cli"]
HELPER = str(REPO / "tests" / "slurm_cluster.py")


@pytest.fixture
def views(tmp_path: Path) -> Iterator[tuple[Path, Path, Path]]:
    """(backing folder, node A's view, node B's view)."""
    backing = tmp_path / "shared"
    backing.mkdir()
    with NfsView(backing, tmp_path / "node-a") as a, NfsView(backing, tmp_path / "node-b") as b:
        yield backing, a.mount, b.mount


def test_a_stop_written_on_one_node_is_seen_at_once_on_another(views) -> None:
    backing, a, b = views
    RunDir.create(backing / "run", load_config(REPO / "configs" / "debug.yaml"))
    on_a, on_b = RunDir(a / "run"), RunDir(b / "run")
    assert not on_b.stop_requested()  # node B has looked STOP up: "no such file" is cached
    on_a.request_stop()
    assert not on_b.stop_path.exists(), "the view caches the missing STOP (the setting works)"
    assert on_b.stop_requested(), "the control file is read fresh"
    on_a.clear_stop()
    assert not on_b.stop_requested()


def test_a_job_at_its_time_limit_after_stop_does_not_requeue(views, tmp_path: Path) -> None:
    backing, a, b = views
    cfg = load_config(REPO / "configs" / "debug.yaml", ["slurm.requeue=true"])
    RunDir.create(backing / "run", cfg)
    run_b = RunDir(b / "run")  # the job's node
    out = tmp_path / "probe"
    out.mkdir()
    hold = [sys.executable, HELPER, "probe", str(out), "hold"]
    script = JobPaths.learner(run_b).script
    script.write_text(render_learner(run_b, cfg, workdir=tmp_path, command=hold))
    bin_dir = tmp_path / "bin"  # a stand-in scontrol that records a requeue
    bin_dir.mkdir()
    marker = tmp_path / "requeued"
    (bin_dir / "scontrol").write_text(f'#!/bin/sh\necho "$@" >> {marker}\nexit 0\n')
    (bin_dir / "scontrol").chmod(0o755)
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM")}
    env.update(PATH=f"{bin_dir}:{env['PATH']}", SLURM_JOB_ID="41")
    # slurmd runs a batch script from its copy in the node's local spool, not from the shared
    # file system; the job's record, STOP and control files stay on node B's view.
    spool = tmp_path / "spool"
    spool.mkdir()
    local = spool / "job41.sbatch"
    shutil.copyfile(script, local)
    # slurmstepd also starts it with the job signals at their default action and unblocked
    # (slurm_cluster.as_slurmstepd_starts_it).  Twice the shell hung here, its trap never run:
    # an earlier test on the same pytest worker had left SIGUSR1 ignored in it, and a shell
    # cannot trap a signal ignored when it started.
    proc = subprocess.Popen(
        ["bash", str(local)], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=as_slurmstepd_starts_it,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 20
        while not (out / "learner.log").exists():
            assert time.monotonic() < deadline, "the probe did not start"
            time.sleep(0.05)
        assert catches(proc.pid, signal.SIGUSR1), signal_state(proc.pid)
        assert not run_b.stop_path.exists()  # node B caches "no STOP"
        RunDir(a / "run").request_stop()  # the learner's node stops the run
        assert not run_b.stop_path.exists(), "node B still sees no STOP file"
        proc.send_signal(signal.SIGUSR1)  # the time limit
        # a hang guard, not a timing: on a machine whose cores are busy (the suite's other
        # worker, a training) its exit took over 20 s once
        try:
            _, err = proc.communicate(timeout=90)
        except subprocess.TimeoutExpired as hung:
            probe = (out / "learner.log").read_text()
            raise AssertionError(f"the job shell did not exit; its stderr: {hung.stderr!r}; "
                                 f"the probe's log: {probe!r}; the shell's signals: "
                                 f"{signal_state(proc.pid)}") from None  # fmt: skip
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 124, err
    assert not marker.exists(), f"requeued despite STOP: scontrol {marker.read_text()}"
    assert json.loads(JobPaths.learner(run_b).record().read_text())["state"] == "TIMEOUT"


@pytest.mark.slow
def test_the_learner_drains_an_actor_on_another_node_and_no_round_starts_after_its_last_version(
    views, generated_worlds: Path
) -> None:
    backing, a, b = views
    cfg = load_config(
        REPO / "configs" / "debug.yaml",
        [f"run.worlds={generated_worlds}", "run.world_ids=[0]", "env.max_decisions=20",
         "learner.batch_size=32", "learner.warmup_transitions=64", "learner.replay_size=4096",
         "learner.critic_hidden=[64, 64]", "learner.feature_hidden=[32]",
         "learner.critic_warmup_updates=20", "learner.ingest_interval=0.2",
         "learner.max_updates=120", "actors.episodes_per_policy=1", "actors.poll_interval=0.2",
         "actors.poll_max_interval=0.5", "actors.heartbeat_interval=0.5"],
    )  # fmt: skip
    rd = RunDir.create(backing / "run", cfg)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("ADP_FAILPOINT", None)
    learner = subprocess.Popen(
        [*ADP, "learner", "--run-dir", str(a / "run")], env=env, stderr=subprocess.PIPE, text=True
    )
    actor = subprocess.Popen(
        [*ADP, "actor", "--run-dir", str(b / "run"), "--actor-id", "0"], env=env,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        _, learner_err = learner.communicate(timeout=240)
        _, actor_err = actor.communicate(timeout=120)
    finally:
        for p in (learner, actor):
            if p.poll() is None:
                p.kill()
                p.wait()
    assert learner.returncode == 0, learner_err
    assert actor.returncode == 0, actor_err
    assert rd.ready_episodes() == [], "no episode file left behind"
    assert "drain: gave up" not in rd.log_path("learner").read_text()
    records, _ = read_metrics(rd.metrics_path("learner"))
    final = max(c.version for c in by_kind(records, "checkpoint"))
    episodes = by_kind(records, "episode")
    assert all(e.policy_version < final for e in episodes), "no round with the last version"
    beat = json.loads(rd.heartbeat_path(0).read_text())
    assert beat["state"] == "stopped" and beat["episodes_written"] == len(episodes)


def test_adp_stop_asks_a_run_to_stop_and_undo_withdraws_it(tmp_path: Path) -> None:
    rd = RunDir.create(tmp_path / "run", load_config(REPO / "configs" / "debug.yaml"))
    assert rd.control_path.read_bytes() == b"run \n"  # made with the run directory
    done = subprocess.run([*ADP, "stop", str(rd.path)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert rd.control_path.read_bytes() == b"stop\n" and rd.stop_path.exists()
    assert "asked to stop" in done.stdout
    undo = subprocess.run([*ADP, "stop", "--undo", str(rd.path)], capture_output=True, text=True)
    assert undo.returncode == 0 and "withdrawn" in undo.stdout
    assert not rd.stop_requested() and not rd.stop_path.exists()
    bad = subprocess.run([*ADP, "stop", str(tmp_path)], capture_output=True, text=True)
    assert bad.returncode == 2 and "neither a run directory" in bad.stderr


def test_adp_stop_and_undo_on_an_evaluations_job_folder(tmp_path: Path) -> None:
    folder = tmp_path / "dwa.jsonl.slurm"
    (folder / "slurm").mkdir(parents=True)  # what submit_eval makes
    done = subprocess.run([*ADP, "stop", str(folder)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (folder / "control").read_bytes() == b"stop\n" and (folder / "STOP").exists()
    undo = subprocess.run([*ADP, "stop", "--undo", str(folder)], capture_output=True, text=True)
    assert undo.returncode == 0 and "withdrawn" in undo.stdout, undo.stderr
    assert (folder / "control").read_bytes() == b"run \n" and not (folder / "STOP").exists()
