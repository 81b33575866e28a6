"""Reading transition files: whole episodes as numpy arrays, summaries alone, full checks.

- :func:`read_episode` (the learner, the tests): validates the footer and summary CRCs, the
  metadata CRC and the CRC of the one chunk it decompresses, and returns an :class:`Episode`.
- :func:`read_info` (the dashboard): only footer, summary and metadata record.
- :func:`verify_file`: a full linear pass over every record and CRC of the file.

Which files are complete episodes is the run directory's business (``adp.rundir``).

Every failure caused by the file's content (truncation, corruption, a future schema version)
raises :class:`adp.errors.TransportError` naming the file.
"""

from __future__ import annotations

import io
import json
import os
import struct
import zlib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.records import Metadata

from adp.errors import TransportError
from adp.transport import foxglove as fx
from adp.transport.schema import (
    METADATA_NAME,
    SCHEMA_VERSION,
    TRANSITIONS_TOPIC,
    EpisodeInfo,
    decode_block,
)

_MAGIC = b"\x89MCAP0\r\n"
_FOOTER = struct.Struct("<BQQQI")  # opcode, record length, summary_start, offset_start, crc
_TAIL = _FOOTER.size + len(_MAGIC)

try:  # the decompressor's own error type, when it is importable
    from zstandard import ZstdError as _ZstdError
except ImportError:  # pragma: no cover - zstandard is a dependency of mcap
    _ZstdError = ValueError  # type: ignore[assignment,misc]

# What a damaged file can make the mcap library raise.  Anything else is a bug, not bad data.
_DECODE_ERRORS = (
    McapError,
    struct.error,
    ValueError,
    KeyError,
    IndexError,
    EOFError,
    RuntimeError,
    OverflowError,
    UnicodeDecodeError,
    _ZstdError,
)


@dataclass(frozen=True)
class Episode:
    """One episode's transitions as stacked arrays plus its summary.

    ``arrays`` holds (n = number of transitions, d = obs_dim, k = act_dim):
    ``obs`` (n, d) float32, ``next_obs`` (n, d) float32, ``action`` (n, k) float32,
    ``reward`` (n,) float32, ``terminated`` / ``truncated`` (n,) bool, ``step`` (n,) int64,
    ``sim_time`` / ``wall_time`` (n,) float64, ``planner_time`` (n,) float32,
    ``schedule_params`` (n, P) float32, ``schedule_len`` (n,) uint16, ``schedule_dt`` (n, K)
    float32, and ``actor_id`` / ``world_id`` / ``policy_version`` / ``episode_index`` (n,)
    int64.  The arrays are read-only views of one buffer; copy before modifying.
    """

    path: Path
    info: EpisodeInfo
    arrays: Mapping[str, np.ndarray]

    def __len__(self) -> int:
        return self.info.length

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]


@contextmanager
def _as_transport_error(path: Path, what: str) -> Iterator[None]:
    try:
        yield
    except TransportError:
        raise
    except _DECODE_ERRORS as exc:
        raise TransportError(f"{path}: {what}: {type(exc).__name__}: {exc}") from exc


def _check_tail(f: IO[bytes], path: Path) -> None:
    """Check the end magic and the summary CRC (the mcap reader checks neither)."""
    size = f.seek(0, io.SEEK_END)
    if size < len(_MAGIC) + _TAIL:
        raise TransportError(f"{path}: {size} bytes is too short for an MCAP file (truncated?)")
    f.seek(0)
    if f.read(len(_MAGIC)) != _MAGIC:
        raise TransportError(f"{path}: no MCAP start magic: not an MCAP file")
    f.seek(size - _TAIL)
    tail = f.read(_TAIL)
    if tail[-len(_MAGIC) :] != _MAGIC:
        raise TransportError(f"{path}: no MCAP end magic: the file is truncated or not MCAP")
    opcode, length, summary_start, offset_start, crc = _FOOTER.unpack_from(tail)
    if opcode != 0x02 or length != 20:
        raise TransportError(f"{path}: malformed MCAP footer (truncated or corrupt)")
    footer_at = size - _TAIL
    if not 0 < summary_start <= footer_at:
        raise TransportError(
            f"{path}: footer points to a summary at byte {summary_start} of {size} (corrupt)"
        )
    f.seek(summary_start)
    summary = f.read(footer_at - summary_start)
    calc = zlib.crc32(tail[: _FOOTER.size - 4], zlib.crc32(summary))
    if crc != calc:
        raise TransportError(f"{path}: MCAP summary fails its CRC check (corrupt file)")
    f.seek(0)


def _read_info(reader: SeekingReader, path: Path) -> EpisodeInfo:
    summary = reader.get_summary()
    if summary is None:
        raise TransportError(f"{path}: the MCAP file has no summary section")
    found = [m for m in summary.metadata_indexes if m.name == METADATA_NAME]
    if len(found) != 1:
        raise TransportError(
            f"{path}: expected one '{METADATA_NAME}' metadata record, found {len(found)}"
        )
    records = [r for r in reader.iter_metadata() if r.name == METADATA_NAME]
    if len(records) != 1 or not isinstance(records[0], Metadata):
        raise TransportError(f"{path}: the '{METADATA_NAME}' metadata record cannot be read")
    return EpisodeInfo.from_metadata(records[0].metadata, str(path))


def read_info(path: str | os.PathLike[str]) -> EpisodeInfo:
    """The episode summary, reading only the footer, the summary and the metadata record."""
    p = Path(path)
    with _as_transport_error(p, "cannot read the episode summary"), open(p, "rb") as f:
        _check_tail(f, p)
        return _read_info(SeekingReader(f), p)


def read_episode(path: str | os.PathLike[str]) -> Episode:
    """Decode one transition file into an :class:`Episode`."""
    p = Path(path)
    with _as_transport_error(p, "cannot read the transitions"), open(p, "rb") as f:
        _check_tail(f, p)
        reader = SeekingReader(f, validate_crcs=True)
        info = _read_info(reader, p)
        blocks = [
            m.data
            for _, _, m in reader.iter_messages(topics=[TRANSITIONS_TOPIC], log_time_order=False)
        ]
    if len(blocks) != 1:
        raise TransportError(
            f"{p}: expected one message on {TRANSITIONS_TOPIC}, found {len(blocks)}"
        )
    dims, cols = decode_block(blocks[0], str(p))
    expect = (info.length, info.obs_dim, info.act_dim, len(info.schedule_params), info.max_knots)
    got = (dims.n, dims.obs_dim, dims.act_dim, dims.n_params, dims.max_knots)
    if got != expect:
        raise TransportError(
            f"{p}: transition block dims {got} disagree with the episode "
            f"summary {expect} (n, obs_dim, act_dim, n_params, max_knots)"
        )
    n = dims.n
    obs = cols["observations"]
    arrays: dict[str, np.ndarray] = {
        "obs": obs[:-1],
        "next_obs": obs[1:],
        "action": cols["action"],
        "reward": cols["reward"],
        "terminated": cols["terminated"].view(np.bool_),
        "truncated": cols["truncated"].view(np.bool_),
        "step": np.arange(n),
        "sim_time": cols["sim_time"],
        "wall_time": cols["wall_time"],
        "planner_time": cols["planner_time"],
        "schedule_params": cols["schedule_params"],
        "schedule_len": cols["schedule_len"],
        "schedule_dt": cols["schedule_dt"],
    }
    for key in ("actor_id", "world_id", "policy_version", "episode_index"):
        a = np.full(n, getattr(info, key), dtype=np.int64)
        a.flags.writeable = False
        arrays[key] = a
    arrays["step"].flags.writeable = False
    return Episode(path=p, info=info, arrays=arrays)


def verify_file(path: str | os.PathLike[str]) -> EpisodeInfo:
    """Check every byte: data-section, chunk and summary CRCs, every record, every message.

    Slower than :func:`read_episode` (it decompresses and parses the Foxglove chunks too);
    meant for tools and tests, not the ingestion path.
    """
    p = Path(path)
    with _as_transport_error(p, "verification failed"), open(p, "rb") as f:
        _check_tail(f, p)
        f.seek(0)
        reader = NonSeekingReader(f, validate_crcs=True)
        n_blocks = 0
        for _, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic == TRANSITIONS_TOPIC:
                n_blocks += 1
                decode_block(message.data, str(p))
            elif channel.message_encoding == "json":
                json.loads(message.data)
    info = read_episode(p).info
    if n_blocks != 1:
        raise TransportError(f"{p}: expected one transition block, found {n_blocks}")
    return info


@dataclass(frozen=True)
class Visualisation:
    """The robot's poses and chosen plans of one episode, from its Foxglove channels.

    ``pose_time`` (m,) float64 simulated seconds, ``poses`` (m, 3) float64 (x, y, yaw) in the
    world frame; ``plan_time`` (q,) and ``plans`` (q arrays of shape (j, 2)).  All empty when
    the episode was recorded without the Foxglove channels.
    """

    pose_time: np.ndarray
    poses: np.ndarray
    plan_time: np.ndarray
    plans: tuple[np.ndarray, ...]


def read_visualisation(path: str | os.PathLike[str]) -> Visualisation:
    """Decode the ``/robot/pose`` and ``/plan`` channels (the dashboard's episode viewer).

    Reads only the chunks of those channels' messages (the transition block is skipped).
    """
    p = Path(path)
    pose_t: list[float] = []
    poses: list[tuple[float, float, float]] = []
    plan_t: list[float] = []
    plans: list[np.ndarray] = []
    with _as_transport_error(p, "cannot read the Foxglove channels"), open(p, "rb") as f:
        _check_tail(f, p)
        reader = SeekingReader(f, validate_crcs=True)
        topics = [fx.POSE_TOPIC, fx.PLAN_TOPIC]
        for _, channel, message in reader.iter_messages(topics=topics, log_time_order=True):
            if channel.topic == fx.POSE_TOPIC:
                t_ns, x, y, yaw = fx.pose_from_message(message.data)
                pose_t.append(t_ns * 1e-9)
                poses.append((x, y, yaw))
            else:
                t_ns, xy = fx.plan_from_message(message.data)
                plan_t.append(t_ns * 1e-9)
                plans.append(xy)
    return Visualisation(
        pose_time=np.asarray(pose_t, np.float64),
        poses=np.asarray(poses, np.float64).reshape(-1, 3),
        plan_time=np.asarray(plan_t, np.float64),
        plans=tuple(plans),
    )


__all__ = [
    "Episode",
    "SCHEMA_VERSION",
    "Visualisation",
    "read_episode",
    "read_info",
    "read_visualisation",
    "verify_file",
]
