"""An actor process: episodes with the latest policy into transition files (``adp actor``).

The loop (paper, "Training Configuration"): load the newest published policy (before the first
checkpoint, the initial policy: the DDP schedule), run at most ``episodes_per_policy`` episodes
with Gaussian exploration noise on the actor's own worlds, write each as one MCAP file (temp
name, renamed when complete), then wait with backoff until a newer version appears.

A policy that cannot be read (ESTALE, EIO, a torn read on a shared filesystem, after the
bounded retries of ``adp.sharedfs``) does not stop the actor: it keeps the policy it has,
says so on stderr and in its heartbeat (``read_failures``, ``last_read_error``), and tries
again at its next poll.  The stop signal is the run's control file (``RunDir.stop_requested``),
read fresh before every episode, so a STOP written on another node is seen at once.

SIGTERM, SIGUSR1 or SIGUSR2 (SLURM preemption, time limit) stop it at once: the episode in flight is
discarded (its temp file removed), the heartbeat says ``stopped``, exit 0.  A restarted actor
continues its episode numbering from its files and heartbeat, never overwriting anything.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np

from actors.exploration import explore, noise_std
from adp import sharedfs
from adp.checkpoints import load_latest, read_latest
from adp.config.schema import Config
from adp.envs.nav_env import ADPNavEnv
from adp.errors import CheckpointError
from adp.fileio import read_json, remove_stale_temps
from adp.jobenv import STOP_SIGNALS, JobContext, settle_heap
from adp.policy import ActorSpec, PolicyRunner, build_actor, set_initial_action
from adp.rundir import RunDir
from adp.runstate import Heartbeat, write_heartbeat
from adp.sim.navigation import to_world_frame
from adp.transport import EpisodeWriter
from adp.watch import DirWatcher, checkpoint_watcher
from adp.worlds.score import run_score
from adp.worlds.training import WorldRef, training_worlds


class Stop(Exception):
    """Raised from the signal handler: stop at once."""


@dataclass
class Policy:
    act: PolicyRunner
    version: int
    """0 is the initial policy (nothing published yet)."""
    updates: int


def assigned_worlds(cfg: Config, actor_id: int) -> list[WorldRef]:
    """The actor's fixed share of the run's training worlds (its own set, then
    run.extra_worlds': adp.worlds.training): round robin over that list."""
    refs = training_worlds(cfg.run)
    count = cfg.actors.count
    return refs[actor_id % count :: count] if count <= len(refs) else [refs[actor_id % len(refs)]]


def episode_speed(speeds: Sequence[float], index: int, worlds: int) -> float:
    """The maximum speed of an actor's episode ``index``: the speeds in turn, shifted by one
    after each pass over the actor's ``worlds`` worlds, so that every world meets every speed
    even when the counts share a factor (75 worlds and 3 speeds)."""
    w = max(1, worlds)
    return float(speeds[(index % w + index // w) % len(speeds)])


def next_episode_index(rd: RunDir, actor_id: int) -> int:
    """One past the highest index this actor ever used: its files still there (temporaries
    included), quarantined ones, and the heartbeat's ``next_episode`` (which outlives the
    files the learner consumed and deleted)."""
    used = rd.episode_indices_in_use(actor_id)
    best = used[-1] if used else -1
    hb = read_json(rd.heartbeat_path(actor_id), default=None)
    if isinstance(hb, dict) and isinstance(hb.get("next_episode"), int):
        best = max(best, hb["next_episode"] - 1)
    return best + 1


class Actor:
    """One actor process; ``run()`` until stopped, STOP appears or max_episodes is reached."""

    def __init__(self, run_dir: str | Path, actor_id: int) -> None:
        self.rd = RunDir.open(run_dir)
        self.cfg = self.rd.config
        self.actor_id = int(actor_id)
        if not 0 <= self.actor_id:
            raise ValueError(f"actor id must be >= 0, got {actor_id}")
        from adp.config import config_hash

        self.config_hash = config_hash(self.cfg)
        sharedfs.configure(self.cfg.sharedfs)
        self.worlds = assigned_worlds(self.cfg, self.actor_id)
        self.rng = np.random.default_rng([self.cfg.run.seed, self.actor_id])
        first = self.worlds[0]
        self.env = ADPNavEnv(
            config=self.cfg.env,
            actions=self.cfg.actions,
            worlds=first.directory,
            world_ids=[r.world_id for r in self.worlds if r.directory == first.directory],
            seed=self.cfg.run.seed + self.actor_id,
        )
        self.obs_dim = int(self.env.observation_space.shape[0])  # type: ignore[index]
        self.act_dim = self.env.mapping.dim
        self.hb = Heartbeat.start(self.actor_id, job=JobContext.from_env())
        self.episode = next_episode_index(self.rd, self.actor_id)
        self.written = 0
        self.read_failures = 0
        self.last_read_error: str | None = None
        self.stopping = False
        self._hold_stop = False
        """Set while an episode's writer is made: a stop signal then is held back (_held)."""
        self._held: int | None = None
        self._wake: DirWatcher | None = None
        """Wakes wait_for_newer when latest.json is replaced (made on its first call)."""

    # --- policies -------------------------------------------------------------------------
    def initial_policy(self) -> Policy:
        actor = build_actor(ActorSpec(obs_dim=self.obs_dim, action_dim=self.act_dim), seed=0)
        set_initial_action(actor, self.env.mapping.initial_action())
        return Policy(PolicyRunner(actor, num_threads=self.cfg.actors.threads), 0, 0)

    def latest_policy(self) -> Policy | None:
        """The published policy (None before the first publication).  CheckpointError if it
        cannot be read after adp.sharedfs's retries."""
        got = load_latest(self.rd.checkpoints_dir)
        if got is None:
            return None
        actor, meta = got
        return Policy(
            PolicyRunner(actor, num_threads=self.cfg.actors.threads), meta.version, meta.updates
        )

    def published_version(self) -> int:
        data = read_latest(self.rd.checkpoints_dir)
        return 0 if data is None else int(data["version"])

    def _read_failed(self, exc: CheckpointError, keeping: Policy | None) -> None:
        """A policy read failed after its retries: note it (stderr, heartbeat), go on."""
        self.read_failures += 1
        self.last_read_error = str(exc)
        kept = "no policy yet" if keeping is None else f"keeping policy version {keeping.version}"
        print(
            f"actor {self.actor_id}: cannot read the published policy ({exc}); {kept}, "
            "trying again at the next poll",
            file=sys.stderr,
            flush=True,
        )

    def newer_policy(self, policy: Policy) -> Policy | None:
        """A policy newer than ``policy`` if one is published and readable, else None (a
        read that failed is noted and ``policy`` stays)."""
        try:
            if self.published_version() <= policy.version:
                return None
            newer = self.latest_policy()
        except CheckpointError as exc:
            self._read_failed(exc, policy)
            return None
        return newer if newer is not None and newer.version > policy.version else None

    def first_policy(self) -> Policy:
        """The published policy, else the initial one; while the published one cannot be
        read, wait with the polling backoff (an actor does not collect with the untrained
        policy what a trained one should)."""
        a = self.cfg.actors
        interval = a.poll_interval
        while True:
            try:
                return self.latest_policy() or self.initial_policy()
            except CheckpointError as exc:
                self._read_failed(exc, None)
            self._beat("waiting")
            if self._should_stop(a.max_episodes):
                return self.initial_policy()
            time.sleep(interval)
            interval = min(a.poll_max_interval, interval * a.poll_backoff)

    # --- the loop -------------------------------------------------------------------------
    def run(self, early_signals: Sequence[int] = ()) -> int:
        """Run until stopped; ``early_signals`` non-empty: a stop signal came before now."""
        self._install_signals()
        if early_signals:
            self.stopping = True
        remove_stale_temps(self.rd.ensure_actor_dir(self.actor_id), older_than_s=0)
        limit = self.cfg.actors.max_episodes
        policy: Policy | None = None
        try:
            policy = self.first_policy()
            settle_heap()  # the environment and the first policy are built; episodes from here
            while not self._should_stop(limit):
                for _ in range(self.cfg.actors.episodes_per_policy):
                    if self._should_stop(limit):
                        break
                    self.run_episode(policy)
                if self._should_stop(limit):
                    break
                policy = self.wait_for_newer(policy)
        except Stop:
            pass
        finally:
            # Stopping from here on, also after a stop request or max_episodes: a signal in the
            # cleanup (SLURM's time-limit signal right after STOP) must not raise Stop in it.
            self.stopping = True
            self._beat("stopped", policy_version=None if policy is None else policy.version)
            self.env.close()
            if self._wake is not None:
                self._wake.close()
        return 0

    def _should_stop(self, limit: int) -> bool:
        return self.stopping or (0 < limit <= self.written) or self.rd.stop_requested()

    def wait_for_newer(self, policy: Policy) -> Policy:
        a = self.cfg.actors
        interval = a.poll_interval
        if self._wake is None:
            self._wake = checkpoint_watcher(self.rd)
        self._wake.drain()  # what was published before now, the first check below sees
        self._beat("waiting", policy_version=policy.version)
        last_beat = time.monotonic()
        while not self._should_stop(a.max_episodes):
            newer = self.newer_policy(policy)
            if newer is not None:
                return newer
            # A new latest.json on this node wakes it at once; the backoff is the poll for
            # publications inotify does not see (another node over NFS) or transport.notify off.
            if not self._wake.wait(interval):
                interval = min(a.poll_max_interval, interval * a.poll_backoff)
            if time.monotonic() - last_beat >= a.heartbeat_interval:
                self._beat("waiting", policy_version=policy.version)
                last_beat = time.monotonic()
        return policy

    def run_episode(self, policy: Policy) -> None:
        env, cfg = self.env, self.cfg
        index = self.episode
        world = self.worlds[index % len(self.worlds)]
        if cfg.actors.world_assignment == "random":
            world = self.worlds[int(self.rng.integers(len(self.worlds)))]
        world_id = world.world_id
        seed = int(self.rng.integers(0, 2**31 - 1))
        speed = episode_speed(cfg.actors.max_speeds, index, len(self.worlds))
        std = noise_std(cfg.actors, policy.updates)
        mode = env.mapping.mode
        names: tuple[str, ...] = ("dt", "checks") if mode == "fixed" else ("T", "N", "p", "alpha")
        if mode == "unconstrained":
            names = ()
        # A stop signal while the writer is made is held back: raised between the temporary
        # file's creation and the try below (at the constructor's return, or at open's inside
        # it), it would leave that file behind.  It is raised at the top of the try instead.
        self._hold_stop = True
        try:
            writer = self._writer(index, world_id, policy.version, seed, names)
        except BaseException:
            self._hold_stop, self._held = False, None  # stopping already, if one was held
            raise
        try:  # from here a stop signal discards the temporary file the writer opened
            self.episode = index + 1  # never reuse an index, even if this episode is discarded
            self._release_stop()
            self._beat("running", policy_version=policy.version)
            obs, info = env.reset(
                seed=seed,
                options={"world_id": world_id, "world_dir": world.directory, "max_speed": speed},
            )
            ret = 0.0
            while True:
                a = explore(policy.act(obs), std, self.rng)
                t_obs = env.sim.sim_time
                nxt, r, term, trunc, info = env.step(a)
                ret += r
                writer.add_step(
                    obs, a, r, nxt, term, trunc,
                    sim_time=t_obs,
                    planner_time=info["planner_us"] * 1e-6,
                    schedule_params=info["schedule"] if names else None,
                    schedule_dt=info["dts"],
                )  # fmt: skip
                if cfg.transport.foxglove and env.episode.last is not None:
                    last = env.episode.last
                    plan = to_world_frame(last.result.best_trajectory[:, :2], last.pose)
                    writer.add_visualisation(
                        env.sim.sim_time, env.episode.scan, env.sim.pose(), plan
                    )
                obs = nxt
                if term or trunc:
                    break
            o = env.episode.outcome
            timeout = not (o.success or o.collision)
            writer.close(
                success=o.success,
                collision=o.collision,
                timeout=timeout,
                sim_end_time=env.sim.sim_time,
                extra={
                    "score": run_score(o.success, o.time, env.optimal_time),
                    "time_s": o.time,
                    "max_speed": speed,
                    # which set the world came from (adp.worlds.training): 1 for
                    # run.extra_worlds, whose ids are that directory's
                    "extra_world": int(world.world_set == "extra"),
                    "world_dir": str(world.directory),
                },
            )
        except BaseException:
            writer.abort()
            raise
        self.written += 1
        self.hb = self.hb.beat(
            episodes_written=self.written,
            last_episode=index,
            last_return=float(ret),
            last_success=bool(o.success),
            last_world_id=int(world_id),
        )
        self._beat("running", policy_version=policy.version)

    def _writer(
        self, index: int, world_id: int, version: int, seed: int, names: tuple[str, ...]
    ) -> EpisodeWriter:
        cfg = self.cfg
        return EpisodeWriter(
            self.rd.episode_path(self.actor_id, index),
            obs_dim=self.obs_dim,
            act_dim=self.act_dim,
            config_hash=self.config_hash,
            actor_id=self.actor_id,
            world_id=world_id,
            policy_version=version,
            episode_index=index,
            seed=seed,
            schedule_params=names,
            max_knots=64,
            foxglove=cfg.transport.foxglove,
            compression=cfg.transport.compression,
            laser_offset_x=self.env.laser_x,
        )

    def _release_stop(self) -> None:
        """End run_episode's hold of the stop signals; one held back is raised now."""
        self._hold_stop = False
        held, self._held = self._held, None
        if held is not None:
            raise Stop(signal.Signals(held).name)

    # --- bookkeeping ------------------------------------------------------------------------
    def _beat(self, state: str, **changes: Any) -> None:
        stats = sharedfs.read_stats()
        self.hb = self.hb.beat(
            state=state,
            next_episode=self.episode,
            read_failures=self.read_failures,
            read_retries=stats.retried,
            last_read_error=self.last_read_error,
            **changes,
        )
        write_heartbeat(self.rd, self.hb)

    def _install_signals(self) -> None:
        def handler(signum: int, frame: FrameType | None) -> None:
            # Once only: under SLURM a cancel sends SIGTERM to every process of the job and the
            # job script passes its own on, so a second one can land in the cleanup below.
            if self.stopping:
                return
            self.stopping = True
            if self._hold_stop:  # making an episode's writer: raised in run_episode's try
                self._held = signum
                return
            raise Stop(signal.Signals(signum).name)

        for s in STOP_SIGNALS:
            signal.signal(s, handler)


def main(run_dir: str, actor_id: int, early_signals: Sequence[int] = ()) -> int:
    """``adp actor``; ``early_signals``: stop signals caught while starting (see actors.cli)."""
    return Actor(run_dir, actor_id).run(early_signals)
