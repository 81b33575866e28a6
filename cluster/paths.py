"""Every path of a SLURM job of adp: its script, its log files and its state record.

One :class:`JobPaths` per kind of job (``learner``, ``actors``, ``eval-<name>``).  For a training
run the folders come from :class:`adp.rundir.RunDir` (``slurm/`` and ``logs/``); an evaluation
gets the same layout inside its output folder.  The script, the renderer, ``adp status`` and
the tests all take their paths from here::

    slurm/<role>.sbatch                 the rendered script (kept: `adp resume` resubmits it)
    slurm/<role>.job.json               state record the learner's job script writes
    slurm/<role>-task-<t>.job.json      ... and each array task's
    logs/slurm-<role>-<job>.out|.err    SLURM's stdout / stderr of a job (appended on requeue)
    logs/slurm-<role>-<array>_<t>.out   ... of an array task
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

from adp.errors import AdpError
from adp.rundir import RunDir

LEARNER = "learner"
ACTORS = "actors"
_ROLE_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
# #SBATCH lines and the job shell take these paths unquoted or single-quoted: refuse what breaks
# them (whitespace, quotes, the % of SLURM's filename patterns, shell-expanded characters).
_SAFE_PATH_RE = re.compile(r"[A-Za-z0-9_./+,@=:-]+")


class JobPathError(AdpError, ValueError):
    """A path a job script would carry holds characters that SLURM or the shell would break."""


def check_job_path(path: Path, what: str) -> Path:
    """``path`` made absolute; JobPathError if SLURM or the job's shell could not use it as is."""
    path = Path(path).absolute()
    if not _SAFE_PATH_RE.fullmatch(str(path)):
        raise JobPathError(
            f"{what} {str(path)!r} holds characters a job script cannot carry unquoted "
            "(spaces, quotes, %, $, ...); use a path of letters, digits and ._+,@=:-/"
        )
    return path


@dataclass(frozen=True)
class JobPaths:
    """The files of one kind of job: ``role`` names it, ``array`` says whether it is an array."""

    role: str
    slurm_dir: Path
    logs_dir: Path
    array: bool

    def __post_init__(self) -> None:
        if not _ROLE_RE.fullmatch(self.role):
            raise JobPathError(f"job name must match {_ROLE_RE.pattern}, got {self.role!r}")
        object.__setattr__(self, "slurm_dir", check_job_path(self.slurm_dir, "SLURM folder"))
        object.__setattr__(self, "logs_dir", check_job_path(self.logs_dir, "log folder"))

    @classmethod
    def learner(cls, run: RunDir) -> JobPaths:
        return cls(LEARNER, run.slurm_dir, run.logs_dir, array=False)

    @classmethod
    def actors(cls, run: RunDir) -> JobPaths:
        return cls(ACTORS, run.slurm_dir, run.logs_dir, array=True)

    @classmethod
    def evaluation(cls, folder: str | Path, name: str) -> JobPaths:
        """An evaluation's files in ``folder/slurm`` and ``folder/logs``."""
        folder = Path(folder)
        return cls(f"eval-{name}", folder / "slurm", folder / "logs", array=True)

    @property
    def script(self) -> Path:
        return self.slurm_dir / f"{self.role}.sbatch"

    def _log_pattern(self, suffix: str) -> Path:
        job = "%A_%a" if self.array else "%j"
        return self.logs_dir / f"slurm-{self.role}-{job}.{suffix}"

    @property
    def stdout_pattern(self) -> Path:
        """SLURM's --output pattern (``%j``: job id; ``%A_%a``: array job and task)."""
        return self._log_pattern("out")

    @property
    def stderr_pattern(self) -> Path:
        return self._log_pattern("err")

    def _log(self, suffix: str, job_id: str, task: int | None) -> Path:
        if self.array != (task is not None):
            raise ValueError(f"{self.role}: give an array task id exactly for array jobs")
        job = f"{job_id}_{task}" if task is not None else job_id
        return self.logs_dir / f"slurm-{self.role}-{job}.{suffix}"

    def stdout(self, job_id: str, task: int | None = None) -> Path:
        """The stdout file of job ``job_id`` (for an array: the array job id and a task)."""
        return self._log("out", job_id, task)

    def stderr(self, job_id: str, task: int | None = None) -> Path:
        return self._log("err", job_id, task)

    def record(self, task: int | None = None) -> Path:
        """The state record the job script writes (:mod:`cluster.records` reads it)."""
        if self.array != (task is not None):
            raise ValueError(f"{self.role}: give an array task id exactly for array jobs")
        name = f"{self.role}-task-{task}" if task is not None else self.role
        return self.slurm_dir / f"{name}.job.json"

    @property
    def record_shell(self) -> str:
        """The record's path as the job's shell writes it (the task id expanded at run time)."""
        if not self.array:
            return shlex.quote(str(self.record()))
        prefix = shlex.quote(str(self.slurm_dir / f"{self.role}-task-"))
        return f'{prefix}"${{SLURM_ARRAY_TASK_ID}}".job.json'

    def records(self) -> list[Path]:
        """Every record file of this role present now (temporaries excluded)."""
        if not self.slurm_dir.is_dir():
            return []
        pattern = f"{self.role}-task-*.job.json" if self.array else f"{self.role}.job.json"
        return sorted(p for p in self.slurm_dir.glob(pattern) if not p.name.startswith("."))
