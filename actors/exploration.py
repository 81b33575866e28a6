"""Exploration: Gaussian noise whose std decays linearly with the policy's learner updates
(REFERENCE "RL setup": 0.15 -> 0.05), reflected into the action box.

Reflection instead of clipping: the DDP schedule the policy starts from sits on a bound of the
box (alpha = 0 is the bottom of its range, and alpha < 0 would put the first knot before the
start), so a clipped noise would put half of the explored actions exactly on that bound,
where they teach the critic nothing.  A reflected one spreads them over the side that exists;
a dimension in the interior (T, N and p at DDP's values) explores both ways as before.
"""

from __future__ import annotations

import numpy as np

from adp.config.schema import ActorsConfig


def noise_std(cfg: ActorsConfig, updates: int) -> float:
    """Std of the exploration noise for a policy published after `updates` learner updates."""
    frac = min(1.0, max(0.0, updates / cfg.noise_decay_updates))
    return cfg.noise_start + frac * (cfg.noise_end - cfg.noise_start)


def reflect(a: np.ndarray) -> np.ndarray:
    """Fold values into [-1, 1] by reflection at the bounds (period 4: 1.2 -> 0.8, -3.5 -> 0.5)."""
    x = np.mod(np.asarray(a, dtype=np.float64) + 1.0, 4.0)
    return np.where(x > 2.0, 4.0 - x, x) - 1.0


def explore(action: np.ndarray, std: float, rng: np.random.Generator) -> np.ndarray:
    """``action`` plus N(0, std^2) noise per dimension, reflected into [-1, 1] (float32)."""
    a = np.asarray(action, dtype=np.float64)
    if std > 0:
        a = reflect(a + rng.normal(0.0, std, size=a.shape))
    return np.clip(a, -1.0, 1.0).astype(np.float32)
