"""JobContext: the one map from SLURM_* environment variables to a process's job context."""

from __future__ import annotations

import gc
import subprocess
import sys
import weakref
from collections.abc import Iterator
from pathlib import Path

import pytest

from adp.jobenv import JobContext, settle_heap


def test_outside_slurm() -> None:
    ctx = JobContext.from_env({"HOME": "/root", "PATH": "/bin"})
    assert not ctx.in_slurm and ctx.label == "local"
    assert ctx.job_id is None and ctx.cpus is None and ctx.restart_count == 0


def test_array_task() -> None:
    env = {
        "SLURM_JOB_ID": "1043",
        "SLURM_ARRAY_JOB_ID": "1000",
        "SLURM_ARRAY_TASK_ID": "43",
        "SLURM_ARRAY_TASK_COUNT": "75",
        "SLURM_JOB_NAME": "barn-actors",
        "SLURMD_NODENAME": "node07",
        "SLURM_CPUS_PER_TASK": "2",
        "SLURM_CPUS_ON_NODE": "64",
        "SLURM_RESTART_COUNT": "3",
        "SLURM_SUBMIT_DIR": "/home/u/adp",
        "SLURM_JOB_PARTITION": "cpu",
    }
    ctx = JobContext.from_env(env)
    assert ctx == JobContext(
        job_id="1043",
        array_job_id="1000",
        array_task_id=43,
        array_task_count=75,
        job_name="barn-actors",
        node="node07",
        cpus=2,  # per task wins over the whole node
        restart_count=3,
        submit_dir="/home/u/adp",
        partition="cpu",
    )
    assert ctx.in_slurm and ctx.label == "1000_43"
    assert ctx.as_dict()["array_task_id"] == 43


def test_plain_job_cpus_from_node() -> None:
    ctx = JobContext.from_env(
        {"SLURM_JOB_ID": "7", "SLURM_CPUS_ON_NODE": "2(x3)", "SLURM_CPUS_PER_TASK": ""}
    )
    assert ctx.label == "7" and ctx.cpus == 2 and ctx.array_task_id is None


def test_bad_number_names_the_variable() -> None:
    with pytest.raises(ValueError, match=r"SLURM_ARRAY_TASK_ID='x'"):
        JobContext.from_env({"SLURM_JOB_ID": "1", "SLURM_ARRAY_TASK_ID": "x"})


def test_reads_os_environ_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SLURM_JOB_ID", "99")
    monkeypatch.setenv("SLURM_RESTART_COUNT", "1")
    ctx = JobContext.from_env()
    assert ctx.job_id == "99" and ctx.restart_count == 1


@pytest.fixture
def unfrozen() -> Iterator[None]:
    gc.unfreeze()
    yield
    gc.unfreeze()


class _Cycle:
    def __init__(self) -> None:
        self.me = self


def test_settle_heap_exempts_what_exists_and_still_collects_what_comes(unfrozen: None) -> None:
    kept = _Cycle()
    settle_heap()
    assert gc.get_freeze_count() > 0
    # the object alive at settling is out of the collector's generations ...
    assert not any(o is kept for g in (0, 1, 2) for o in gc.get_objects(generation=g))
    # ... and garbage made afterwards is still found
    later = weakref.ref(_Cycle())
    gc.collect()
    assert later() is None


def test_settled_objects_are_freed_at_exit() -> None:
    # Handed back to the collector at exit: the shutdown collection frees what settle_heap
    # exempted (else nanobind, in triton, reports every such object as leaked).
    code = (
        "import sys\n"
        "from adp.jobenv import settle_heap\n"
        "class C:\n"
        "    def __init__(self): self.me = self\n"
        "    def __del__(self): sys.stdout.write('freed\\n'); sys.stdout.flush()\n"
        "C()\n"  # garbage, but of a cycle: left for the collector
        "settle_heap()\n"  # (collected here; make one that lives until exit)
        "c = C()\n"
        "settle_heap()\n"
        "del c\n"  # unreachable now, but frozen: only the exit collection can free it
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["freed", "freed"]


def test_eval_worker_settles_the_heap_once_its_environment_is_built(
    generated_worlds: Path, unfrozen: None
) -> None:
    from adp.evaluation import runner
    from adp.evaluation.runner import EvalPlan

    plan = EvalPlan(
        method="DWA",
        world_dir=generated_worlds,
        world_dir_name="gen",
        world_ids=(0,),
        max_speeds=(1.0,),
        runs=1,
    )
    runner._init_worker(plan, 1)
    try:
        assert gc.get_freeze_count() == 0
        runner._run_task(plan.tasks()[0])
        assert gc.get_freeze_count() > 0
    finally:
        for env, _ in runner._worker["envs"].values():
            env.close()
        runner._worker.clear()


_SIGNAL_AFTER_BLOCK = """
import os, signal, sys
from adp import jobenv
if sys.argv[1] == "program":
    jobenv.exit_ignoring_stop_signals()
with jobenv.stop_signals_noted() as caught:
    os.kill(os.getpid(), signal.SIGUSR1)
assert caught == [signal.SIGUSR1], caught
os.kill(os.getpid(), signal.SIGUSR1)  # after the command's block: its work is done
print("exited on its own")
"""


@pytest.mark.parametrize("mode", ["program", "library"])
def test_a_stop_signal_after_the_commands_block(mode: str) -> None:
    """In the adp program (adp.cli.entry) a stop signal after a command's block of handled
    stop signals is ignored, not its default action, which would kill the process on its way
    out; used as a library (the tests), the block puts the previous handlers back."""
    p = subprocess.run(
        [sys.executable, "-c", _SIGNAL_AFTER_BLOCK, mode],
        capture_output=True,
        text=True,
        timeout=60,
    )
    if mode == "program":
        assert (p.returncode, p.stdout.strip()) == (0, "exited on its own"), p.stderr
    else:
        assert p.returncode == -10 and not p.stdout, (p.returncode, p.stdout, p.stderr)


def test_a_block_puts_a_handler_other_than_the_default_back(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import signal

    from adp import jobenv

    monkeypatch.setattr(jobenv, "_EXITING_IGNORES", True)
    mine = lambda signum, frame: None  # noqa: E731
    # The block leaves the other stop signals ignored, as in the adp program: this test process
    # gets them all back (ignored, they were inherited by every later test's job shell, which
    # then could not trap SIGUSR1 and waited for ever: conftest's guard).
    saved = {s: signal.getsignal(s) for s in jobenv.STOP_SIGNALS}
    signal.signal(signal.SIGUSR2, mine)
    try:
        with jobenv.stop_signals_noted():
            assert signal.getsignal(signal.SIGUSR2) is not mine
        assert signal.getsignal(signal.SIGUSR2) is mine
        was = saved[signal.SIGUSR1]
        assert signal.getsignal(signal.SIGUSR1) is (
            signal.SIG_IGN if was in (signal.SIG_DFL, None) else was
        )
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
