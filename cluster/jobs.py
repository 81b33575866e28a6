"""The record of a run's SLURM jobs: ``<run>/slurm/jobs.json`` (RunDir.slurm_jobs_path).

::

    {"format": "adp-slurm-jobs", "format_version": 1, "run_dir": "...", "config_hash": "...",
     "learner": "12",                       # job id of the learner's current job
     "actor_tasks": {"0": "13", "1": "20"}, # array task -> array job id that now runs it
     "submissions": [{"role": "learner", "job_id": "12", "tasks": null, "reason": "submit",
                      "script": ".../slurm/learner.sbatch", "submitted_at": 1797050000.0}, ...]}

Written atomically after every submission (``adp submit``, ``adp resume``), so ``adp status``
and ``adp cancel`` always find the ids of what is queued.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from adp.fileio import FileFormatError, atomic_write_json, read_json
from adp.rundir import RunDir

FORMAT = "adp-slurm-jobs"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Submission:
    """One sbatch call: which role, which job id, which array tasks (None for the learner)."""

    role: str
    job_id: str
    tasks: tuple[int, ...] | None
    reason: str
    script: str
    submitted_at: float

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["tasks"] = None if self.tasks is None else list(self.tasks)
        return data


@dataclass
class JobsRecord:
    """The current job of every part of a run, and the history of its submissions."""

    run_dir: str
    config_hash: str
    learner: str | None = None
    actor_tasks: dict[int, str] = field(default_factory=dict)
    submissions: list[Submission] = field(default_factory=list)

    def add(
        self, role: str, job_id: str, tasks: list[int] | None, reason: str, script: Path
    ) -> Submission:
        """Note a submission and make its job the current one of its part(s)."""
        sub = Submission(
            role,
            job_id,
            None if tasks is None else tuple(tasks),
            reason,
            str(script),
            round(time.time(), 3),
        )
        self.submissions.append(sub)
        if tasks is None:
            self.learner = job_id
        else:
            self.actor_tasks.update({t: job_id for t in tasks})
        return sub

    def job_ids(self) -> list[str]:
        """The distinct current job ids (learner first, then array jobs ascending)."""
        arrays = sorted(set(self.actor_tasks.values()), key=int)
        return ([self.learner] if self.learner else []) + [a for a in arrays if a != self.learner]

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "run_dir": self.run_dir,
            "config_hash": self.config_hash,
            "learner": self.learner,
            "actor_tasks": {str(t): j for t, j in sorted(self.actor_tasks.items())},
            "submissions": [s.to_dict() for s in self.submissions],
        }

    def save(self, run: RunDir) -> None:
        atomic_write_json(run.slurm_jobs_path, self.to_dict())

    @classmethod
    def load(cls, run: RunDir) -> JobsRecord | None:
        """The run's record, or None if nothing was ever submitted; FileFormatError if corrupt."""
        path = run.slurm_jobs_path
        data = read_json(path, default=None)
        if data is None:
            return None
        try:
            if data.get("format") != FORMAT or data.get("format_version") != FORMAT_VERSION:
                raise ValueError(
                    f"format {data.get('format')!r} version {data.get('format_version')!r}"
                )
            subs = [
                Submission(
                    str(s["role"]),
                    str(s["job_id"]),
                    None if s["tasks"] is None else tuple(int(t) for t in s["tasks"]),
                    str(s["reason"]),
                    str(s["script"]),
                    float(s["submitted_at"]),
                )
                for s in data["submissions"]
            ]
            return cls(
                run_dir=str(data["run_dir"]),
                config_hash=str(data["config_hash"]),
                learner=None if data["learner"] is None else str(data["learner"]),
                actor_tasks={int(t): str(j) for t, j in data["actor_tasks"].items()},
                submissions=subs,
            )
        except (AttributeError, KeyError, TypeError, ValueError) as exc:
            raise FileFormatError(path, f"not an adp jobs record: {exc!r}") from None
