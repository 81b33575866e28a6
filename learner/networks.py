"""The learner's networks: the actor (defined in ``adp.policy``) and the twin critics.

Critic (paper, "Training Configuration"): an MLP 512-256-1 with ReLU on the concatenation of the
raw observation and the action. TD3Loss keeps two independent parameter sets of one critic
module and evaluates both with a single vmapped call.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import nn

from adp.policy import Actor, ActorSpec, build_actor

OBS_KEY = "observation"
ACTION_KEY = "action"
VALUE_KEY = "state_action_value"

CRITIC_HIDDEN = (512, 256)
"""Critic layer widths of the paper (then one output unit)."""


class Critic(nn.Module):
    """Q(obs, action): MLP ``hidden`` (ReLU) -> 1 on cat(obs, action)."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: Sequence[int] = CRITIC_HIDDEN):
        super().__init__()
        layers: list[nn.Module] = []
        width = obs_dim + action_dim
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        out: torch.Tensor = self.net(torch.cat((obs, action), dim=-1))
        return out


def make_actor(spec: ActorSpec, *, seed: int | None = None) -> TensorDictModule:
    """The actor wrapped for torchrl: reads ``observation``, writes ``action``."""
    return TensorDictModule(build_actor(spec, seed=seed), in_keys=[OBS_KEY], out_keys=[ACTION_KEY])


def make_critic(
    obs_dim: int, action_dim: int, *, hidden: Sequence[int] = CRITIC_HIDDEN
) -> TensorDictModule:
    """One critic wrapped for torchrl: reads (observation, action), writes the Q value."""
    return TensorDictModule(
        Critic(obs_dim, action_dim, hidden), in_keys=[OBS_KEY, ACTION_KEY], out_keys=[VALUE_KEY]
    )


def actor_of(module: TensorDictModule) -> Actor:
    """The plain ``Actor`` inside a module built by ``make_actor``."""
    inner = module.module
    if not isinstance(inner, Actor):
        raise TypeError(f"expected a TensorDictModule around adp.policy.Actor, got {type(inner)}")
    return inner
