"""n-step transitions from one episode's arrays (vectorised numpy).

For step t of an episode of length L, with m = min(n, L - t) steps available:

    return_t      = sum_{i<m} gamma^i * r_{t+i}
    next_obs_t    = obs_{t+m}  (= the episode's final next_obs when t + m == L)
    discount_t    = gamma^m    (and steps_t = m)
    terminated_t  = the episode terminated within those m steps (no bootstrap)

A truncated episode (time limit) or one that simply stops bootstraps from its final next_obs:
only ``terminated`` removes the bootstrap term. The TD target is then
``return_t + discount_t * (1 - terminated_t) * Q'(next_obs_t, pi'(next_obs_t))``.

Unlike the public ADP code (which bootstrapped with gamma^(n+1)), the discount here is gamma^m
with m the number of rewards actually summed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


@dataclass(frozen=True)
class NStepTransitions:
    """n-step transitions of one episode, one row per step (all arrays share length L)."""

    obs: np.ndarray
    """(L, obs_dim) float32: observation at step t."""
    action: np.ndarray
    """(L, action_dim) float32: action taken at step t."""
    reward: np.ndarray
    """(L,) float32: discounted sum of the next m rewards."""
    next_obs: np.ndarray
    """(L, obs_dim) float32: observation m steps later."""
    discount: np.ndarray
    """(L,) float32: gamma^m."""
    steps: np.ndarray
    """(L,) int64: m = min(n, L - t), the number of rewards summed."""
    terminated: np.ndarray
    """(L,) bool: the episode terminated within the m steps (no bootstrap)."""
    done: np.ndarray
    """(L,) bool: the m steps reach the episode's end (terminated, truncated or open end)."""

    def __len__(self) -> int:
        return int(self.reward.shape[0])


def nstep_transitions(
    obs: np.ndarray,
    action: np.ndarray,
    reward: np.ndarray,
    next_obs: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    *,
    n: int,
    gamma: float,
) -> NStepTransitions:
    """n-step transitions of one whole episode given its 1-step arrays.

    ``terminated[t]`` / ``truncated[t]`` say whether step t ended the episode; only the last
    step may set either (an episode file holds exactly one episode). ``truncated`` does not
    change the result (bootstrap either way) but is validated. Raises ValueError on
    inconsistent shapes, non-finite values or an end flag before the last step.
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ValueError(f"n-step: n must be a positive int, got {n!r}")
    if not (0.0 <= float(gamma) <= 1.0):
        raise ValueError(f"n-step: gamma must be in [0, 1], got {gamma!r}")
    obs = np.asarray(obs, dtype=np.float32)
    next_obs = np.asarray(next_obs, dtype=np.float32)
    action = np.asarray(action, dtype=np.float32)
    rew = np.asarray(reward, dtype=np.float64)  # accumulate in float64, store float32
    term = np.asarray(terminated, dtype=bool)
    trunc = np.asarray(truncated, dtype=bool)
    length = rew.shape[0] if rew.ndim == 1 else -1
    if length < 1:
        raise ValueError(f"n-step: reward must have shape (L,) with L >= 1, got {rew.shape}")
    for name, arr, ndim in (
        ("obs", obs, 2),
        ("next_obs", next_obs, 2),
        ("action", action, 2),
        ("terminated", term, 1),
        ("truncated", trunc, 1),
    ):
        if arr.ndim != ndim or arr.shape[0] != length:
            raise ValueError(
                f"n-step: {name} must have {ndim} dims and {length} rows, got shape {arr.shape}"
            )
    if next_obs.shape != obs.shape:
        raise ValueError(f"n-step: next_obs shape {next_obs.shape} != obs shape {obs.shape}")
    if term[:-1].any() or trunc[:-1].any():
        bad = int(np.flatnonzero(term[:-1] | trunc[:-1])[0])
        raise ValueError(
            f"n-step: episode of {length} steps ends at step {bad} (terminated/truncated "
            "before the last step)"
        )
    # gymnasium allows both flags on the last step; termination then wins (no bootstrap).
    if not (np.isfinite(rew).all() and np.isfinite(obs).all() and np.isfinite(next_obs).all()):
        raise ValueError("n-step: episode holds non-finite rewards or observations")

    t = np.arange(length)
    steps = np.minimum(n, length - t)  # m
    powers = float(gamma) ** np.arange(n, dtype=np.float64)
    # Window i of the zero-padded rewards is r_t .. r_{t+n-1}; the zeros past the end make
    # the short windows at the episode's end sum only their m real rewards.
    padded = np.concatenate((rew, np.zeros(n - 1)))
    returns = sliding_window_view(padded, n) @ powers
    last = t + steps - 1  # index of the last reward summed; next_obs[last] == obs_{t+m}
    ends_at_episode_end = t + steps == length
    return NStepTransitions(
        obs=obs,
        action=action,
        reward=returns.astype(np.float32),
        next_obs=next_obs[last],
        discount=(float(gamma) ** steps).astype(np.float32),
        steps=steps.astype(np.int64),
        terminated=ends_at_episode_end & bool(term[-1]),
        done=ends_at_episode_end,
    )
