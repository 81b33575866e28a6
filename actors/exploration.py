"""Exploration noise: Gaussian, its std decaying linearly with the policy's learner updates
(REFERENCE "RL setup": 0.15 -> 0.05)."""

from __future__ import annotations

from adp.config.schema import ActorsConfig


def noise_std(cfg: ActorsConfig, updates: int) -> float:
    """Std of the exploration noise for a policy published after `updates` learner updates."""
    frac = min(1.0, max(0.0, updates / cfg.noise_decay_updates))
    return cfg.noise_start + frac * (cfg.noise_end - cfg.noise_start)
