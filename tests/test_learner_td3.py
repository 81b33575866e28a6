"""TD3 on n-step rows: the TD target by hand, fast vs torchrl losses, smoke run, determinism."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.objectives import TD3Loss

from adp.policy import Actor, ActorSpec
from learner.networks import Critic, make_actor
from learner.nstep import nstep_transitions
from learner.replay import FastSampler, make_replay_buffer, nstep_tensordict
from learner.td3 import Learner, NStepTD3Loss, TD3Config

SPEC = ActorSpec(obs_dim=26, action_dim=2, scan_dim=20, pool=4, hidden=(16,))
SMALL = dict(critic_hidden=(32, 16), batch_size=16)
A0 = [1.0, -0.5]


def filled_buffer(folder: Path, episodes: int = 6, seed: int = 0):
    rng = np.random.default_rng(seed)
    rb = make_replay_buffer(folder / "rb", capacity=1000, batch_size=16)
    for e in range(episodes):
        length = int(rng.integers(3, 30))
        obs = rng.uniform(-1, 1, (length + 1, SPEC.obs_dim)).astype(np.float32)
        term = np.zeros(length, bool)
        term[-1] = e % 2 == 0
        trunc = ~term & (np.arange(length) == length - 1)
        tr = nstep_transitions(
            obs[:-1],
            rng.uniform(-1, 1, (length, 2)),
            rng.normal(size=length),
            obs[1:],
            term,
            trunc,
            n=6,
            gamma=0.95,
        )
        rb.extend(nstep_tensordict(tr))
    return rb


def hand_batch() -> TensorDict:
    """Three rows: m=6 bootstrapped, m=3 terminated, m=1 truncated (bootstrapped)."""
    g = torch.Generator().manual_seed(7)
    obs = torch.rand(3, SPEC.obs_dim, generator=g) * 2 - 1
    nxt = torch.rand(3, SPEC.obs_dim, generator=g) * 2 - 1
    return TensorDict(
        {
            "observation": obs,
            "action": torch.tensor([[0.1, -0.2], [0.9, 0.3], [-1.0, 1.0]]),
            "steps_to_next_obs": torch.tensor([[6], [3], [1]]),
            "next": {
                "observation": nxt,
                "reward": torch.tensor([[1.5], [-2.0], [0.25]]),
                "done": torch.tensor([[False], [True], [True]]),
                "terminated": torch.tensor([[False], [True], [False]]),
            },
        },
        batch_size=[3],
    )


def target_nets(learner: Learner) -> tuple[Actor, list[Critic]]:
    """Plain modules holding the learner's target parameters."""
    loss = learner.loss
    actor = Actor(SPEC)
    actor.load_state_dict(
        {".".join(k[1:]): v for k, v in loss.target_actor_network_params.items(True, True)}
    )
    critics = []
    for i in range(2):
        c = Critic(SPEC.obs_dim, SPEC.action_dim, hidden=(32, 16))
        c.load_state_dict(
            {".".join(k[1:]): v[i] for k, v in loss.target_qvalue_network_params.items(True, True)}
        )
        critics.append(c)
    return actor, critics


@pytest.mark.parametrize("implementation", ["fast", "torchrl"])
def test_td_target_matches_hand_computation(tmp_path: Path, implementation: str) -> None:
    cfg = TD3Config(implementation=implementation, policy_noise=0.0, **SMALL)
    learner = Learner(SPEC, filled_buffer(tmp_path), cfg, initial_action=A0)
    learner.run(6)  # move the targets away from their initial values
    batch = hand_batch()
    _, meta = learner._value_loss(batch)
    actor, critics = target_nets(learner)
    with torch.no_grad():
        nxt = batch["next", "observation"]
        a = actor(nxt)
        q = torch.minimum(critics[0](nxt, a), critics[1](nxt, a)).squeeze(-1)
    gamma = 0.95
    expected = torch.tensor(
        [
            1.5 + gamma**6 * float(q[0]),  # 6-step return, bootstrap with gamma^6 (not gamma^7)
            -2.0,  # terminated within its 3 steps: no bootstrap
            0.25 + gamma**1 * float(q[2]),  # truncated end: bootstrap from the final next_obs
        ]
    )
    torch.testing.assert_close(meta["target_value"], expected, rtol=1e-5, atol=1e-5)


def test_fast_losses_equal_torchrl_losses(tmp_path: Path) -> None:
    learner = Learner(SPEC, filled_buffer(tmp_path), TD3Config(**SMALL), initial_action=A0)
    learner.run(4)
    batch = learner.sampler.sample()
    loss = learner.loss
    torch.manual_seed(11)  # torchrl draws the target noise from the global generator
    ref, ref_meta = TD3Loss.value_loss(loss, batch)
    assert loss.generator is not None
    loss.generator.manual_seed(11)  # the fast path from its own: same stream
    fast, fast_meta = loss.value_loss(batch)
    torch.testing.assert_close(fast, ref)
    torch.testing.assert_close(fast_meta["target_value"], ref_meta["target_value"])
    torch.testing.assert_close(fast_meta["pred_value"], ref_meta["pred_value"])
    ref_a, _ = TD3Loss.actor_loss(loss, batch)
    fast_a, _ = loss.actor_loss(batch)
    torch.testing.assert_close(fast_a, ref_a)
    # the gradients agree too
    loss.zero_grad()
    ref_a.backward()
    ref_g = [p.grad.clone() for p in loss.actor_network_params.values(True, True)]
    loss.zero_grad()
    fast_a.backward()
    for p, g in zip(loss.actor_network_params.values(True, True), ref_g, strict=True):
        torch.testing.assert_close(p.grad, g)


def params(module: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def changed(before: list[torch.Tensor], module: torch.nn.Module) -> bool:
    return any(not torch.equal(a, b) for a, b in zip(before, module.parameters(), strict=True))


# the torchrl reference path is slow on tiny networks (vmap overhead): a shorter run for it
@pytest.mark.parametrize(("implementation", "num_steps"), [("fast", 100), ("torchrl", 20)])
def test_smoke_updates(tmp_path: Path, implementation: str, num_steps: int) -> None:
    learner = Learner(
        SPEC, filled_buffer(tmp_path), TD3Config(implementation=implementation, **SMALL)
    )
    actor0 = params(learner.actor)
    critic0 = [p.detach().clone() for p in learner.loss.qvalue_network_params.values(True, True)]
    target0 = learner.loss.target_actor_network_params.clone()
    m1 = learner.step()
    assert "actor_loss" not in m1  # delayed: no actor update on the first step
    assert not changed(actor0, learner.actor)
    assert any(
        not torch.equal(a, b)
        for a, b in zip(critic0, learner.loss.qvalue_network_params.values(True, True), strict=True)
    )
    m2 = learner.step()
    assert "actor_loss" in m2
    assert changed(actor0, learner.actor)
    assert not (learner.loss.target_actor_network_params == target0).all()
    metrics = learner.run(num_steps - 2)
    assert learner.num_updates == num_steps and metrics["num_updates"] == num_steps
    for key in ("critic_loss", "actor_loss", "q_mean", "target_mean"):
        assert np.isfinite(metrics[key]), key
    assert set(learner.timers.summary()) == {"sample", "critic", "actor", "targets"}
    assert learner.timers.summary()["actor"]["count"] == num_steps // 2


def test_deterministic_for_a_seed(tmp_path: Path) -> None:
    """The config's seed alone decides a run: the same seed with different global generator
    states gives the same run; another seed gives another one (critics included, whose
    initial weights TD3Loss would otherwise draw from the global generator)."""

    def run(seed: int, global_seed: int, sub: str) -> tuple[dict[str, float], list[torch.Tensor]]:
        torch.manual_seed(global_seed)
        learner = Learner(
            SPEC, filled_buffer(tmp_path / sub), TD3Config(seed=seed, **SMALL), initial_action=A0
        )
        critics = [
            t.detach().clone() for t in learner.loss.qvalue_network_params.values(True, True)
        ]
        return learner.run(10), params(learner.actor) + critics

    m_a, p_a = run(0, 1234, "a")
    m_b, p_b = run(0, 999, "b")
    m_c, p_c = run(1, 1234, "c")
    assert m_a == m_b
    assert all(torch.equal(x, y) for x, y in zip(p_a, p_b, strict=True))
    assert m_a != m_c
    assert not any(torch.equal(x, y) for x, y in zip(p_a[-4:], p_c[-4:], strict=True))


def test_critic_initialisation_follows_the_seed_only(tmp_path: Path) -> None:
    def critics(seed: int, global_seed: int) -> list[torch.Tensor]:
        torch.manual_seed(global_seed)
        learner = Learner(
            SPEC, filled_buffer(tmp_path / f"{seed}-{global_seed}"), TD3Config(seed=seed, **SMALL)
        )
        return [t.detach().clone() for t in learner.loss.qvalue_network_params.values(True, True)]

    same = critics(3, 1), critics(3, 2)
    other = critics(4, 1)
    assert all(torch.equal(x, y) for x, y in zip(*same, strict=True))
    assert not any(torch.equal(x, y) for x, y in zip(same[0], other, strict=True))
    # Building a learner neither reads nor moves the caller's global generator.
    torch.manual_seed(5)
    expected = torch.rand(3)
    torch.manual_seed(5)
    Learner(SPEC, filled_buffer(tmp_path / "g"), TD3Config(seed=0, **SMALL))
    assert torch.equal(torch.rand(3), expected)


def test_critic_warmup_leaves_the_actor_alone(tmp_path: Path) -> None:
    learner = Learner(
        SPEC,
        filled_buffer(tmp_path),
        TD3Config(critic_warmup_updates=6, **SMALL),
        initial_action=A0,
    )
    before = params(learner.actor)
    targets = [
        t.detach().clone() for t in learner.loss.target_qvalue_network_params.values(True, True)
    ]
    metrics = learner.run(6)
    assert "actor_loss" not in metrics
    assert all(torch.equal(x, y) for x, y in zip(before, params(learner.actor), strict=True))
    after = list(learner.loss.target_qvalue_network_params.values(True, True))
    assert not all(torch.equal(x, y) for x, y in zip(targets, after, strict=True)), (
        "the critic targets move during the warm-up"
    )
    metrics = learner.run(2)
    assert "actor_loss" in metrics
    assert not all(torch.equal(x, y) for x, y in zip(before, params(learner.actor), strict=True))


def test_initial_action_survives_in_learner(tmp_path: Path) -> None:
    learner = Learner(SPEC, filled_buffer(tmp_path), TD3Config(**SMALL), initial_action=A0)
    with torch.no_grad():
        out = learner.actor(torch.randn(8, SPEC.obs_dim))
    np.testing.assert_allclose(out.numpy(), np.tile(A0, (8, 1)), atol=1e-6)


def test_fast_sampler_draws_stored_rows(tmp_path: Path) -> None:
    rb = filled_buffer(tmp_path)
    sampler = FastSampler(rb, 64, torch.Generator().manual_seed(0))
    batch = sampler.sample()
    stored = rb.storage[: len(rb)]
    # every sampled observation is one of the stored rows, with its own next fields
    rows = torch.cdist(batch["observation"], stored["observation"]).argmin(1)
    assert torch.equal(batch["observation"], stored["observation"][rows])
    assert torch.equal(batch["next", "observation"], stored["next", "observation"][rows])
    assert torch.equal(batch["next", "reward"], stored["next", "reward"][rows])
    assert torch.equal(batch["steps_to_next_obs"], stored["steps_to_next_obs"][rows])


def test_config_and_buffer_validation(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="implementation"):
        TD3Config(implementation="jax")
    with pytest.raises(ValueError, match="gamma"):
        TD3Config(gamma=1.2)
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "x").write_text("x")
    with pytest.raises(ValueError, match="not empty"):
        make_replay_buffer(tmp_path / "used")
    other = TensorDictModule(
        torch.nn.Bilinear(26, 2, 1), in_keys=["observation", "action"], out_keys=["q"]
    )
    with pytest.raises(TypeError, match="Critic"):
        NStepTD3Loss(make_actor(SPEC), other, action_dim=2, gamma=0.9)
    empty = make_replay_buffer(tmp_path / "empty", capacity=10)
    with pytest.raises(RuntimeError, match="empty"):
        FastSampler(empty, 4).sample()
