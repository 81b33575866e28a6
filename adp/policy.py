"""The policy network (actor) shared by the learner, the actors and ``adp eval --policy``.

This module owns:

- ``ActorSpec``: the architecture as plain data (stored in every checkpoint), so that any
  process can rebuild the network without importing ``learner/``;
- ``Actor``: feature extractor over (scan, state), then ONE fully connected layer with a
  bounded tanh output (paper, "Training Configuration");
- ``set_initial_action``: makes the untrained actor output a given action (the DDP schedule);
- ``PolicyRunner``: fast single-observation inference for the actor processes.

Observation layout: ``obs[:scan_dim]`` is the laser scan (720 beams normalised to [-1, 1]), the
rest is the state vector (previous action, (v, w), distance and bearing to local and global
goal: 6 + k values). Actions live in the normalised box [-1, 1]^k.

Feature extractors (chosen for update speed on 2 CPU cores, where the twin 512-256 critics
dominate the cost and the actor must stay cheap):

- ``"pool_mlp"`` (default): the scan is min-pooled over groups of ``pool`` adjacent beams
  (720 -> 180 at pool 4; the minimum keeps the nearest obstacle of each sector, which is the
  safety-relevant part of the scan), concatenated with the state and passed through an MLP
  (``hidden``, ReLU). About 0.11 M multiply-adds per observation at the defaults.
- ``"conv1d"``: strided 1-D convolutions over the beams (``conv_channels``, ``conv_kernels``,
  ``conv_strides``, ReLU), flattened, concatenated with the state, then the MLP.

Output bound: the head computes ``y = tanh_scale * tanh(z)`` with ``tanh_scale`` slightly above
1 (1.05), then clamps ``y`` to [-1, 1]. A plain tanh can only reach +-1 by saturating (zero
gradient), yet the DDP schedule sits on a bound of the action box (alpha = 0 is the bottom of
its range). With the scaled tanh the actor reaches +-1 exactly at a pre-activation of
atanh(1/1.05) ~ 1.86, where tanh' ~ 0.09. The clamp passes the gradient through only where it
points back into the box (``_InwardClamp``): a plain straight-through clamp also passes a
critic's push beyond the bound, which has no effect on the action but drives z on into
saturation, where the dimension can no longer come back; a plain clamp blocks the way back
in. So z stays within a few optimiser steps of atanh(1/1.05) and the dimension keeps its
gradient.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

EXTRACTORS = ("pool_mlp", "conv1d")
"""Names of the feature extractors ``ActorSpec.extractor`` may take."""


@dataclass(frozen=True)
class ActorSpec:
    """Architecture of the actor as plain data (ints, strings, tuples): stored in checkpoints."""

    obs_dim: int
    """Length of the observation vector (scan_dim + 6 + action_dim in ADP)."""
    action_dim: int
    """Number of normalised action dimensions k."""
    scan_dim: int = 720
    """How many leading observation entries are laser beams."""
    extractor: str = "pool_mlp"
    """Feature extractor kind: "pool_mlp" or "conv1d"."""
    pool: int = 4
    """pool_mlp: beams per min-pooled sector (scan_dim must be divisible by it)."""
    hidden: tuple[int, ...] = (256, 256)
    """Widths of the ReLU MLP layers after the scan encoder (both extractors)."""
    conv_channels: tuple[int, ...] = (16, 16)
    """conv1d: output channels of each convolution."""
    conv_kernels: tuple[int, ...] = (8, 4)
    """conv1d: kernel size of each convolution."""
    conv_strides: tuple[int, ...] = (4, 4)
    """conv1d: stride of each convolution."""
    tanh_scale: float = 1.05
    """Output = clamp(tanh_scale * tanh(z), -1, 1); must be > 1 so +-1 is reachable."""

    def __post_init__(self) -> None:
        def positive_int(name: str, value: object) -> None:
            if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                raise ValueError(f"ActorSpec.{name} must be a positive int, got {value!r}")

        for name in ("obs_dim", "action_dim", "scan_dim", "pool"):
            positive_int(name, getattr(self, name))
        if self.scan_dim >= self.obs_dim:
            raise ValueError(
                f"ActorSpec.scan_dim ({self.scan_dim}) must be smaller than obs_dim "
                f"({self.obs_dim}): the state part would be empty"
            )
        if self.extractor not in EXTRACTORS:
            raise ValueError(
                f"ActorSpec.extractor must be one of {EXTRACTORS}, got {self.extractor!r}"
            )
        if self.extractor == "pool_mlp" and self.scan_dim % self.pool:
            raise ValueError(
                f"ActorSpec.scan_dim ({self.scan_dim}) must be divisible by pool ({self.pool})"
            )
        for name in ("hidden", "conv_channels", "conv_kernels", "conv_strides"):
            seq = getattr(self, name)
            if not isinstance(seq, tuple):
                raise ValueError(f"ActorSpec.{name} must be a tuple, got {seq!r}")
            for v in seq:
                positive_int(name, v)
        if self.extractor == "conv1d":
            n = len(self.conv_channels)
            if n == 0 or len(self.conv_kernels) != n or len(self.conv_strides) != n:
                raise ValueError(
                    "ActorSpec conv_channels, conv_kernels and conv_strides must have the "
                    f"same non-zero length, got {self.conv_channels}, {self.conv_kernels}, "
                    f"{self.conv_strides}"
                )
            if _conv_out_len(self.scan_dim, self.conv_kernels, self.conv_strides) <= 0:
                raise ValueError(f"ActorSpec convolutions shrink scan_dim {self.scan_dim} to 0")
        if not (isinstance(self.tanh_scale, float | int) and 1.0 < self.tanh_scale <= 2.0):
            raise ValueError(f"ActorSpec.tanh_scale must be in (1, 2], got {self.tanh_scale!r}")

    @property
    def state_dim(self) -> int:
        """Length of the non-scan part of the observation."""
        return self.obs_dim - self.scan_dim

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (lists instead of tuples) for checkpoints and JSON."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ActorSpec:
        """Inverse of ``to_dict``; raises ValueError on unknown or ill-typed fields."""
        if not isinstance(data, Mapping):
            raise ValueError(f"ActorSpec data must be a mapping, got {type(data).__name__}")
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"ActorSpec: unknown fields {unknown}")
        kwargs: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in data.items()
        }
        try:
            return cls(**kwargs)
        except TypeError as exc:  # missing required field
            raise ValueError(f"ActorSpec: {exc}") from None


def _conv_out_len(n: int, kernels: Sequence[int], strides: Sequence[int]) -> int:
    for k, s in zip(kernels, strides, strict=True):
        n = (n - k) // s + 1
    return n


class _InwardClamp(torch.autograd.Function):
    """clamp(y, -1, 1) whose gradient passes where y is inside the box, or outside it when the
    step (-grad) leads back in; it is blocked where it would carry y further out."""

    @staticmethod
    def forward(ctx: Any, y: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(y)
        return y.clamp(-1.0, 1.0)

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> torch.Tensor:
        (y,) = ctx.saved_tensors
        outward = ((y > 1.0) & (grad < 0)) | ((y < -1.0) & (grad > 0))
        return grad.masked_fill(outward, 0.0)


class Actor(nn.Module):
    """obs (B, obs_dim) -> action (B, action_dim) in [-1, 1]; see the module docstring."""

    def __init__(self, spec: ActorSpec) -> None:
        super().__init__()
        self.spec = spec
        self.scan_dim = spec.scan_dim
        self.pool = spec.pool
        self.tanh_scale = float(spec.tanh_scale)
        if spec.extractor == "pool_mlp":
            self.conv: nn.Sequential | None = None
            enc_dim = spec.scan_dim // spec.pool
        else:
            layers: list[nn.Module] = []
            cin = 1
            for c, k, s in zip(
                spec.conv_channels, spec.conv_kernels, spec.conv_strides, strict=True
            ):
                layers += [nn.Conv1d(cin, c, kernel_size=k, stride=s), nn.ReLU()]
                cin = c
            self.conv = nn.Sequential(*layers, nn.Flatten())
            enc_dim = cin * _conv_out_len(spec.scan_dim, spec.conv_kernels, spec.conv_strides)
        mlp: list[nn.Module] = []
        width = enc_dim + spec.state_dim
        for h in spec.hidden:
            mlp += [nn.Linear(width, h), nn.ReLU()]
            width = h
        self.mlp = nn.Sequential(*mlp)
        self.feature_dim = width
        self.head = nn.Linear(width, spec.action_dim)

    def features(self, obs: torch.Tensor) -> torch.Tensor:
        """The extractor's output (B, feature_dim)."""
        scan, state = obs[..., : self.scan_dim], obs[..., self.scan_dim :]
        if self.conv is None:
            enc = scan.unflatten(-1, (-1, self.pool)).amin(-1)
        else:
            lead = scan.shape[:-1]
            enc = self.conv(scan.reshape(-1, 1, self.scan_dim)).reshape(*lead, -1)
        return self.mlp(torch.cat((enc, state), dim=-1))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        y = self.tanh_scale * torch.tanh(self.head(self.features(obs)))
        if not (torch.is_grad_enabled() and y.requires_grad):
            return y.clamp(-1.0, 1.0)
        out: torch.Tensor = _InwardClamp.apply(y)
        return out


def build_actor(spec: ActorSpec, *, seed: int | None = None) -> Actor:
    """A freshly initialised actor; ``seed`` makes the initial weights reproducible."""
    if seed is None:
        return Actor(spec)
    devices: list[Any] = []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(seed)
        return Actor(spec)


def set_initial_action(actor: Actor, a0: Sequence[float] | np.ndarray) -> None:
    """Make ``actor`` output ``a0`` for every observation (zero head weights, bias at atanh).

    ``a0`` is in normalised action space; entries must lie in [-1, 1] (bounds included).
    """
    a = np.asarray(a0, dtype=np.float64)
    if a.shape != (actor.spec.action_dim,):
        raise ValueError(
            f"initial action must have shape ({actor.spec.action_dim},), got {a.shape}"
        )
    if not np.all(np.isfinite(a)) or np.any(np.abs(a) > 1.0):
        raise ValueError(f"initial action must lie in [-1, 1], got {a.tolist()}")
    target = a / actor.tanh_scale  # strictly inside (-1, 1) because tanh_scale > 1
    with torch.no_grad():
        actor.head.weight.zero_()
        actor.head.bias.copy_(torch.from_numpy(np.arctanh(target)).to(actor.head.bias))


class PolicyRunner:
    """Deterministic inference for one process: obs (float32 numpy) -> action (float32 numpy).

    Sets torch to ``num_threads`` threads (process-wide: an actor process runs one policy and a
    planner, so one thread for torch is the right default) and runs under inference mode.
    """

    def __init__(self, actor: Actor, *, num_threads: int | None = 1) -> None:
        if num_threads is not None:
            torch.set_num_threads(num_threads)
        self.actor = actor.eval().to("cpu")
        self.obs_dim = actor.spec.obs_dim
        self.action_dim = actor.spec.action_dim

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """One observation (obs_dim,) -> (action_dim,), or a batch (B, obs_dim) -> (B, action_dim)."""
        x = np.asarray(obs)
        if x.shape[-1:] != (self.obs_dim,) or x.ndim not in (1, 2):
            raise ValueError(
                f"policy expects observations of shape ({self.obs_dim},) or (B, {self.obs_dim}), "
                f"got {x.shape}"
            )
        if x.dtype != np.float32:
            x = x.astype(np.float32)
        with torch.inference_mode():
            out = self.actor(torch.from_numpy(np.ascontiguousarray(x)))
        return out.numpy()
