"""sbatch rendering: golden files, strict templates, quoting, array specs, refused values.

Golden files live in tests/golden/sbatch/; a missing one is written and its test fails, saying
so.  To update one: delete it, rerun, review the diff.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from eval_support import GOLDEN, assert_golden

from adp.config import Config, load_config
from adp.rundir import RunDir
from cluster.paths import JobPaths, check_job_path
from cluster.render import (
    WORLD_ID,
    ShellVar,
    array_spec,
    render_actors,
    render_eval,
    render_learner,
    render_template,
    shell_command,
)

REPO = Path(__file__).resolve().parents[1]
SBATCH_GOLDEN = GOLDEN / "sbatch"
WORKDIR = Path("/home/user/adp")
BARN_OVERRIDES = [
    "slurm.partition=gpu",
    "slurm.account=proj42",
    "slurm.qos=normal",
    "slurm.env_setup=source /opt/adp/.venv/bin/activate",
    "slurm.extra_sbatch_lines=['#SBATCH --constraint=a100', '#SBATCH --mail-type=FAIL']",
]


def barn(*extra: str) -> Config:
    return load_config(REPO / "configs" / "barn.yaml", [*BARN_OVERRIDES, *extra])


def debug(*extra: str) -> Config:
    return load_config(REPO / "configs" / "debug.yaml", list(extra))


def bash_syntax_ok(text: str, tmp_path: Path) -> None:
    script = tmp_path / "job.sbatch"
    script.write_text(text)
    proc = subprocess.run(["bash", "-n", str(script)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_learner_cuda_golden(tmp_path: Path) -> None:
    text = render_learner(RunDir("/scratch/runs/barn"), barn(), workdir=WORKDIR)
    assert_golden(SBATCH_GOLDEN / "learner_barn_cuda.sbatch", text)
    assert "#SBATCH --gres=gpu:1\n" in text and "--signal=B:USR1@300" in text
    bash_syntax_ok(text, tmp_path)


def test_actors_golden(tmp_path: Path) -> None:
    cfg = barn("slurm.actors_per_task=3", "slurm.array_parallelism=10")
    text = render_actors(RunDir("/scratch/runs/barn"), cfg, workdir=WORKDIR)
    assert_golden(SBATCH_GOLDEN / "actors_barn.sbatch", text)
    assert "#SBATCH --array=0-24%10\n" in text  # ceil(75 / 3) tasks
    assert "--gres" not in text
    bash_syntax_ok(text, tmp_path)


def test_learner_cpu_golden(tmp_path: Path) -> None:
    cfg = debug("slurm.requeue=false", "slurm.signal=USR2", "slurm.signal_seconds=90")
    text = render_learner(
        RunDir("/scratch/runs/debug"),
        cfg,
        workdir=WORKDIR,
        launcher=["/opt/py/bin/python", "-m", "adp.cli"],
    )
    assert_golden(SBATCH_GOLDEN / "learner_debug_cpu.sbatch", text)
    assert "--gres" not in text and "#SBATCH --no-requeue\n" in text
    assert "#SBATCH --partition" not in text and "#SBATCH --account" not in text
    bash_syntax_ok(text, tmp_path)


def test_eval_golden(tmp_path: Path) -> None:
    paths = JobPaths.evaluation("/scratch/eval/adp-test", "adp-test")
    command: list[str | ShellVar] = [
        "adp",
        "eval",
        "--method",
        "ADP",
        "--worlds",
        WORLD_ID,
        "--out",
        "/scratch/eval/adp-test",
    ]
    text = render_eval(
        debug(),
        paths,
        name="adp-test",
        worlds=[0, 5, 7, 299],
        command=command,
        stop_file=Path("/scratch/eval/adp-test/STOP"),
        workdir=WORKDIR,
    )
    assert_golden(SBATCH_GOLDEN / "eval_debug.sbatch", text)
    assert "ADP_WORLDS=(0 5 7 299)" in text and "#SBATCH --array=0-3\n" in text
    bash_syntax_ok(text, tmp_path)


def test_job_names_and_logs_follow_the_run() -> None:
    cfg = debug("run.name=exp7")
    text = render_learner(RunDir("/data/r"), cfg, workdir=WORKDIR)
    assert "#SBATCH --job-name=exp7-learner\n" in text
    assert "#SBATCH --output=/data/r/logs/slurm-learner-%j.out\n" in text
    assert "#SBATCH --error=/data/r/logs/slurm-learner-%j.err\n" in text
    actors = render_actors(RunDir("/data/r"), cfg, workdir=WORKDIR)
    assert "#SBATCH --job-name=exp7-actors\n" in actors
    assert "#SBATCH --output=/data/r/logs/slurm-actors-%A_%a.out\n" in actors


def test_sbatch_lines_come_before_the_first_command() -> None:
    # sbatch stops reading #SBATCH lines at the first command: extra lines must precede it.
    text = render_actors(RunDir("/r"), barn(), workdir=WORKDIR)
    lines = text.splitlines()
    first_command = next(i for i, line in enumerate(lines) if line and not line.startswith("#"))
    last_sbatch = max(i for i, line in enumerate(lines) if line.startswith("#SBATCH"))
    assert last_sbatch < first_command
    assert lines[first_command] == "source /opt/adp/.venv/bin/activate"


def test_default_command_uses_this_interpreter_without_env_setup() -> None:
    import sys

    text = render_learner(RunDir("/r"), debug(), workdir=WORKDIR)
    assert f"adp_launch {sys.executable} -m adp.cli learner --run-dir /r\n" in text
    actors = render_actors(RunDir("/r"), barn(), workdir=WORKDIR)
    assert 'adp_launch adp actor --run-dir /r --actor-id "$ADP_ACTOR_ID"\n' in actors


def test_template_values_must_match_placeholders() -> None:
    with pytest.raises(KeyError, match="missing values"):
        render_template("learner.sbatch", {"job_name": "x"})
    cfg = debug()
    good = render_learner(RunDir("/r"), cfg, workdir=WORKDIR)
    assert "{{" not in good and "}}" not in good


def test_shell_command_quotes_through_a_real_shell() -> None:
    words: list[str | ShellVar] = [
        "printf",
        "%s\\n",
        "plain",
        "with space",
        "it's",
        "$HOME",
        "a;b",
        ShellVar("X"),
    ]
    line = shell_command(words)
    out = subprocess.run(
        ["bash", "-c", line], capture_output=True, text=True, env={"X": "from env"}
    ).stdout
    assert out.splitlines() == ["plain", "with space", "it's", "$HOME", "a;b", "from env"]
    with pytest.raises(ValueError, match="at least one word"):
        shell_command([])
    with pytest.raises(ValueError, match="line break"):
        shell_command(["echo", "a\nb"])
    with pytest.raises(ValueError, match="shell variable name"):
        ShellVar("lower; rm")


@pytest.mark.parametrize(
    ("ids", "limit", "spec"),
    [
        ([0], 0, "0"),
        (range(75), 0, "0-74"),
        ([3, 1, 2, 7, 9, 10], 0, "1-3,7,9-10"),
        ([5, 5, 6], 4, "5-6%4"),
    ],
)
def test_array_spec(ids: list[int], limit: int, spec: str) -> None:
    assert array_spec(list(ids), limit) == spec


def test_array_spec_refuses_bad_ids() -> None:
    for bad in ([], [-1], [True]):
        with pytest.raises(ValueError, match="array task ids"):
            array_spec(bad)


def test_unsafe_paths_and_names_are_refused() -> None:
    with pytest.raises(ValueError, match="run directory '/tmp/my run'"):
        render_learner(RunDir("/tmp/my run"), debug(), workdir=WORKDIR)
    with pytest.raises(ValueError, match="%"):
        check_job_path(Path("/tmp/100%"), "run directory")
    with pytest.raises(ValueError, match="slurm.account = 'a b'"):
        render_learner(RunDir("/r"), debug("slurm.account=a b"), workdir=WORKDIR)
    with pytest.raises(ValueError, match="evaluation worlds"):
        render_eval(
            debug(),
            JobPaths.evaluation("/e", "x"),
            name="x",
            worlds=[],
            command=["true"],
            stop_file=Path("/e/STOP"),
            workdir=WORKDIR,
        )


def test_job_paths_agree_with_the_script(tmp_path: Path) -> None:
    run = RunDir(tmp_path / "run")
    actors, learner = JobPaths.actors(run), JobPaths.learner(run)
    assert learner.script == run.slurm_script_path("learner")
    assert actors.stdout("12", 3) == run.logs_dir / "slurm-actors-12_3.out"
    assert learner.stderr("40") == run.logs_dir / "slurm-learner-40.err"
    assert actors.record(3) == run.slurm_dir / "actors-task-3.job.json"
    expanded = subprocess.run(
        ["bash", "-c", f"echo {actors.record_shell}"],
        capture_output=True,
        text=True,
        env={"SLURM_ARRAY_TASK_ID": "3"},
    ).stdout.strip()
    assert expanded == str(actors.record(3))
    with pytest.raises(ValueError, match="array task id"):
        learner.record(3)
    with pytest.raises(ValueError, match="array task id"):
        actors.stdout("12")


def test_cli_reports_bad_paths_and_names_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from adp.cli import main

    config = str(REPO / "configs" / "debug.yaml")
    rc = main(["submit", "--config", config, "--run-dir", str(tmp_path / "a b"), "--dry-run"])
    assert rc == 2
    assert "holds characters a job script cannot carry" in capsys.readouterr().err
    run_dir = str(tmp_path / "r")  # never the repository's own runs/ folder
    rc = main(["submit", "--config", config, "--run-dir", run_dir, "--dry-run", "slurm.qos=x;y"])
    assert rc == 2
    assert "slurm.qos = 'x;y' is not a valid SLURM name" in capsys.readouterr().err
    with pytest.raises(ValueError, match="job name"):
        JobPaths.evaluation(tmp_path, "../up")
