"""EpisodeWriter: how an actor turns one episode into one transition file, atomically.

The file is written under a temporary name beside the final one (:func:`adp.fileio.temp_path`,
``.<name>.<pid>-<random>.tmp``, which every reader of a shared folder skips), fsynced, and
given its final name on :meth:`EpisodeWriter.close` by a hard link (which, unlike a rename,
refuses to replace an existing episode) followed by removing the temporary name, then the
directory is fsynced.  :meth:`EpisodeWriter.abort` (e.g. on SIGTERM) deletes the temporary
file.  A final-named file therefore always holds a complete episode.

Steps are buffered in memory (an episode of 200 steps of 730 floats is about 0.6 MB) and the
transition block is written at close; the optional Foxglove messages stream to the temporary
file as they come.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer

from adp.errors import TransportError
from adp.fileio import fsync_dir, is_temp, temp_path
from adp.transport import foxglove as fx
from adp.transport.schema import (
    METADATA_NAME,
    SCHEMA_VERSION,
    TRANSITIONS_ENCODING,
    TRANSITIONS_SCHEMA,
    TRANSITIONS_TOPIC,
    Dims,
    EpisodeInfo,
    encode_block,
    layout_document,
)

_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def _ns(t: float) -> int:
    return max(0, int(round(t * 1e9)))


def _vector(value: Any, size: int, what: str, step: int) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float32)
    if arr.shape != (size,):
        raise ValueError(f"step {step}: {what} has shape {arr.shape}, expected ({size},)")
    if not np.isfinite(arr).all():
        raise ValueError(
            f"step {step}: {what} has non-finite entries at "
            f"{np.flatnonzero(~np.isfinite(arr))[:5].tolist()}"
        )
    return arr


class EpisodeWriter:
    """Write one episode to ``final_path`` (see the module docstring for the protocol).

    Args:
        final_path: the episode's path, e.g. from the run-directory layout.
        obs_dim, act_dim: observation and action sizes, recorded in the file.
        config_hash: hash of the resolved run configuration.
        actor_id, world_id, policy_version, episode_index, seed: the episode's context.
        schedule_params: names of the per-step schedule parameters, e.g. ("T", "N", "p",
            "alpha"); empty when the method has none.
        max_knots: width of the per-step dt-list column (0: no dt list recorded).
        foxglove: record the Foxglove scan / pose / plan channels (add_visualisation).
        compression: MCAP chunk compression: "lz4" (default; the fastest to ingest, see
            benchmarks/transport_bench.py), "zstd" (about 10% smaller files) or "none".
        laser_start_angle, laser_end_angle, laser_offset_x: laser geometry for the scan drawing.
    """

    def __init__(
        self,
        final_path: str | os.PathLike[str],
        *,
        obs_dim: int,
        act_dim: int,
        config_hash: str,
        actor_id: int,
        world_id: int,
        policy_version: int,
        episode_index: int,
        seed: int,
        schedule_params: Sequence[str] = (),
        max_knots: int = 0,
        foxglove: bool = True,
        compression: str = "lz4",
        laser_start_angle: float = fx.LASER_START_ANGLE,
        laser_end_angle: float = fx.LASER_END_ANGLE,
        laser_offset_x: float = fx.LASER_OFFSET_X,
    ) -> None:
        for name, v in (("obs_dim", obs_dim), ("act_dim", act_dim)):
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"EpisodeWriter: {name} must be a positive int, got {v!r}")
        if not isinstance(max_knots, int) or not 0 <= max_knots <= 65535:
            raise ValueError(
                f"EpisodeWriter: max_knots must be an int in [0, 65535], got {max_knots!r}"
            )
        if compression not in _COMPRESSION:
            raise ValueError(
                f"EpisodeWriter: compression must be one of "
                f"{sorted(_COMPRESSION)}, got {compression!r}"
            )
        self.final_path = Path(final_path)
        if is_temp(self.final_path):
            raise ValueError(f"EpisodeWriter: final path {self.final_path} has a temporary name")
        if self.final_path.exists():
            raise FileExistsError(f"EpisodeWriter: {self.final_path} already exists")
        self.temp_path = temp_path(self.final_path)
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.schedule_params = tuple(str(s) for s in schedule_params)
        self.max_knots = max_knots
        self.foxglove = foxglove
        self._context = dict(
            config_hash=str(config_hash),
            actor_id=int(actor_id),
            world_id=int(world_id),
            policy_version=int(policy_version),
            episode_index=int(episode_index),
            seed=int(seed),
        )
        self._laser = (float(laser_start_angle), float(laser_end_angle), float(laser_offset_x))
        self._t0 = time.time()
        self._obs: list[np.ndarray] = []
        self._cols: dict[str, list[Any]] = {
            k: []
            for k in (
                "action",
                "reward",
                "terminated",
                "truncated",
                "sim_time",
                "wall_time",
                "planner_time",
                "schedule_params",
                "schedule_len",
                "schedule_dt",
            )
        }
        self._ended = False
        self._done = False
        self._last_t_ns = 0

        self.temp_path.parent.mkdir(parents=True, exist_ok=True)
        try:
            # "x": never write through a temporary name that somehow exists already.
            self._file = open(self.temp_path, "xb")  # noqa: SIM115 - closed in close/abort
        except FileExistsError:
            raise  # not ours to remove
        except BaseException:
            # A signal handler's exception at open's return: the file exists, unreferenced.
            self.temp_path.unlink(missing_ok=True)
            raise
        try:
            self._mcap = Writer(
                self._file, compression=_COMPRESSION[compression], enable_data_crcs=True
            )
            self._mcap.start(library=f"adp-transport/{SCHEMA_VERSION}")
            sid = self._mcap.register_schema(
                TRANSITIONS_SCHEMA, TRANSITIONS_ENCODING, layout_document()
            )
            self._block_channel = self._mcap.register_channel(
                TRANSITIONS_TOPIC,
                TRANSITIONS_ENCODING,
                sid,
                {"schema_version": str(SCHEMA_VERSION)},
            )
            self._fx_channels: dict[str, int] = {}
            if foxglove:
                for topic, (name, doc) in fx.SCHEMAS.items():
                    fsid = self._mcap.register_schema(name, "jsonschema", doc)
                    self._fx_channels[topic] = self._mcap.register_channel(topic, "json", fsid)
        except BaseException:
            self.abort()
            raise

    def __len__(self) -> int:
        return len(self._cols["reward"])

    def _check_open(self) -> None:
        if self._done:
            raise TransportError(f"EpisodeWriter for {self.final_path} is already closed")

    def add_step(
        self,
        obs: Any,
        action: Any,
        reward: float,
        next_obs: Any,
        terminated: bool,
        truncated: bool,
        *,
        sim_time: float,
        planner_time: float,
        wall_time: float | None = None,
        schedule_params: Any = None,
        schedule_dt: Any = None,
    ) -> None:
        """Record one transition.  ``obs`` must equal the previous step's ``next_obs``.

        ``sim_time`` is the simulated time of ``obs`` (s), ``planner_time`` the planner's time
        during the step (s), ``wall_time`` the Unix time at the end of the step (default now).
        ``schedule_params`` (len(schedule_params) values) and ``schedule_dt`` (at most
        max_knots values) describe the dynamics schedule used; each is required exactly when
        its width is non-zero.
        """
        self._check_open()
        t = len(self)
        if self._ended:
            raise ValueError(f"step {t}: the episode already ended (terminated or truncated)")
        o = _vector(obs, self.obs_dim, "obs", t)
        if self._obs and not np.array_equal(o, self._obs[-1]):
            raise ValueError(
                f"step {t}: obs differs from the next_obs of step {t - 1}; "
                "transitions of one episode must chain"
            )
        o2 = _vector(next_obs, self.obs_dim, "next_obs", t)
        a = _vector(action, self.act_dim, "action", t)
        r = float(reward)
        if not math.isfinite(r):
            raise ValueError(f"step {t}: reward is {r}")
        for what, v in (("sim_time", sim_time), ("planner_time", planner_time)):
            if not math.isfinite(float(v)) or float(v) < 0:
                raise ValueError(f"step {t}: {what} must be finite and >= 0, got {v!r}")
        if self._cols["sim_time"] and float(sim_time) < self._cols["sim_time"][-1]:
            raise ValueError(
                f"step {t}: sim_time {sim_time} is before the previous step's "
                f"{self._cols['sim_time'][-1]}"
            )
        p = self._schedule_params(schedule_params, t)
        dt, n_dt = self._schedule_dt(schedule_dt, t)

        if not self._obs:
            self._obs.append(o)
        self._obs.append(o2)
        c = self._cols
        c["action"].append(a)
        c["reward"].append(r)
        c["terminated"].append(bool(terminated))
        c["truncated"].append(bool(truncated))
        c["sim_time"].append(float(sim_time))
        c["wall_time"].append(time.time() if wall_time is None else float(wall_time))
        c["planner_time"].append(float(planner_time))
        c["schedule_params"].append(p)
        c["schedule_len"].append(n_dt)
        c["schedule_dt"].append(dt)
        self._ended = bool(terminated) or bool(truncated)

    def _schedule_params(self, value: Any, t: int) -> np.ndarray:
        n = len(self.schedule_params)
        if value is None:
            if n:
                raise ValueError(f"step {t}: schedule_params {self.schedule_params} are required")
            return np.zeros(0, np.float32)
        return _vector(value, n, "schedule_params", t)

    def _schedule_dt(self, value: Any, t: int) -> tuple[np.ndarray, int]:
        out = np.zeros(self.max_knots, np.float32)
        if value is None:
            if self.max_knots:
                raise ValueError(f"step {t}: schedule_dt is required (max_knots={self.max_knots})")
            return out, 0
        dt = np.asarray(value, dtype=np.float32).reshape(-1)
        if dt.size > self.max_knots:
            raise ValueError(
                f"step {t}: schedule_dt has {dt.size} entries, more than max_knots={self.max_knots}"
            )
        if not (np.isfinite(dt).all() and (dt > 0).all()):
            raise ValueError(f"step {t}: schedule_dt entries must be finite and > 0")
        out[: dt.size] = dt
        return out, int(dt.size)

    def add_visualisation(
        self, sim_time: float, scan: Any, pose: Sequence[float], plan_xy: Any
    ) -> None:
        """Record the Foxglove view of one decision (no-op when foxglove=False).

        ``scan``: laser ranges in metres; ``pose``: robot (x, y, yaw) in the world frame
        (m, m, rad); ``plan_xy``: the chosen trajectory's (m, 2) positions in the world frame.
        """
        self._check_open()
        if not self.foxglove:
            return
        ranges = np.asarray(scan, dtype=np.float64).reshape(-1)
        if len(pose) != 3:
            raise ValueError(f"add_visualisation: pose must be (x, y, yaw), got {pose!r}")
        x, y, yaw = (float(v) for v in pose)
        plan = np.asarray(plan_xy, dtype=np.float64)
        if plan.ndim != 2 or plan.shape[1] != 2:
            raise ValueError(f"add_visualisation: plan_xy must have shape (m, 2), got {plan.shape}")
        t_ns = _ns(float(sim_time))
        self._last_t_ns = max(self._last_t_ns, t_ns)
        start, end, off = self._laser
        msgs = (
            (fx.SCAN_TOPIC, fx.scan_message(t_ns, ranges, x, y, yaw, start, end, off)),
            (fx.POSE_TOPIC, fx.pose_message(t_ns, x, y, yaw)),
            (fx.PLAN_TOPIC, fx.plan_message(t_ns, plan)),
        )
        for topic, data in msgs:
            self._mcap.add_message(
                self._fx_channels[topic], log_time=t_ns, data=data, publish_time=t_ns
            )

    def close(
        self,
        *,
        success: bool,
        collision: bool,
        timeout: bool,
        sim_end_time: float | None = None,
        extra: Mapping[str, Any] | None = None,
    ) -> EpisodeInfo:
        """Finish the file, fsync it and rename it to the final path; return its summary.

        At most one of success / collision / timeout may be true.  ``sim_end_time`` is the
        simulated time at the end of the last step (default: last sim_time + the mean step).
        """
        self._check_open()
        n = len(self)
        try:
            if n == 0:
                raise ValueError(f"{self.final_path}: cannot close an episode with no steps")
            if not self._ended:
                raise ValueError(
                    f"{self.final_path}: the last step is neither terminated nor truncated"
                )
            if int(bool(success)) + int(bool(collision)) + int(bool(timeout)) > 1:
                raise ValueError(
                    f"{self.final_path}: at most one of success={success}, "
                    f"collision={collision}, timeout={timeout} may be true"
                )
        except ValueError:
            self.abort()
            raise
        c = self._cols
        sim = np.asarray(c["sim_time"], np.float64)
        if sim_end_time is None:
            step = float(np.mean(np.diff(sim))) if n > 1 else 0.0
            sim_end_time = float(sim[-1]) + step
        columns = {
            "observations": np.stack(self._obs),
            "action": np.stack(c["action"]),
            "reward": np.asarray(c["reward"], np.float32),
            "terminated": np.asarray(c["terminated"], np.uint8),
            "truncated": np.asarray(c["truncated"], np.uint8),
            "sim_time": sim,
            "wall_time": np.asarray(c["wall_time"], np.float64),
            "planner_time": np.asarray(c["planner_time"], np.float32),
            "schedule_params": np.stack(c["schedule_params"]).reshape(n, -1),
            "schedule_len": np.asarray(c["schedule_len"], np.uint16),
            "schedule_dt": np.stack(c["schedule_dt"]).reshape(n, self.max_knots),
        }
        dims = Dims(n, self.obs_dim, self.act_dim, len(self.schedule_params), self.max_knots)
        info = EpisodeInfo(
            schema_version=SCHEMA_VERSION,
            obs_dim=self.obs_dim,
            act_dim=self.act_dim,
            schedule_params=self.schedule_params,
            max_knots=self.max_knots,
            length=n,
            episode_return=float(np.sum(columns["reward"], dtype=np.float64)),
            success=bool(success),
            collision=bool(collision),
            timeout=bool(timeout),
            sim_duration=float(sim_end_time) - float(sim[0]),
            wall_duration=time.time() - self._t0,
            planner_time_mean=float(np.mean(columns["planner_time"], dtype=np.float64)),
            foxglove=self.foxglove,
            extra=dict(extra or {}),
            **self._context,  # type: ignore[arg-type]
        )
        try:
            meta = info.to_metadata()  # fails early on non-JSON extra values
            # The block gets a chunk of its own so the learner decompresses nothing else.
            self._mcap.flush()
            t_ns = max(self._last_t_ns, _ns(float(sim_end_time)))
            self._mcap.add_message(
                self._block_channel,
                log_time=t_ns,
                data=encode_block(dims, columns),
                publish_time=t_ns,
            )
            self._mcap.flush()
            self._mcap.add_metadata(METADATA_NAME, meta)
            self._mcap.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            os.link(self.temp_path, self.final_path)  # FileExistsError if an episode is there
            os.unlink(self.temp_path)
            fsync_dir(self.final_path.parent)
        except BaseException:
            self.abort()
            raise
        self._done = True
        return info

    def abort(self) -> None:
        """Discard the episode: close and delete the temporary file.  Safe to call twice."""
        self._done = True
        try:
            if not self._file.closed:
                self._file.close()
        except (AttributeError, OSError):
            pass
        try:
            os.unlink(self.temp_path)
        except FileNotFoundError:
            pass

    def __enter__(self) -> EpisodeWriter:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        # Leaving the block without close() (an exception, or the caller forgot) discards.
        if not self._done:
            self.abort()
