"""TD3 on n-step transitions: the loss, the optimisers, and the ``Learner`` (one update per step).

Built on torchrl: ``TD3Loss`` owns the parameters (actor, twin critics stacked for vmap, and
their targets), its TD(0) value estimator bootstraps each sample with ``gamma ** m`` read from
``steps_to_next_obs`` (the n-step layout of ``learner.replay``), ``SoftUpdate`` moves the
targets. ``NStepTD3Loss`` keeps that contract but replaces the two loss methods by tensor-level
code on the same parameters (``implementation="fast"``):

- the twin critics run as batched matmuls over the stacked (2, out, in) weights instead of a
  vmapped TensorDictModule call on expanded TensorDicts;
- the actor loss evaluates only critic 1 (TD3 uses Q1 for the policy gradient; torchrl
  evaluates both and drops one);
- the target policy noise is drawn from the loss's own generator (determinism for a seed).

Both implementations give the same losses for the same batch and noise (tested), so the torchrl
methods remain the reference (``implementation="torchrl"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import ReplayBuffer
from torchrl.objectives import SoftUpdate, TD3Loss, ValueEstimators

from adp.policy import Actor, ActorSpec, set_initial_action
from learner.networks import Critic, actor_of, make_actor, make_critic
from learner.replay import FastSampler
from learner.timers import Timers

IMPLEMENTATIONS = ("fast", "torchrl")


@dataclass(frozen=True)
class TD3Config:
    """TD3 hyper-parameters (defaults: the paper and the public ADP code)."""

    gamma: float = 0.95
    """Discount per decision step; n-step rows bootstrap with gamma ** m."""
    batch_size: int = 128
    """Transitions per update."""
    actor_lr: float = 1e-5
    """Adam learning rate of the actor."""
    critic_lr: float = 2e-5
    """Adam learning rate of the twin critics."""
    tau: float = 0.005
    """Soft target update rate: target <- (1 - tau) target + tau online."""
    policy_noise: float = 0.2
    """Std of the target policy smoothing noise."""
    noise_clip: float = 0.5
    """Clip of the target policy smoothing noise."""
    policy_delay: int = 2
    """Actor and target updates happen every policy_delay critic updates."""
    critic_hidden: tuple[int, ...] = (512, 256)
    """Critic MLP widths (then one output)."""
    implementation: str = "fast"
    """"fast" (tensor-level loss methods) or "torchrl" (TD3Loss's own methods)."""
    critic_warmup_updates: int = 0
    """The first this many updates train only the critics (and move both targets): the actor
    starts learning from a critic that has seen data, not from a random one."""
    device: str = "cpu"
    """torch device of the networks ("cpu", "cuda", "cuda:1", ...; see ``resolve_device``)."""
    seed: int = 0
    """Seeds network initialisation, batch sampling and target policy noise."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"TD3Config.gamma must be in [0, 1], got {self.gamma!r}")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"TD3Config.tau must be in (0, 1], got {self.tau!r}")
        if not isinstance(self.critic_warmup_updates, int) or self.critic_warmup_updates < 0:
            raise ValueError(
                "TD3Config.critic_warmup_updates must be a non-negative int, "
                f"got {self.critic_warmup_updates!r}"
            )
        for name in ("batch_size", "policy_delay"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"TD3Config.{name} must be a positive int, got {v!r}")
        for name in ("actor_lr", "critic_lr"):
            if not getattr(self, name) > 0:
                raise ValueError(f"TD3Config.{name} must be > 0, got {getattr(self, name)!r}")
        if self.implementation not in IMPLEMENTATIONS:
            raise ValueError(
                f"TD3Config.implementation must be one of {IMPLEMENTATIONS}, "
                f"got {self.implementation!r}"
            )


class NStepTD3Loss(TD3Loss):
    """torchrl ``TD3Loss`` for n-step rows, with fast tensor-level loss methods.

    ``TD3Loss.value_loss(loss, td)`` / ``TD3Loss.actor_loss(loss, td)`` still give torchrl's
    own computation on the same parameters (the TD(0) estimator with ``steps_to_next_obs``).
    """

    def __init__(
        self,
        actor: nn.Module,
        critic: nn.Module,
        *,
        action_dim: int,
        gamma: float,
        policy_noise: float = 0.2,
        noise_clip: float = 0.5,
        generator: torch.Generator | None = None,
    ) -> None:
        # The fast methods hard-wire these architectures (MLP critic layers "net.<i>").
        if not isinstance(getattr(critic, "module", None), Critic):
            raise TypeError(f"NStepTD3Loss needs a learner.networks.Critic module, got {critic}")
        if not isinstance(getattr(actor, "module", None), Actor):
            raise TypeError(f"NStepTD3Loss needs an adp.policy.Actor module, got {actor}")
        super().__init__(
            actor,
            critic,
            bounds=(-torch.ones(action_dim), torch.ones(action_dim)),
            num_qvalue_nets=2,
            policy_noise=policy_noise,
            noise_clip=noise_clip,
            loss_function="l2",  # TD3's mean squared Bellman error
        )
        self.make_value_estimator(ValueEstimators.TD0, gamma=gamma)
        self.generator = generator
        # Layer order of the critic MLP: ("module", "net", "<i>", "weight"/"bias").
        names = sorted(
            {k[2] for k in self.qvalue_network_params.keys(True, True)}, key=lambda s: int(s)
        )
        self._critic_layers = [("module", "net", i) for i in names]
        self._actor_names = {k: ".".join(k[1:]) for k in self.actor_network_params.keys(True, True)}

    def _layers(self, params: TensorDictBase) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return [(params.get((*p, "weight")), params.get((*p, "bias"))) for p in self._critic_layers]

    @staticmethod
    def _twin_q(x: torch.Tensor, layers: list[tuple[torch.Tensor, torch.Tensor]]) -> torch.Tensor:
        """Both critics on x (B, in) with stacked weights (2, out, in) -> (2, B).

        Computed feature-major, H = W @ X^T, so that the weight gradients come out in the
        (2, out, in) layout of the parameters (the batch-major x @ W^T form writes them
        transposed and costs about 20% more per forward + backward here).
        """
        h = x.t().unsqueeze(0).expand(len(layers[0][0]), *x.t().shape)
        for i, (w, b) in enumerate(layers):
            h = torch.baddbmm(b.unsqueeze(-1), w, h)
            if i < len(layers) - 1:
                h = torch.relu(h)
        return h.squeeze(1)

    def value_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict[str, Any]]:
        obs = tensordict.get("observation")
        act = tensordict.get("action")
        noise = (
            torch.randn(act.shape, generator=self.generator, device=act.device, dtype=act.dtype)
            * self.policy_noise
        ).clamp(-self.noise_clip, self.noise_clip)
        with torch.no_grad():
            next_obs = tensordict.get(("next", "observation"))
            target_actor = {
                self._actor_names[k]: v
                for k, v in self.target_actor_network_params.items(True, True)
            }
            next_act = torch.func.functional_call(
                self.actor_network.module, target_actor, (next_obs,)
            )
            next_act = (next_act + noise).clamp(self.min_action, self.max_action)
            next_q = self._twin_q(
                torch.cat((next_obs, next_act), -1), self._layers(self.target_qvalue_network_params)
            ).min(0)[0]
            reward = tensordict.get(("next", "reward")).reshape(-1)
            steps = tensordict.get("steps_to_next_obs").reshape(-1)
            not_term = (~tensordict.get(("next", "terminated"))).reshape(-1).to(reward.dtype)
            target = reward + self.value_estimator.gamma.to(reward) ** steps * not_term * next_q
        q = self._twin_q(torch.cat((obs, act), -1), self._layers(self.qvalue_network_params))
        td_error = (q - target).pow(2)
        loss = td_error.sum(0).mean()
        return loss, {
            "td_error": td_error.detach(),
            "next_state_value": next_q,
            "pred_value": q.detach(),
            "target_value": target,
        }

    def actor_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict[str, Any]]:
        obs = tensordict.get("observation")
        act = self.actor_network.module(obs)
        layers = [
            (w[0].detach(), b[0].detach()) for w, b in self._layers(self.qvalue_network_params)
        ]
        # Critic 1 only, frozen. Its first layer is split into the observation columns and the
        # action columns: the policy gradient only needs d/d(action), so the backward pass
        # skips the (B x 512 x obs_dim) product for the observation part.
        w0, b0 = layers[0]
        n_obs = obs.shape[-1]
        with torch.no_grad():
            h_obs = F.linear(obs, w0[:, :n_obs], b0)
        h = h_obs + F.linear(act, w0[:, n_obs:])
        for w, b in layers[1:]:
            h = F.linear(torch.relu(h), w, b)
        q1 = h.squeeze(-1)
        return -q1.mean(), {"state_action_value_actor": q1.detach()}


def resolve_device(name: str) -> tuple[str, str]:
    """The torch device for a ``learner.device`` setting and why: "auto" is CUDA where torch
    sees a GPU, else the CPU; "cuda" without a GPU is an error that says so."""
    cuda = torch.cuda.is_available()
    if name == "auto":
        if cuda:
            return "cuda", f"auto: CUDA is available ({torch.cuda.get_device_name(0)})"
        return "cpu", "auto: no CUDA device here"
    if name.startswith("cuda") and not cuda:
        raise ValueError(
            f"learner.device = {name!r}, but torch sees no CUDA device here "
            "(use learner.device=auto or cpu)"
        )
    return name, "as configured"


def make_loss(spec: ActorSpec, config: TD3Config, *, initial_action: Any = None) -> NStepTD3Loss:
    """Actor (optionally starting at ``initial_action``), twin critics and the loss, seeded.

    Every random draw here comes from ``config.seed``: TD3Loss draws the second critic's
    initial weights (and re-draws the first's) from torch's global generator, so the loss is
    built inside a forked generator seeded from the config; the caller's global state neither
    matters nor changes."""
    device = torch.device(config.device)
    with torch.random.fork_rng(devices=[]):
        torch.default_generator.manual_seed(config.seed + 1)  # the CPU one, which fork_rng restores
        actor = make_actor(spec, seed=config.seed)
        if initial_action is not None:
            set_initial_action(actor_of(actor), initial_action)
        critic = make_critic(spec.obs_dim, spec.action_dim, hidden=config.critic_hidden)
        generator = torch.Generator(device=device)
        generator.manual_seed(config.seed + 2)
        return NStepTD3Loss(
            actor.to(device),
            critic.to(device),
            action_dim=spec.action_dim,
            gamma=config.gamma,
            policy_noise=config.policy_noise,
            noise_clip=config.noise_clip,
            generator=generator,
        ).to(device)


def make_optimizer(params: Any, lr: float) -> torch.optim.Optimizer:
    """Adam with the fused kernel where the device supports it (one kernel for all tensors)."""
    plist = list(params)
    try:
        return torch.optim.Adam(plist, lr=lr, fused=True)
    except (RuntimeError, ValueError):
        return torch.optim.Adam(plist, lr=lr, foreach=True)


class Learner:
    """TD3 learner in the Acme sense: ``step()`` is one update, ``run(n)`` does n of them.

    Each step samples one batch, updates the critics; every ``policy_delay`` steps it also
    updates the actor (not during the first ``critic_warmup_updates``) and softly updates both
    targets.
    """

    def __init__(
        self,
        spec: ActorSpec,
        replay: ReplayBuffer,
        config: TD3Config | None = None,
        *,
        initial_action: Any = None,
    ) -> None:
        self.config = config = config if config is not None else TD3Config()
        self.spec = spec
        self.device = torch.device(config.device)
        self.loss = make_loss(spec, config, initial_action=initial_action)
        self.target_updater = SoftUpdate(self.loss, tau=config.tau)
        self.critic_optimizer = make_optimizer(
            self.loss.qvalue_network_params.values(True, True), config.critic_lr
        )
        self.actor_optimizer = make_optimizer(
            self.loss.actor_network_params.values(True, True), config.actor_lr
        )
        sample_gen = torch.Generator().manual_seed(config.seed + 3)
        self.sampler = FastSampler(replay, config.batch_size, sample_gen)
        self.replay = replay
        self.num_updates = 0
        self.timers = Timers()
        self._value_loss: Callable[[TensorDictBase], tuple[torch.Tensor, dict[str, Any]]]
        self._actor_loss: Callable[[TensorDictBase], tuple[torch.Tensor, dict[str, Any]]]
        if config.implementation == "fast":
            self._value_loss = self.loss.value_loss
            self._actor_loss = self.loss.actor_loss
        else:
            self._value_loss = partial(TD3Loss.value_loss, self.loss)
            self._actor_loss = partial(TD3Loss.actor_loss, self.loss)

    @property
    def actor(self) -> Actor:
        """The online actor (what checkpoints publish)."""
        return actor_of(self.loss.actor_network)

    def step(self) -> dict[str, float]:
        """One update; returns this step's metrics (actor metrics only on delayed steps)."""
        timers = self.timers
        with timers("sample"):
            batch = self.sampler.sample()
            if self.device.type != "cpu":
                batch = batch.to(self.device, non_blocking=True)
        with timers("critic"):
            loss_q, meta = self._value_loss(batch)
            self.critic_optimizer.zero_grad(set_to_none=True)
            loss_q.backward()
            self.critic_optimizer.step()
        self.num_updates += 1
        metrics = {
            "critic_loss": float(loss_q.detach()),
            "q_mean": float(meta["pred_value"].mean()),
            "target_mean": float(meta["target_value"].mean()),
        }
        if self.num_updates % self.config.policy_delay == 0:
            if self.num_updates > self.config.critic_warmup_updates:
                with timers("actor"):
                    loss_a, _ = self._actor_loss(batch)
                    self.actor_optimizer.zero_grad(set_to_none=True)
                    loss_a.backward()
                    self.actor_optimizer.step()
                metrics["actor_loss"] = float(loss_a.detach())
            with timers("targets"):
                self.target_updater.step()
        return metrics

    def run(self, num_steps: int) -> dict[str, float]:
        """``num_steps`` updates; returns the mean of each metric over the steps that had it."""
        if not isinstance(num_steps, int) or num_steps < 0:
            raise ValueError(f"num_steps must be a non-negative int, got {num_steps!r}")
        sums: dict[str, float] = {}
        counts: dict[str, int] = {}
        for _ in range(num_steps):
            for k, v in self.step().items():
                sums[k] = sums.get(k, 0.0) + v
                counts[k] = counts.get(k, 0) + 1
        out = {k: sums[k] / counts[k] for k in sums}
        out["num_updates"] = float(self.num_updates)
        if any(not math.isfinite(v) for v in out.values()):
            bad = {k: v for k, v in out.items() if not math.isfinite(v)}
            raise FloatingPointError(f"TD3 metrics became non-finite: {bad}")
        return out
