"""The SLURM client commands adp runs (sbatch, scancel, squeue, sinfo, sacct), parsed.

Every call goes through :func:`run_slurm`, so a missing command or a rejection becomes one
:class:`SlurmError` that names the command and quotes SLURM's own message.  The parsers accept
both the 22.05 JSON of ``squeue --json`` (plain strings and integers) and later versions'
(state lists, ``{"set", "number"}`` integers, nested exit codes).

Facts these functions rely on (REFERENCE "SLURM on one machine"): ``squeue -j ID`` prints
nothing once a job is done, so jobs are looked up in ``squeue -t all --json`` (everything the
controller still holds, ``MinJobAge`` seconds after the end); without slurmdbd, ``sacct`` works
only as ``sacct -c`` over the filetxt job-completion log, which knows raw job ids but not array
indices.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from adp.errors import AdpError

ACTIVE_STATES = frozenset(
    {
        "PENDING",
        "CONFIGURING",
        "RUNNING",
        "COMPLETING",
        "REQUEUED",
        "REQUEUE_HOLD",
        "REQUEUE_FED",
        "RESIZING",
        "SUSPENDED",
        "SIGNALING",
        "STAGE_OUT",
        "STOPPED",
        "RESV_DEL_HOLD",
    }
)
"""Job states in which a job still holds, or waits for, its place: never resubmitted."""


class SlurmError(AdpError, RuntimeError):
    """A SLURM command is missing, failed, or rejected a job; the message quotes SLURM."""


def require(program: str) -> None:
    """SlurmError unless the SLURM client ``program`` is on PATH."""
    if shutil.which(program) is None:
        raise SlurmError(
            f"{program} not found on PATH: run this on a SLURM login node "
            "(or start the test cluster: python tests/slurm_cluster.py start)"
        )


def run_slurm(argv: Sequence[str], *, timeout: float = 60.0, what: str = "") -> str:
    """Run a SLURM client command and return its stdout; SlurmError on any failure."""
    require(argv[0])
    try:
        proc = subprocess.run(
            list(argv), capture_output=True, text=True, timeout=timeout, check=False
        )
    except subprocess.TimeoutExpired:
        raise SlurmError(f"{' '.join(argv)}: no answer from SLURM within {timeout:.0f} s") from None
    if proc.returncode != 0:
        message = " ".join((proc.stderr or proc.stdout).split()) or "(no message)"
        raise SlurmError(
            f"{what + ': ' if what else ''}{argv[0]} failed (exit code {proc.returncode}): {message}"
        )
    return proc.stdout


def sbatch(script: Path, *, array: str | None = None) -> str:
    """Submit ``script`` (``--parsable``); return the job id.  ``array`` overrides its --array."""
    argv = ["sbatch", "--parsable"]
    if array is not None:
        argv.append(f"--array={array}")
    out = run_slurm([*argv, str(script)], what=f"submitting {script}").strip()
    # --parsable prints "<id>" or "<id>;<cluster>".
    job_id = out.split(";", 1)[0].strip()
    if not job_id.isdigit():
        raise SlurmError(f"sbatch --parsable {script} printed {out!r}, not a job id")
    return job_id


def scancel(job_ids: Iterable[str]) -> None:
    """Cancel the given jobs (``<id>`` or ``<array id>_<task>``)."""
    ids = list(job_ids)
    if ids:
        run_slurm(["scancel", *ids], what="cancelling " + ", ".join(ids))


def partitions() -> list[str]:
    """Names of the cluster's partitions."""
    # --all: hidden partitions count too.
    out = run_slurm(["sinfo", "--all", "-h", "-o", "%R"], what="listing partitions")
    return sorted({line.strip() for line in out.splitlines() if line.strip()})


def check_partition(name: str | None) -> None:
    """SlurmError naming the known partitions if ``name`` is not one of them."""
    if name is None:
        return
    known = partitions()
    if name not in known:
        raise SlurmError(
            f"slurm.partition = {name!r} is not a partition of this cluster "
            f"(partitions: {', '.join(known) or 'none'})"
        )


@dataclass(frozen=True)
class JobInfo:
    """One job or array task as SLURM reports it.

    A pending array shows as one entry with ``tasks`` (the ids still pending) and ``task``
    None; a started task has ``task`` set and its own raw ``job_id``.
    """

    job_id: str
    state: str
    array_job_id: str | None = None
    task: int | None = None
    tasks: frozenset[int] = field(default_factory=frozenset)
    reason: str | None = None
    exit_code: int | None = None
    restarts: int = 0
    name: str | None = None
    node: str | None = None
    source: str = "squeue"

    @property
    def label(self) -> str:
        """``<array>_<task>`` for a task, else the job id."""
        if self.array_job_id is not None and self.task is not None:
            return f"{self.array_job_id}_{self.task}"
        return self.job_id

    @property
    def active(self) -> bool:
        return self.state in ACTIVE_STATES


def parse_task_string(text: str) -> frozenset[int]:
    """``"0-3,7,10-20:5%4"`` -> the task ids (a ``%N`` limit and ``:step`` understood)."""
    text = text.split("%", 1)[0].strip()
    ids: set[int] = set()
    for part in filter(None, (p.strip() for p in text.split(","))):
        span, _, step_text = part.partition(":")
        lo, sep, hi = span.partition("-")
        try:
            start, stop, step = int(lo), int(hi) if sep else int(lo), int(step_text or 1)
        except ValueError:
            raise SlurmError(f"cannot read the array task list {text!r} (at {part!r})") from None
        ids.update(range(start, stop + 1, max(step, 1)))
    return frozenset(ids)


def _number(value: Any) -> int | None:
    # 22.05: plain ints; later: {"set": bool, "infinite": bool, "number": n}.
    if isinstance(value, dict):
        if not value.get("set", True) or value.get("infinite"):
            return None
        value = value.get("number")
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return int(value)


def _state(value: Any) -> str:
    if isinstance(value, list):
        value = value[0] if value else "UNKNOWN"
    return str(value or "UNKNOWN").upper()


def _exit_code(value: Any) -> int | None:
    """The exit code as a shell reports it: the process's code, or 128 + the killing signal."""
    if isinstance(value, dict):  # 23.02+: {"status": [...], "return_code": n, "signal": {...}}
        signal = (
            _number((value.get("signal") or {}).get("id"))
            if isinstance(value.get("signal"), dict)
            else None
        )
        code = _number(value.get("return_code"))
        return 128 + signal if signal else code
    status = _number(value)  # 22.05: the raw wait status
    if status is None:
        return None
    return 128 + (status & 0x7F) if status & 0x7F else (status >> 8) & 0xFF


def parse_squeue_json(text: str) -> list[JobInfo]:
    """The jobs of ``squeue --json`` output."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SlurmError(f"squeue --json printed something that is not JSON: {exc}") from None
    jobs = []
    for raw in data.get("jobs", []) if isinstance(data, dict) else []:
        array_id = _number(raw.get("array_job_id"))
        task = _number(raw.get("array_task_id"))
        task_string = raw.get("array_task_string") or ""
        jobs.append(
            JobInfo(
                job_id=str(raw.get("job_id")),
                state=_state(raw.get("job_state")),
                array_job_id=str(array_id) if array_id else None,
                task=task if array_id else None,
                tasks=parse_task_string(task_string) if array_id and task is None else frozenset(),
                reason=raw.get("state_reason") if raw.get("state_reason") != "None" else None,
                exit_code=_exit_code(raw.get("exit_code")),
                restarts=_number(raw.get("restart_cnt")) or 0,
                name=raw.get("name"),
                node=raw.get("nodes") or None,
            )
        )
    return jobs


def squeue_all() -> list[JobInfo]:
    """Every job of this user the controller still knows, finished ones included."""
    user = os.environ.get("USER") or _user_name()
    return parse_squeue_json(
        run_slurm(["squeue", "-t", "all", "--json", "-u", user], what="querying jobs")
    )


def _user_name() -> str:
    import pwd

    return pwd.getpwuid(os.getuid()).pw_name


_SACCT_FIELDS = "JobID,JobIDRaw,State,ExitCode"


def _sacct_rows(text: str, source: str) -> list[JobInfo]:
    rows = []
    for line in text.splitlines():
        parts = line.strip().split("|")
        if len(parts) < 4 or not parts[1].strip():
            continue
        job_id, raw_id, state, exit_text = (p.strip() for p in parts[:4])
        match = re.fullmatch(r"(\d+)_(\d+)", job_id)
        rc = exit_text.split(":", 1)[0]
        rows.append(
            JobInfo(
                job_id=raw_id,
                # "CANCELLED by 0" -> CANCELLED
                state=state.split()[0].upper() if state else "UNKNOWN",
                array_job_id=match.group(1) if match else None,
                task=int(match.group(2)) if match else None,
                exit_code=int(rc) if rc.isdigit() else None,
                source=source,
            )
        )
    return rows


def sacct_jobs(job_ids: Sequence[str]) -> list[JobInfo]:
    """Finished jobs from accounting: ``sacct`` with slurmdbd, else ``sacct -c`` (job ids only).

    Returns [] when neither is available (no accounting, no completion log); ``job_ids`` are
    array job ids (their tasks are listed) or raw job ids.
    """
    if not job_ids or shutil.which("sacct") is None:
        return []
    ids = ",".join(job_ids)
    common = ["-X", "-P", "-n", "-o", _SACCT_FIELDS, "-j", ids]
    try:
        return _sacct_rows(run_slurm(["sacct", *common], timeout=30), "sacct")
    except SlurmError:
        pass  # e.g. "Slurm accounting storage is disabled": try the job-completion log
    try:
        # sacct -c cannot read array fields and warns about them on stderr; only rows count.
        text = run_slurm(["sacct", "-c", "-P", "-n", "-o", _SACCT_FIELDS, "-j", ids], timeout=30)
    except SlurmError:
        return []
    return _sacct_rows(text, "sacct -c")
