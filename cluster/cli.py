"""The ``adp submit``, ``adp status``, ``adp stop``, ``adp cancel`` and ``adp resume`` commands.

Registered through the ``adp.commands`` entry points (one ``register_*`` function each); the
handlers import :mod:`cluster.submit` / :mod:`cluster.status` only when run, so ``adp --help``
stays cheap.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from adp.cli_options import duration, existing_file, int_in, new_dir, run_dir, run_or_job_dir
from adp.config_cli import OVERRIDES_HELP

if TYPE_CHECKING:
    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]

_RUN_DIR_HELP = "the run directory (as given to, or printed by, `adp submit`)"


def register_submit(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "submit",
        help="submit a training run to SLURM: one learner job and an array of actor jobs",
        description=(
            "Resolve the config, snapshot it into the run directory, render "
            "slurm/learner.sbatch and slurm/actors.sbatch there, submit both with "
            "`sbatch --parsable` and record the job ids in <run>/slurm/jobs.json."
        ),
    )
    p.add_argument(
        "--config",
        required=True,
        type=existing_file("config file"),
        metavar="CONFIG",
        help="the run's config file (configs/*.yaml)",
    )
    p.add_argument(
        "--actors",
        type=int_in(1),
        metavar="N",
        help="number of actors, >= 1 (overrides actors.count; one per array task by default)",
    )
    p.add_argument(
        "--run-dir",
        type=new_dir,
        metavar="DIR",
        help="run directory (default: <run.root>/<run.name> of the config)",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the rendered scripts and submit nothing (no file is written)",
    )
    p.add_argument("overrides", metavar="OVERRIDES", nargs="*", help=OVERRIDES_HELP)
    p.set_defaults(func=_submit)


def register_status(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "status",
        help="states of a SLURM run's jobs, its actors' heartbeats and its latest checkpoint",
        description=(
            "Job states from squeue (finished jobs from accounting or the job-completion log, "
            "else from the run directory), the actors' heartbeat files and checkpoints/latest.json."
        ),
    )
    p.add_argument("run_dir", type=run_dir, metavar="RUN_DIR", help=_RUN_DIR_HELP)
    p.add_argument("--json", action="store_true", help="print the status as one JSON object")
    p.set_defaults(func=_status)


def register_cancel(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "cancel",
        help="scancel a run's pending and running jobs",
        description="Cancel the run's learner job and its live actor tasks (scancel).",
    )
    p.add_argument("run_dir", type=run_dir, metavar="RUN_DIR", help=_RUN_DIR_HELP)
    p.set_defaults(func=_cancel)


def register_stop(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "stop",
        help="ask a run to finish cleanly (the learner takes in the last episodes and publishes)",
        description=(
            "Write the stop request into the run's control file (seen at once on every node, "
            "also through a shared filesystem's cache) and create its STOP file: actors finish "
            "the episode in flight, the learner ingests their last episodes, publishes and "
            "exits, no job requeues itself.  Also takes an evaluation's job folder "
            "(<out>.slurm).  `adp cancel` kills the jobs instead."
        ),
    )
    p.add_argument(
        "run_dir",
        type=run_or_job_dir,
        metavar="RUN_DIR",
        help=_RUN_DIR_HELP + " or an evaluation's job folder (<out>.slurm)",
    )
    p.add_argument(
        "--undo", action="store_true", help="withdraw the stop request (to resume the run)"
    )
    p.set_defaults(func=_stop)


def register_resume(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "resume",
        help="resubmit the parts of a run that are neither pending/running nor finished",
        description=(
            "After a crash, a cancel or the end of a time limit: resubmit the learner if it is "
            "not pending or running, and the actor tasks that are not, as one array "
            "(--array=<tasks>); the processes continue from the run's checkpoints.  Parts that "
            "completed with exit code 0 have finished and are left alone."
        ),
    )
    p.add_argument("run_dir", type=run_dir, metavar="RUN_DIR", help=_RUN_DIR_HELP)
    p.add_argument(
        "--dry-run", action="store_true", help="say what would be resubmitted, submit nothing"
    )
    p.set_defaults(func=_resume)


def _submit(args: argparse.Namespace) -> int:
    from adp.config import load_config
    from cluster.submit import submit_run

    overrides = list(args.overrides)
    if args.actors is not None:
        overrides.append(f"actors.count={args.actors}")
    config = load_config(args.config, overrides)
    from adp.worlds.training import extra_worlds

    extra_worlds(config.run)  # a bad run.extra_worlds fails here, not in every actor job
    run = None if args.run_dir is None else Path(args.run_dir)
    submit_run(config, run, dry_run=args.dry_run)
    return 0


def _status(args: argparse.Namespace) -> int:
    import json

    from adp.rundir import RunDir
    from cluster.status import format_status, run_status

    status = run_status(RunDir.open(args.run_dir))
    if args.json:
        print(json.dumps(status.to_dict(), indent=2))
    else:
        print(format_status(status), end="")
    return 0


def _stop(args: argparse.Namespace) -> int:
    from cluster.submit import stop_run

    stop_run(Path(args.run_dir), undo=args.undo)
    return 0


def _cancel(args: argparse.Namespace) -> int:
    from cluster.submit import cancel_run

    cancel_run(Path(args.run_dir))
    return 0


def _resume(args: argparse.Namespace) -> int:
    from cluster.submit import resume_run

    resume_run(Path(args.run_dir), dry_run=args.dry_run)
    return 0


def register_local(subparsers: Subparsers) -> None:
    p = subparsers.add_parser(
        "local",
        help="train on one machine: one learner and the actors as local processes",
        description=(
            "The local debug mode: starts `adp learner` and `adp actor` as subprocesses with the "
            "same commands and run-directory layout a SLURM run uses, shows a status line, and "
            "stops everything cleanly on Ctrl-C, SIGTERM or SIGHUP (exit 128 + the signal's "
            "number) or when the budget is spent (exit 0). A run started in the background "
            "(where a shell ignores Ctrl-C) is stopped with kill, its default SIGTERM."
        ),
    )
    p.add_argument(
        "--config",
        required=True,
        type=existing_file("config file"),
        metavar="CONFIG",
        help="the run's config file (configs/*.yaml)",
    )
    p.add_argument(
        "--actors",
        type=int_in(1),
        metavar="N",
        help="actor processes, >= 1 (default: local.actors)",
    )
    p.add_argument(
        "--budget",
        type=duration,
        metavar="DURATION",
        help="wall-clock budget > 0, e.g. 90s, 10m, 2h (default: local.budget)",
    )
    p.add_argument(
        "--run-dir",
        type=new_dir,
        metavar="DIR",
        help="run directory (default: <run.root>/<run.name>)",
    )
    p.add_argument("overrides", metavar="OVERRIDES", nargs="*", help=OVERRIDES_HELP)
    p.set_defaults(func=_local)


def _local(args: argparse.Namespace) -> int:
    from adp.config import load_config
    from adp.rundir import RunDir
    from cluster.local import run_local

    overrides = list(args.overrides)
    if args.actors is not None:
        overrides.append(f"local.actors={args.actors}")
        overrides.append(f"actors.count={args.actors}")
    config = load_config(args.config, overrides)
    from adp.worlds.training import training_worlds

    training_worlds(config.run)  # bad worlds fail here, before any process or directory
    budget = args.budget  # seconds, parsed by the option's type
    run_path = Path(args.run_dir) if args.run_dir else RunDir.default_path(config)
    return run_local(config, run_path, budget=budget)
