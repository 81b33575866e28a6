"""Synthetic episodes shaped like ADPNav's, for the transport tests and benchmark.

The observations imitate the real ones closely enough for compression to behave alike: 720
smooth laser ranges with 1 mm noise, clipped at 3 m and normalised to [-1, 1], then the previous
action, (v, w), the maximum speed and the local and global goal (distance, bearing): 727 + k
values (``adp.envs.observation``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adp.envs.observation import observation_size
from adp.transport.schema import EpisodeInfo
from adp.transport.writer import EpisodeWriter

N_BEAMS = 720
SCAN_CLIP = 3.0
SCHEDULE_PARAMS = ("T", "N", "p", "alpha")
MAX_KNOTS = 22


@dataclass(frozen=True)
class SyntheticEpisode:
    """Per-step arrays of one episode, as an actor would pass them to EpisodeWriter."""

    obs: np.ndarray  # (n+1, d) float32
    action: np.ndarray  # (n, k) float32
    reward: np.ndarray  # (n,) float32
    terminated: np.ndarray  # (n,) bool
    truncated: np.ndarray  # (n,) bool
    sim_time: np.ndarray  # (n,) float64
    wall_time: np.ndarray  # (n,) float64
    planner_time: np.ndarray  # (n,) float32
    schedule_params: np.ndarray  # (n, 4) float32
    schedule_dt: list[np.ndarray]  # n arrays of 15..22 dt values
    scans: np.ndarray  # (n, 720) float64, metres
    poses: np.ndarray  # (n, 3) x, y, yaw
    plans: list[np.ndarray]  # n arrays (m, 2)

    @property
    def n(self) -> int:
        return len(self.reward)


def _ranges(rng: np.random.Generator, n: int) -> np.ndarray:
    beams = np.linspace(-2.35619, 2.35619, N_BEAMS)
    phase = rng.uniform(0, 2 * np.pi, (n, 1, 3))
    freq = rng.uniform(1, 6, (1, 1, 3))
    smooth = 1.8 + np.sum(np.sin(freq * beams[None, :, None] + phase), axis=2) * 0.9
    return np.clip(smooth + rng.normal(0, 0.001, (n, N_BEAMS)), 0.1, 30.0)


def synthetic_episode(
    rng: np.random.Generator, n: int = 200, act_dim: int = 4, terminal: str = "truncated"
) -> SyntheticEpisode:
    """A random episode of ``n`` steps ending as ``terminal`` ("terminated" or "truncated")."""
    scans = _ranges(rng, n + 1)
    d = observation_size(act_dim)
    obs = np.empty((n + 1, d), np.float32)
    obs[:, :N_BEAMS] = np.minimum(scans, SCAN_CLIP) / SCAN_CLIP * 2 - 1
    obs[:, N_BEAMS:] = rng.uniform(-1, 1, (n + 1, d - N_BEAMS))
    term = np.zeros(n, bool)
    trunc = np.zeros(n, bool)
    (term if terminal == "terminated" else trunc)[-1] = True
    t = 0.25 * np.arange(n)
    params = np.column_stack(
        [
            rng.uniform(1.6, 2.2, n),
            rng.integers(15, 23, n),
            rng.uniform(1.0, 1.7, n),
            rng.uniform(0, 0.6, n),
        ]
    )
    dts = [np.full(int(k), T / int(k)) for T, k in params[:, :2]]
    return SyntheticEpisode(
        obs=obs,
        action=rng.uniform(-1, 1, (n, act_dim)).astype(np.float32),
        reward=rng.normal(-0.5, 1.0, n).astype(np.float32),
        terminated=term,
        truncated=trunc,
        sim_time=t,
        wall_time=1.8e9 + np.cumsum(rng.uniform(0.01, 0.05, n)),
        planner_time=rng.uniform(0.002, 0.02, n).astype(np.float32),
        schedule_params=params.astype(np.float32),
        schedule_dt=dts,
        scans=scans[:n],
        poses=np.column_stack(
            [rng.uniform(-4, 0, n), rng.uniform(2, 13, n), rng.uniform(-np.pi, np.pi, n)]
        ),
        plans=[rng.uniform(-4, 13, (20, 2)) for _ in range(n)],
    )


def write_synthetic(
    path: str | Path,
    ep: SyntheticEpisode,
    *,
    foxglove: bool = True,
    compression: str = "lz4",
    actor_id: int = 3,
    world_id: int = 42,
    policy_version: int = 7,
    episode_index: int = 11,
    seed: int = 1234,
    config_hash: str = "cfg-0123abcd",
    extra: dict[str, float] | None = None,
) -> EpisodeInfo:
    """Write ``ep`` through EpisodeWriter, as an actor would (``extra``: more summary values,
    such as the actor's ``score``); return the summary."""
    w = EpisodeWriter(
        path,
        obs_dim=ep.obs.shape[1],
        act_dim=ep.action.shape[1],
        config_hash=config_hash,
        actor_id=actor_id,
        world_id=world_id,
        policy_version=policy_version,
        episode_index=episode_index,
        seed=seed,
        schedule_params=SCHEDULE_PARAMS,
        max_knots=MAX_KNOTS,
        foxglove=foxglove,
        compression=compression,
    )
    with w:
        for t in range(ep.n):
            w.add_visualisation(ep.sim_time[t], ep.scans[t], tuple(ep.poses[t]), ep.plans[t])
            w.add_step(
                ep.obs[t],
                ep.action[t],
                ep.reward[t],
                ep.obs[t + 1],
                ep.terminated[t],
                ep.truncated[t],
                sim_time=ep.sim_time[t],
                planner_time=ep.planner_time[t],
                wall_time=ep.wall_time[t],
                schedule_params=ep.schedule_params[t],
                schedule_dt=ep.schedule_dt[t],
            )
        return w.close(
            success=bool(ep.terminated[-1]),
            collision=False,
            timeout=bool(ep.truncated[-1]),
            extra={"method": "synthetic", **(extra or {})},
        )
