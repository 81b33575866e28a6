"""The actor network of adp.policy: initial action, bounds, spec validation, inference helper."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from adp.policy import ActorSpec, PolicyRunner, build_actor, set_initial_action

# The DDP schedule (T=2, N=20, p=1.7, alpha=0) in the decremental action box: p and alpha sit
# exactly on bounds of their ranges.
DDP_A0 = [1 / 3, 5 / 7, 1.0, -1.0]


def paper_spec(extractor: str) -> ActorSpec:
    return ActorSpec(obs_dim=720 + 6 + 4, action_dim=4, extractor=extractor)


@pytest.mark.parametrize("extractor", ["pool_mlp", "conv1d"])
def test_initial_actor_outputs_a0_including_bounds(extractor: str) -> None:
    actor = build_actor(paper_spec(extractor), seed=3)
    set_initial_action(actor, DDP_A0)
    obs = torch.from_numpy(np.random.default_rng(0).uniform(-1, 1, (64, 730)).astype(np.float32))
    with torch.no_grad():
        out = actor(obs)
    assert out.shape == (64, 4)
    assert torch.all(out.abs() <= 1.0)
    np.testing.assert_allclose(out.numpy(), np.tile(DDP_A0, (64, 1)), atol=1e-6, rtol=0)


def test_gradient_flows_at_the_action_bound() -> None:
    """A dimension initialised at +1 (or -1) must still be trainable (no saturated tanh/clamp)."""
    actor = build_actor(
        ActorSpec(obs_dim=26, action_dim=4, scan_dim=20, pool=4, hidden=(8,)), seed=0
    )
    set_initial_action(actor, DDP_A0)
    obs = torch.randn(16, 26)
    actor(obs).sum().backward()
    grad = actor.head.bias.grad
    assert grad is not None
    # d tanh at the bound pre-activation atanh(1/1.05) is about 0.09 times the scale 1.05
    assert torch.all(grad[2:].abs() > 0.05 * 16)


def test_outputs_stay_in_the_box_for_large_preactivations() -> None:
    actor = build_actor(
        ActorSpec(obs_dim=26, action_dim=2, scan_dim=20, pool=4, hidden=(8,)), seed=0
    )
    with torch.no_grad():
        actor.head.bias.fill_(50.0)
        out = actor(torch.randn(4, 26))
    assert torch.all(out == 1.0)


def test_set_initial_action_rejects_bad_a0() -> None:
    actor = build_actor(ActorSpec(obs_dim=26, action_dim=2, scan_dim=20, pool=4, hidden=(8,)))
    with pytest.raises(ValueError, match="shape"):
        set_initial_action(actor, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        set_initial_action(actor, [0.0, 1.5])


def test_spec_round_trip_and_validation() -> None:
    spec = paper_spec("conv1d")
    assert ActorSpec.from_dict(spec.to_dict()) == spec
    with pytest.raises(ValueError, match="unknown fields"):
        ActorSpec.from_dict({**spec.to_dict(), "colour": "red"})
    with pytest.raises(ValueError, match="extractor"):
        ActorSpec(obs_dim=730, action_dim=4, extractor="transformer")
    with pytest.raises(ValueError, match="divisible"):
        ActorSpec(obs_dim=730, action_dim=4, pool=7)
    with pytest.raises(ValueError, match="scan_dim"):
        ActorSpec(obs_dim=700, action_dim=4)
    with pytest.raises(ValueError, match="tanh_scale"):
        ActorSpec(obs_dim=730, action_dim=4, tanh_scale=1.0)
    with pytest.raises(ValueError, match="obs_dim"):
        ActorSpec.from_dict({"action_dim": 4})


def test_build_actor_seed_is_reproducible() -> None:
    spec = ActorSpec(obs_dim=26, action_dim=2, scan_dim=20, pool=4, hidden=(8,))
    a, b, c = build_actor(spec, seed=1), build_actor(spec, seed=1), build_actor(spec, seed=2)
    assert torch.equal(a.head.weight, b.head.weight)
    assert not torch.equal(a.head.weight, c.head.weight)


def test_policy_runner_single_and_batch() -> None:
    actor = build_actor(paper_spec("pool_mlp"), seed=0)
    set_initial_action(actor, DDP_A0)
    run = PolicyRunner(actor, num_threads=None)
    obs = np.zeros(730, np.float64)  # converted to float32
    action = run(obs)
    assert action.dtype == np.float32 and action.shape == (4,)
    np.testing.assert_allclose(action, DDP_A0, atol=1e-6)
    assert run(np.zeros((3, 730), np.float32)).shape == (3, 4)
    with pytest.raises(ValueError, match=r"\(730,\)"):
        run(np.zeros(729, np.float32))
