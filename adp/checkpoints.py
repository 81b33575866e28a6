"""The policy checkpoint format: publish, load, the ``latest.json`` pointer, retention.

A run's checkpoint folder (``RunDir.checkpoints_dir``) holds::

    policy-<version>.pt   one published actor (torch.save of plain data, see below)
    latest.json           {"version", "file", "updates", "transitions_seen", "config_hash", ...}
    scores.json           {"<version>": episode score} recorded by the learner (for retention)

``policy-<v>.pt`` is a dict of plain data only (loadable with ``torch.load(weights_only=True)``
and without importing ``learner/``): ``format``, ``format_version``, ``version``, ``updates``,
``transitions_seen``, ``config_hash``, ``created_unix``, ``spec`` (``ActorSpec.to_dict()``:
everything needed to rebuild the network) and ``state_dict`` (the actor's tensors).

Publishing order makes readers safe without locks: the policy file is written under a
temporary name and renamed (``adp.fileio``), then ``latest.json`` is replaced the same way, then
old files are pruned. A reader of ``latest.json`` therefore always finds a complete file; retention
keeps the newest ``keep_last`` versions (plus the best-scoring ones), so the file a reader just
found stays on disk for at least ``keep_last - 1`` further publications, and
``load_latest`` retries once the pointer has moved on.
"""

from __future__ import annotations

import io
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from adp.errors import CheckpointError
from adp.fileio import FileFormatError, atomic_write_bytes, atomic_write_json, is_temp, read_json
from adp.policy import Actor, ActorSpec
from adp.rundir import checkpoint_name, parse_checkpoint_name

FORMAT = "adp-policy"
FORMAT_VERSION = 1
LATEST_NAME = "latest.json"
SCORES_NAME = "scores.json"


@dataclass(frozen=True)
class CheckpointMeta:
    """What a checkpoint says about itself (everything but the weights)."""

    path: Path
    version: int
    updates: int
    transitions_seen: int
    config_hash: str
    created_unix: float
    spec: ActorSpec


def list_versions(checkpoint_dir: str | Path) -> list[int]:
    """Versions of the complete policy files in ``checkpoint_dir``, ascending."""
    folder = Path(checkpoint_dir)
    if not folder.is_dir():
        return []
    found = (parse_checkpoint_name(p.name) for p in folder.iterdir() if not is_temp(p))
    return sorted(v for v in found if v is not None)


def _read_json_checked(path: Path, default: Any) -> Any:
    try:
        return read_json(path, default=default)
    except FileFormatError as exc:
        raise CheckpointError(str(exc)) from None


def read_latest(checkpoint_dir: str | Path) -> dict[str, Any] | None:
    """The ``latest.json`` record, or None when nothing was published yet."""
    path = Path(checkpoint_dir) / LATEST_NAME
    data = _read_json_checked(path, None)
    if data is None:
        return None
    if (
        not isinstance(data, dict)
        or not isinstance(data.get("version"), int)
        or not isinstance(data.get("file"), str)
        or parse_checkpoint_name(data["file"]) != data["version"]
    ):
        raise CheckpointError(f"{path}: not a latest-policy pointer: {data!r}")
    return data


def latest_version(checkpoint_dir: str | Path) -> int | None:
    """Version ``latest.json`` points to, or None when nothing was published yet."""
    data = read_latest(checkpoint_dir)
    return None if data is None else int(data["version"])


def publish_policy(
    checkpoint_dir: str | Path,
    actor: Actor,
    *,
    version: int,
    updates: int,
    transitions_seen: int,
    config_hash: str,
    keep_last: int = 5,
    keep_best: int = 1,
) -> Path:
    """Write ``policy-<version>.pt``, point ``latest.json`` at it, prune old versions.

    ``version`` must be greater than the version ``latest.json`` points to. Returns the path
    of the new policy file.
    """
    folder = Path(checkpoint_dir)
    folder.mkdir(parents=True, exist_ok=True)
    name = checkpoint_name(version)
    current = latest_version(folder)
    if current is not None and version <= current:
        raise CheckpointError(
            f"{folder / name}: version {version} is not newer than the published {current}"
        )
    for label, value in (("updates", updates), ("transitions_seen", transitions_seen)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ValueError(f"publish_policy: {label} must be a non-negative int, got {value!r}")
    created = time.time()
    payload = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "version": version,
        "updates": updates,
        "transitions_seen": transitions_seen,
        "config_hash": str(config_hash),
        "created_unix": created,
        "spec": actor.spec.to_dict(),
        "state_dict": {k: v.detach().to("cpu").clone() for k, v in actor.state_dict().items()},
    }
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    path = folder / name
    atomic_write_bytes(path, buffer.getvalue())
    atomic_write_json(
        folder / LATEST_NAME,
        {
            "version": version,
            "file": name,
            "updates": updates,
            "transitions_seen": transitions_seen,
            "config_hash": str(config_hash),
            "created_unix": created,
        },
    )
    prune_checkpoints(folder, keep_last=keep_last, keep_best=keep_best)
    return path


def load_policy(path: str | Path, *, device: str = "cpu") -> tuple[Actor, CheckpointMeta]:
    """Rebuild the actor stored in ``path``; raises CheckpointError naming the file if it is
    missing, truncated, corrupt, or not a policy checkpoint of a known format version."""
    path = Path(path)
    try:
        data = torch.load(path, map_location=device, weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such checkpoint") from None
    except Exception as exc:  # torch raises many types for corrupt zip/pickle data
        raise CheckpointError(
            f"{path}: unreadable checkpoint ({type(exc).__name__}: {exc})"
        ) from None
    if not isinstance(data, Mapping) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not an {FORMAT} checkpoint")
    if data.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"{path}: checkpoint format version {data.get('format_version')!r} is not supported "
            f"(this adp reads version {FORMAT_VERSION})"
        )
    try:
        spec = ActorSpec.from_dict(data["spec"])
        actor = Actor(spec).to(device)
        actor.load_state_dict(data["state_dict"])
        meta = CheckpointMeta(
            path=path,
            version=int(data["version"]),
            updates=int(data["updates"]),
            transitions_seen=int(data["transitions_seen"]),
            config_hash=str(data["config_hash"]),
            created_unix=float(data["created_unix"]),
            spec=spec,
        )
    except (KeyError, ValueError, TypeError, RuntimeError) as exc:
        raise CheckpointError(
            f"{path}: inconsistent checkpoint ({type(exc).__name__}: {exc})"
        ) from None
    return actor.eval(), meta


def load_latest(
    checkpoint_dir: str | Path, *, device: str = "cpu", attempts: int = 3
) -> tuple[Actor, CheckpointMeta] | None:
    """Load the policy ``latest.json`` points to (None if nothing was published yet).

    If the file vanished between reading the pointer and opening it (pruned after several
    newer publications), the pointer is read again, up to ``attempts`` times.
    """
    folder = Path(checkpoint_dir)
    for attempt in range(attempts):
        data = read_latest(folder)
        if data is None:
            return None
        path = folder / data["file"]
        if path.exists() or attempt == attempts - 1:
            return load_policy(path, device=device)
    raise AssertionError("unreachable")


def read_scores(checkpoint_dir: str | Path) -> dict[int, float]:
    """Recorded episode scores by version (``scores.json``); empty if none yet."""
    path = Path(checkpoint_dir) / SCORES_NAME
    data = _read_json_checked(path, {})
    try:
        return {int(k): float(v) for k, v in data.items()}
    except (AttributeError, ValueError, TypeError):
        raise CheckpointError(f"{path}: not a version -> score map: {data!r}") from None


def record_score(checkpoint_dir: str | Path, version: int, score: float) -> None:
    """Record the episode score of a version (e.g. mean return of the episodes it collected).

    Single writer (the learner); read by retention to keep the best version.
    """
    record_scores(checkpoint_dir, {version: score})


def record_scores(checkpoint_dir: str | Path, scores: Mapping[int, float]) -> None:
    """Record the scores of several versions in one write of ``scores.json`` (a learner
    publishing often must not rewrite the file once per version it ever scored)."""
    folder = Path(checkpoint_dir)
    for version, score in scores.items():
        checkpoint_name(version)  # validates the version
        if not isinstance(score, int | float) or score != score:
            raise ValueError(
                f"record_score: score of version {version} must be a number, got {score!r}"
            )
    if not scores:
        return
    merged = read_scores(folder)
    merged.update({v: float(s) for v, s in scores.items()})
    atomic_write_json(folder / SCORES_NAME, {str(k): v for k, v in sorted(merged.items())})


def prune_checkpoints(
    checkpoint_dir: str | Path, *, keep_last: int = 5, keep_best: int = 1
) -> list[int]:
    """Delete policy files except the newest ``keep_last`` and the ``keep_best`` best-scoring.

    The version ``latest.json`` points to is always kept. Returns the deleted versions.
    """
    if not isinstance(keep_last, int) or keep_last < 1:
        raise ValueError(f"keep_last must be a positive int, got {keep_last!r}")
    if not isinstance(keep_best, int) or keep_best < 0:
        raise ValueError(f"keep_best must be a non-negative int, got {keep_best!r}")
    folder = Path(checkpoint_dir)
    versions = list_versions(folder)
    keep = set(versions[-keep_last:])
    scores = read_scores(folder)
    ranked = sorted((v for v in versions if v in scores), key=lambda v: (-scores[v], -v))
    keep.update(ranked[:keep_best])
    latest = latest_version(folder)
    if latest is not None:
        keep.add(latest)
    deleted = []
    for v in versions:
        if v not in keep:
            (folder / checkpoint_name(v)).unlink(missing_ok=True)
            deleted.append(v)
    return deleted
