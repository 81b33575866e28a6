"""The learner learns: TD3, n-step returns and replay, through the run directory's files.

The task, "reach the goal, then wait": a point on a line starts at x = 0 with a goal g drawn
per episode (|g| uniform in [0.6, 1], either sign).  Each episode has ``STEPS`` = 10
decisions; during the first ``MOVE`` = 6 the action moves the point, x <- clip(x + 0.2 a[0],
-1, 1), during the last 4 it stands still.  The only reward comes with the last decision:
-|x - g|.  The other action dimensions do nothing.  Reaching g takes 3 to 5 of the 6 moving
decisions at full speed, so the optimum (final error 0, which the greedy policy can reach for
every g) needs nearly all of them right.  The untrained policy stands still (the initial
schedule is put at a[0] = 0): its error is |g|, about 0.8.

Why this task: every decision that matters lies more than ``n_step`` = 3 decisions before the
reward, so its value reaches it only by bootstrapping through the target networks (twice for
the first ones): with frozen targets nothing connects the moving decisions to the reward.  The
decisions within ``n_step`` of the reward see it directly, but the point stands still then, so
nothing learned there can be generalised into the answer either.  A broken critic update leaves
the actor climbing a random critic; a broken actor update leaves the point standing still.

The observation has the real layout and size (``observation_size(k)``, k = 4 here): 720 scan
values, the previous action, then the 8 state values (x, g, (g - x) / 2, time, moving flag,
0, 0, 0).  The scan is the constant 0: with a constant non-zero scan Adam moves the weights of
those 720 (critic) or 180 min-pooled (actor) identical inputs in lockstep, a bias with a
several-hundredfold learning rate, and learning becomes erratic.

The loop is the learner's own, in one process: the latest published policy (``load_latest``)
runs a round of episodes with Gaussian exploration noise (``actors.exploration.noise_std``),
they are written with ``EpisodeWriter`` into a run directory created from configs/debug.yaml,
``LearnerService.ingest_ready`` takes them in (n-step returns into the replay buffer), its
``Learner`` spends the update budget, ``LearnerService.publish`` publishes the next version.
The optimum: the last version's greedy policy ends within a mean |x - g| of ``TOLERANCE`` over
50 evaluation goals.  The mutation tests break one part each (critic update, target update,
actor update) and check that the policy then does not get there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import torch

from actors.exploration import noise_std
from adp.checkpoints import load_latest
from adp.config import Config, config_hash, load_config
from adp.config.schema import LearnerConfig
from adp.envs.actions import ActionMapping
from adp.envs.observation import SCAN_SIZE, STATE_SIZE, observation_size
from adp.policy import Actor, build_actor, set_initial_action
from adp.rundir import RunDir
from adp.transport import EpisodeWriter
from learner.service import LearnerService
from learner.td3 import Learner

REPO = Path(__file__).resolve().parents[1]

STEPS = 10
"""Decisions per episode; the reward comes with the last one."""
MOVE = 6
"""The first MOVE decisions move the point, the other STEPS - MOVE (> n_step) do not."""
SPEED = 0.2
"""Displacement of a moving decision at full action."""
GOAL = (0.6, 1.0)
"""Range of |g|."""
N_STEP = 3

ROUND_EPISODES = 8
"""Episodes per policy version (one round of the loop)."""
EPISODES = 256
"""Episodes of a training run (2 updates per transition: 5120 updates)."""
EVAL_EPISODES = 50
TOLERANCE = 0.1
"""Mean final |x - g| of the greedy policy over the evaluation goals within which the optimum
counts as reached.  Measured with the 8 state entries (seeds 0-5): 0.116, 0.047, 0.055,
0.018, 0.045, 0.029 healthy (with the 7 of the older layout 0.028-0.049: one more input, whose
weights start elsewhere, moved seed 0); the untrained policy 0.78-0.81; broken critic update
0.31-1.15, frozen targets 0.68-0.98, broken actor update = untrained.  (Moving at full speed
towards g and stopping at the bound, sign(g), scores 0.2; a relay sign(g - x) about 0.1: the
optimum needs graded actions.)"""
HEALTHY_SEEDS = (0, 1, 2)
"""The healthy test asks the median of these runs to reach the optimum: one seed in six
lands near the tolerance, and a test on one run would be about that seed."""

OVERRIDES = [
    "learner.device=cpu",
    "learner.threads=1",
    f"learner.n_step={N_STEP}",
    "learner.gamma=0.99",
    "learner.batch_size=64",
    "learner.actor_lr=1e-3",
    "learner.critic_lr=1e-3",
    "learner.tau=0.02",
    "learner.replay_size=4096",
    "learner.warmup_transitions=160",
    "learner.updates_per_transition=2",
    "learner.log_every=100",
    "learner.state_every=1000000",
    "learner.keep_checkpoints=2",
    "learner.feature_hidden=[64]",
    "learner.critic_hidden=[64, 64]",
    "actors.noise_start=0.5",
    "actors.noise_end=0.2",
    "actors.noise_decay_updates=3000",
    "transport.foxglove=false",
]


def load_task_config(seed: int) -> Config:
    over = [*OVERRIDES, f"run.seed={seed}"]
    if "critic_warmup_updates" in LearnerConfig.__dataclass_fields__:
        over.append("learner.critic_warmup_updates=200")
    # The initial (DDP) schedule's T in the middle of its range: the untrained policy outputs
    # a[0] = 0, the point stands still.
    lo, hi = load_config(REPO / "configs" / "debug.yaml", over).actions.schedule.T
    over.append(f"actions.schedule.initial.T={(lo + hi) / 2}")
    return load_config(REPO / "configs" / "debug.yaml", over)


# --- the task ---------------------------------------------------------------------------------


def observations(x: np.ndarray, g: np.ndarray, t: int, prev: np.ndarray) -> np.ndarray:
    """(E, obs_dim) observations of E episodes at decision t (previous actions ``prev``)."""
    e, k = prev.shape
    obs = np.zeros((e, observation_size(k)), np.float32)  # the scan part stays 0
    obs[:, SCAN_SIZE : SCAN_SIZE + k] = prev
    state = obs[:, SCAN_SIZE + k :]
    assert state.shape[1] == STATE_SIZE["barn"]
    state[:, 0] = x
    state[:, 1] = g
    state[:, 2] = 0.5 * (g - x)
    state[:, 3] = 2.0 * t / (STEPS - 1) - 1.0
    state[:, 4] = 1.0 if t < MOVE else -1.0
    return obs


def draw_goals(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.choice([-1.0, 1.0], n) * rng.uniform(*GOAL, n)


@dataclass
class Rollout:
    obs: np.ndarray  # (E, STEPS + 1, obs_dim)
    action: np.ndarray  # (E, STEPS, k)
    reward: np.ndarray  # (E, STEPS)
    error: np.ndarray  # (E,) final |x - g|


def rollout(
    actor: Actor, g: np.ndarray, *, std: float = 0.0, rng: np.random.Generator | None = None
) -> Rollout:
    """len(g) episodes in lockstep; actions clip(actor(obs) + N(0, std^2), -1, 1)."""
    e, k = len(g), actor.spec.action_dim
    x = np.zeros(e)
    prev = np.zeros((e, k), np.float32)
    obs, acts = [observations(x, g, 0, prev)], []
    for t in range(STEPS):
        with torch.inference_mode():
            a = actor(torch.from_numpy(obs[-1])).numpy().astype(np.float64)
        if std > 0:
            assert rng is not None
            a = a + rng.normal(0.0, std, a.shape)
        prev = np.clip(a, -1.0, 1.0).astype(np.float32)
        if t < MOVE:
            x = np.clip(x + SPEED * prev[:, 0], -1.0, 1.0)
        acts.append(prev)
        obs.append(observations(x, g, t + 1, prev))
    error = np.abs(x - g)
    reward = np.zeros((e, STEPS))
    reward[:, -1] = -error
    return Rollout(np.stack(obs, 1), np.stack(acts, 1), reward, error)


def write_episodes(rd: RunDir, ro: Rollout, *, version: int, first_index: int) -> None:
    """Each episode of ``ro`` as one episode file of actor 0, written as an actor writes it."""
    cfg = rd.config
    rd.ensure_actor_dir(0)
    for i in range(len(ro.error)):
        index = first_index + i
        with EpisodeWriter(
            rd.episode_path(0, index), obs_dim=ro.obs.shape[-1], act_dim=ro.action.shape[-1],
            config_hash=config_hash(cfg), actor_id=0, world_id=0, policy_version=version,
            episode_index=index, seed=index, foxglove=cfg.transport.foxglove,
            compression=cfg.transport.compression,
        ) as w:  # fmt: skip
            for t in range(STEPS):
                w.add_step(
                    ro.obs[i, t], ro.action[i, t], ro.reward[i, t], ro.obs[i, t + 1],
                    t == STEPS - 1, False, sim_time=0.25 * t, planner_time=0.0,
                )  # fmt: skip
            w.close(
                success=bool(ro.error[i] < TOLERANCE), collision=False, timeout=False,
                extra={"score": float(-ro.error[i])},
            )  # fmt: skip


# --- the training loop ------------------------------------------------------------------------


@dataclass
class Result:
    initial_error: float
    """Mean final |x - g| of the untrained policy on the evaluation goals."""
    final_error: float = float("nan")
    """... of the last published version."""
    version: int = 0
    updates: int = 0
    transitions: int = 0
    curve: list[tuple[int, float]] = field(default_factory=list)
    """(updates, error) of the versions evaluated along the way (``curve_every``)."""


def train(
    tmp_path: Path,
    seed: int,
    *,
    breaks: Callable[[Learner], None] | None = None,
    episodes: int = EPISODES,
    curve_every: int = 0,
) -> Result:
    """One training run; ``breaks`` may break a part of the learner before it starts."""
    cfg = load_task_config(seed)
    rd = RunDir.create(tmp_path / f"run-{seed}", cfg)
    svc = LearnerService(rd.path)
    lc = cfg.learner
    if breaks is not None:
        breaks(svc.learner)
    rng = np.random.default_rng([seed, 1])
    eval_goals = draw_goals(np.random.default_rng([seed, 2]), EVAL_EPISODES)

    # Until the first version is published the actors run the initial schedule.
    initial = build_actor(svc.spec, seed=cfg.run.seed)
    set_initial_action(initial, ActionMapping(cfg.env.action_mode, cfg.actions).initial_action())
    result = Result(initial_error=float(rollout(initial.eval(), eval_goals).error.mean()))

    written = 0
    while written < episodes:
        got = load_latest(rd.checkpoints_dir)
        actor, version, updates = initial, 0, 0
        if got is not None:
            actor, version, updates = got[0], got[1].version, got[1].updates
        std = noise_std(cfg.actors, updates)
        ro = rollout(actor, draw_goals(rng, ROUND_EPISODES), std=std, rng=rng)
        write_episodes(rd, ro, version=version, first_index=written)
        written += ROUND_EPISODES
        # LearnerService.run's round: take the files in, spend the budget (log_every updates
        # at a time), then publish the next version for the waiting actors.
        svc.ingest_ready()
        metrics: dict[str, float] = {}
        while (budget := min(svc.update_budget(), lc.log_every)) > 0:
            metrics = svc.learner.run(budget)
        if metrics:
            svc.log(metrics)
        svc.publish(warmup=len(svc.replay) < lc.warmup_transitions)
        if curve_every and written % curve_every == 0:
            latest = load_latest(rd.checkpoints_dir)
            assert latest is not None
            err = float(rollout(latest[0], eval_goals).error.mean())
            result.curve.append((latest[1].updates, err))

    assert rd.ready_episodes() == [], "every episode file was ingested"
    got = load_latest(rd.checkpoints_dir)
    assert got is not None
    final, meta = got
    assert meta.updates == svc.learner.num_updates, "the last version holds every update"
    assert meta.transitions_seen == svc.ingest.transitions == episodes * STEPS
    result.final_error = float(rollout(final, eval_goals).error.mean())
    result.version, result.updates = meta.version, meta.updates
    result.transitions = meta.transitions_seen
    return result


# --- the tests --------------------------------------------------------------------------------


@pytest.mark.slow
def test_td3_through_the_run_directory_reaches_the_optimum(tmp_path: Path) -> None:
    errors = []
    for seed in HEALTHY_SEEDS:
        r = train(tmp_path / f"seed-{seed}", seed=seed)
        assert r.initial_error > 0.6, "the untrained policy stands far from the goals"
        assert r.transitions == EPISODES * STEPS
        assert r.updates == 2 * r.transitions, "updates_per_transition = 2, the budget spent"
        assert r.version >= EPISODES // ROUND_EPISODES - 1, "a new version every round"
        errors.append(r.final_error)
    median = float(np.median(errors))
    assert median < TOLERANCE, f"median final |x - g| = {median:.3f} (runs: {errors})"


def _noop(*args: object, **kwargs: object) -> None:
    return None


BREAKS: dict[str, Callable[[Learner], tuple[object, str]]] = {
    # (object, method) made a no-op: the critics keep their initial weights / the targets
    # stay at the initial networks (the soft update never runs) / the actor never moves.
    "critic": lambda lr: (lr.critic_optimizer, "step"),
    "targets": lambda lr: (lr.target_updater, "step"),
    "actor": lambda lr: (lr.actor_optimizer, "step"),
}


@pytest.mark.slow
@pytest.mark.parametrize("part", list(BREAKS))
def test_a_broken_part_of_td3_misses_the_optimum(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, part: str
) -> None:
    def breaks(learner: Learner) -> None:
        monkeypatch.setattr(*BREAKS[part](learner), _noop)

    r = train(tmp_path, seed=0, breaks=breaks)
    assert r.updates == 2 * r.transitions, "the same training as the healthy run"
    assert r.final_error > TOLERANCE, f"{part} broken: mean final |x - g| {r.final_error:.3f}"
