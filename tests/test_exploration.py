"""Exploration at the bounds of the action box, and the actor's output bound."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from actors.actor import episode_speed
from actors.exploration import explore, reflect
from adp.config import default_config
from adp.envs.actions import ActionMapping
from adp.policy import ActorSpec, build_actor, set_initial_action


def test_ddp_start_is_inside_the_box_except_where_the_schedule_ends() -> None:
    """T, N and p of DDP lie inside their ranges, so noise moves them both ways; alpha = 0 is
    the bottom of its range by the knot formula (alpha < 0 puts the first knot before t = 0
    for p = 1.7 and N = 20 once alpha < -0.14, and the range must hold for every p)."""
    a0 = ActionMapping("decremental", default_config().actions).initial_action()
    T, N, p, alpha = a0
    assert all(-0.9 < v < 0.9 for v in (T, N, p)), a0
    assert abs(p) < 1e-9, "DDP's p = 1.7 is the middle of [1.0, 2.4]"
    assert alpha == -1.0


def test_reflect_folds_into_the_box() -> None:
    x = np.array([-3.5, -1.2, -1.0, 0.3, 1.0, 1.2, 2.5, 5.0])
    np.testing.assert_allclose(reflect(x), [0.5, -0.8, -1.0, 0.3, 1.0, 0.8, -0.5, 1.0])


def test_noise_at_a_bound_is_reflected_not_clipped() -> None:
    """At a bound a clipped noise would put half of the samples on the bound itself."""
    rng = np.random.default_rng(0)
    a = np.array([-1.0, 0.0, 1.0], dtype=np.float32)
    std = 0.15
    samples = np.array([explore(a, std, rng) for _ in range(4000)])
    assert samples.dtype == np.float32
    assert np.all(samples >= -1.0) and np.all(samples <= 1.0)
    lo, mid, hi = samples.T
    assert np.mean(lo == -1.0) < 0.01 and np.mean(hi == 1.0) < 0.01
    half_normal = std * math.sqrt(2 / math.pi)
    assert np.mean(lo) + 1.0 == pytest.approx(half_normal, rel=0.1)
    assert 1.0 - np.mean(hi) == pytest.approx(half_normal, rel=0.1)
    assert abs(np.mean(mid)) < 0.02 and np.std(mid) == pytest.approx(std, rel=0.1)
    # No noise: the action itself.
    np.testing.assert_array_equal(explore(a, 0.0, rng), a)


def test_actor_output_at_a_bound_does_not_saturate() -> None:
    """A critic that keeps pushing a bounded dimension outward must not drive the
    pre-activation into tanh's flat tail: when the push reverses, the output comes back at
    once.  Measured here: a straight-through clamp drives z to ~13.6 and the output stays on
    the bound; a plain clamp stops z near 2.6 but passes no gradient back; this one comes
    back below 0.9 within 30 steps."""
    spec = ActorSpec(obs_dim=26, action_dim=2, scan_dim=20, pool=4, hidden=(16,))
    actor = build_actor(spec, seed=0)
    set_initial_action(actor, [1.0, -1.0])
    opt = torch.optim.Adam(actor.parameters(), lr=0.02)
    obs = torch.rand(64, 26) * 2 - 1
    sign = torch.tensor([1.0, -1.0])
    for _ in range(300):  # push both dimensions beyond their bounds
        loss = -(actor(obs) * sign).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        z = actor.head(actor.features(obs))
    limit = math.atanh(1 / spec.tanh_scale)
    assert float((z * sign).max()) < limit + 1.0, "pre-activations stayed near the bound"
    for _ in range(30):  # now the critic says: back inside
        loss = (actor(obs) * sign).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        out = actor(obs) * sign
    assert float(out.max()) < 0.9, "both dimensions came back into the box"


def test_every_world_meets_every_speed() -> None:
    speeds = (1.0, 1.5, 2.0)
    for worlds in (75, 4, 1, 3, 5):
        seen = {(i % worlds, episode_speed(speeds, i, worlds)) for i in range(3 * worlds)}
        assert len(seen) == 3 * worlds, worlds
