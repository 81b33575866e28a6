"""The transition file format (schema version 1): the contract between actors and the learner.

One MCAP file holds one finished episode.  Its parts:

- Topic ``/adp/transitions``: exactly one message, the *transition block* of the whole episode,
  written when the episode closes, in a chunk of its own (so the learner decompresses nothing
  else).  Schema name ``adp.TransitionBlock``, schema encoding ``adp-columnar``; the schema
  record's data is the JSON field table below, so a file describes itself.  Message encoding
  ``adp-columnar``.
- Metadata record ``adp.episode``: the episode summary (see :class:`EpisodeInfo`) as canonical
  JSON under key ``episode``, its CRC-32 under ``crc32`` and the schema version under
  ``schema_version``; the dashboard reads it through the summary index without touching the
  transition block.
- Optional Foxglove channels (``adp.transport.foxglove``): laser scan, robot pose and plan, one
  message per decision, timestamped with simulated time.

The transition block (all little-endian) is a 32-byte header followed by columns::

    offset 0  char[4] magic "ADPT"
           4  uint16  schema version (1)
           6  uint16  reserved, 0
           8  uint32  n          number of transitions (>= 1)
          12  uint32  obs_dim    observation size (ADPNav: 728 + k on the barn plant, 727 + k on ideal)
          16  uint32  act_dim    action size k
          20  uint32  n_params   number of schedule parameters P (4 for (T, N, p, alpha), or 0)
          24  uint32  max_knots  width K of the dt-list column (0 when no dt list is recorded)
          28  uint32  reserved, 0

Each column of :data:`FIELDS` follows in table order, C-contiguous, starting at an offset
rounded up to a multiple of 8; the block ends exactly after the last column.  Observations are
stored once: ``observations`` has n+1 rows, the observation of step t is row t and the next
observation of step t is row t+1 (within an episode next_obs[t] == obs[t+1]; the writer checks
it).  The reader returns ``obs = observations[:-1]`` and ``next_obs = observations[1:]``.
The step index of row t is t (not stored); per-episode context (actor id, world id, policy
version, episode index) lives in the metadata and the reader broadcasts it to per-step arrays.

Integrity: MCAP chunk CRCs (the reader validates the chunk it decompresses), the summary CRC
(validated on every read), a CRC-32 of the summary JSON, and a data-section CRC that
:func:`adp.transport.reader.verify_file` checks over the whole file.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from adp.errors import TransportError

SCHEMA_VERSION = 1
"""Bump on any change of the block layout or of the metadata keys; readers refuse other values."""

TRANSITIONS_TOPIC = "/adp/transitions"
TRANSITIONS_SCHEMA = "adp.TransitionBlock"
TRANSITIONS_ENCODING = "adp-columnar"
METADATA_NAME = "adp.episode"

BLOCK_MAGIC = b"ADPT"
_HEADER = struct.Struct("<4sHHIIIIII")
HEADER_SIZE = _HEADER.size  # 32


@dataclass(frozen=True)
class FieldSpec:
    """One column of the transition block."""

    name: str
    dtype: str
    """numpy dtype string, little-endian."""
    rows: str
    """``"n"`` or ``"n+1"``."""
    cols: str | None
    """Name of the header dimension giving the column width, or None for a 1-D column."""
    unit: str
    doc: str


FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec(
        "observations",
        "<f4",
        "n+1",
        "obs_dim",
        "env units",
        "observations o_0..o_n; o_t is step t's observation, o_(t+1) its next observation",
    ),
    FieldSpec(
        "action",
        "<f4",
        "n",
        "act_dim",
        "normalised [-1, 1]",
        "action taken at step t, as the policy output it (before mapping to planner settings)",
    ),
    FieldSpec("reward", "<f4", "n", None, "reward", "reward received for step t"),
    FieldSpec(
        "terminated",
        "|u1",
        "n",
        None,
        "bool (0/1)",
        "episode ended in a terminal state after step t (goal or collision)",
    ),
    FieldSpec(
        "truncated",
        "|u1",
        "n",
        None,
        "bool (0/1)",
        "episode was cut after step t without a terminal state (time or step limit)",
    ),
    FieldSpec(
        "sim_time",
        "<f8",
        "n",
        None,
        "s (simulated)",
        "simulated time at which o_t was observed and a_t chosen",
    ),
    FieldSpec("wall_time", "<f8", "n", None, "s (Unix time)", "wall-clock time when step t ended"),
    FieldSpec(
        "planner_time",
        "<f4",
        "n",
        None,
        "s (CPU wall)",
        "time spent in the planner during step t (all planner calls of the decision)",
    ),
    FieldSpec(
        "schedule_params",
        "<f4",
        "n",
        "n_params",
        "see metadata schedule_params",
        "dynamics-schedule parameters used at step t, e.g. (T [s], N, p, alpha)",
    ),
    FieldSpec(
        "schedule_len",
        "<u2",
        "n",
        None,
        "count",
        "number of valid entries of schedule_dt at step t",
    ),
    FieldSpec(
        "schedule_dt",
        "<f4",
        "n",
        "max_knots",
        "s",
        "integration intervals dt_1..dt_N of the schedule used at step t; zero-padded",
    ),
)

FIELD_NAMES = tuple(f.name for f in FIELDS)


def layout_document() -> bytes:
    """The schema record's data: the header layout and field table, as JSON."""
    doc = {
        "name": TRANSITIONS_SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "byte_order": "little",
        "header": {
            "size": HEADER_SIZE,
            "fields": [
                "magic[4]='ADPT'",
                "version:u16",
                "reserved:u16",
                "n:u32",
                "obs_dim:u32",
                "act_dim:u32",
                "n_params:u32",
                "max_knots:u32",
                "reserved:u32",
            ],
        },
        "column_alignment": 8,
        "columns": [asdict(f) for f in FIELDS],
        "derived": {
            "obs": "observations[:-1]",
            "next_obs": "observations[1:]",
            "step": "arange(n)",
        },
    }
    return json.dumps(doc, indent=1).encode()


@dataclass(frozen=True)
class Dims:
    """The sizes a block is laid out with."""

    n: int
    obs_dim: int
    act_dim: int
    n_params: int
    max_knots: int

    def shape(self, spec: FieldSpec) -> tuple[int, ...]:
        rows = self.n + 1 if spec.rows == "n+1" else self.n
        if spec.cols is None:
            return (rows,)
        return (rows, int(getattr(self, spec.cols)))


def _align8(x: int) -> int:
    return (x + 7) & ~7


def _offsets(dims: Dims) -> tuple[list[tuple[FieldSpec, int, tuple[int, ...]]], int]:
    out = []
    pos = HEADER_SIZE
    for spec in FIELDS:
        pos = _align8(pos)
        shape = dims.shape(spec)
        out.append((spec, pos, shape))
        pos += math.prod(shape) * np.dtype(spec.dtype).itemsize
    return out, pos


def encode_block(dims: Dims, columns: Mapping[str, np.ndarray]) -> bytes:
    """Lay out ``columns`` (every name of :data:`FIELD_NAMES`, shapes per ``dims``) as a block."""
    layout, total = _offsets(dims)
    buf = bytearray(total)
    _HEADER.pack_into(
        buf,
        0,
        BLOCK_MAGIC,
        SCHEMA_VERSION,
        0,
        dims.n,
        dims.obs_dim,
        dims.act_dim,
        dims.n_params,
        dims.max_knots,
        0,
    )
    for spec, off, shape in layout:
        arr = np.ascontiguousarray(columns[spec.name], dtype=spec.dtype)
        assert arr.shape == shape, (spec.name, arr.shape, shape)
        buf[off : off + arr.nbytes] = arr.tobytes()
    return bytes(buf)


def decode_block(data: bytes, source: str) -> tuple[Dims, dict[str, np.ndarray]]:
    """Read-only numpy views of a block's columns; raise TransportError naming ``source``."""
    if len(data) < HEADER_SIZE:
        raise TransportError(
            f"{source}: transition block of {len(data)} bytes is shorter than "
            f"its {HEADER_SIZE}-byte header"
        )
    magic, version, _, n, obs_dim, act_dim, n_params, max_knots, _ = _HEADER.unpack_from(data)
    if magic != BLOCK_MAGIC:
        raise TransportError(
            f"{source}: transition block has magic {magic!r}, expected {BLOCK_MAGIC!r}"
        )
    if version != SCHEMA_VERSION:
        raise TransportError(
            f"{source}: transition block has schema version {version}; "
            f"this reader supports version {SCHEMA_VERSION}"
        )
    dims = Dims(n, obs_dim, act_dim, n_params, max_knots)
    layout, total = _offsets(dims)
    if total != len(data):
        raise TransportError(
            f"{source}: transition block is {len(data)} bytes but its header "
            f"({dims}) implies {total}"
        )
    cols = {}
    for spec, off, shape in layout:
        count = math.prod(shape)
        cols[spec.name] = np.frombuffer(data, dtype=spec.dtype, count=count, offset=off).reshape(
            shape
        )
    return dims, cols


@dataclass(frozen=True)
class EpisodeInfo:
    """The per-episode summary stored in the ``adp.episode`` metadata record."""

    schema_version: int
    config_hash: str
    actor_id: int
    world_id: int
    policy_version: int
    episode_index: int
    seed: int
    obs_dim: int
    act_dim: int
    schedule_params: tuple[str, ...]
    """Names of the schedule_params columns, e.g. ("T", "N", "p", "alpha"); empty if none."""
    max_knots: int
    length: int
    """Number of transitions."""
    episode_return: float
    """Undiscounted sum of rewards (float64 sum of the float32 rewards)."""
    success: bool
    collision: bool
    timeout: bool
    sim_duration: float
    """Simulated seconds from the first observation to the end of the last step."""
    wall_duration: float
    """Wall-clock seconds from writer creation to close."""
    planner_time_mean: float
    """Mean of the per-step planner_time column, seconds."""
    foxglove: bool
    """Whether the Foxglove visualisation channels were recorded."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Further JSON scalars the actor chose to record (e.g. the method name)."""

    def to_metadata(self) -> dict[str, str]:
        text = json.dumps(asdict(self), sort_keys=True, separators=(",", ":"))
        return {
            "schema_version": str(self.schema_version),
            "episode": text,
            "crc32": f"{zlib.crc32(text.encode()):08x}",
        }

    @classmethod
    def from_metadata(cls, meta: Mapping[str, str], source: str) -> EpisodeInfo:
        version = meta.get("schema_version")
        if version != str(SCHEMA_VERSION):
            raise TransportError(
                f"{source}: transition file has schema version {version!r}; "
                f"this reader supports version {SCHEMA_VERSION}"
            )
        text = meta.get("episode")
        crc = meta.get("crc32")
        if text is None or crc is None:
            raise TransportError(f"{source}: episode metadata lacks the 'episode' or 'crc32' key")
        if f"{zlib.crc32(text.encode()):08x}" != crc:
            raise TransportError(f"{source}: episode metadata fails its CRC check (corrupt file)")
        try:
            raw = json.loads(text)
            raw["schedule_params"] = tuple(raw["schedule_params"])
            info = cls(**raw)
        except (ValueError, TypeError, KeyError) as exc:
            raise TransportError(f"{source}: episode metadata is malformed: {exc}") from exc
        if info.schema_version != SCHEMA_VERSION:
            raise TransportError(
                f"{source}: episode summary has schema version "
                f"{info.schema_version}; this reader supports {SCHEMA_VERSION}"
            )
        return info
