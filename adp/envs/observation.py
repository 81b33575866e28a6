"""The size of ADPNav's observation, without importing the simulation (the learner needs it).

Layout (``adp.envs.nav_env``): the 720 normalised laser ranges, the previous action (k values),
then ``STATE_SIZE`` values: measured (v, w), the episode's maximum speed, the (distance,
bearing) of the local and of the global goal, and the last cycle's planning latency (the
last entry, so that a policy of the older 727 + k layout, which had none, is fed the
observation without it: ``LEGACY_STATE_SIZE``).
"""

from __future__ import annotations

SCAN_SIZE = 720
"""Laser beams in the observation (the Hokuyo's 720 over 270 degrees)."""
STATE_SIZE = 8
"""Observation entries after the scan and the previous action."""
LEGACY_STATE_SIZE = 7
"""STATE_SIZE before the latency entry (policies trained on the ideal plant until then)."""


def observation_size(action_dim: int) -> int:
    """Length of ADPNav's observation for an action of ``action_dim`` values."""
    if not isinstance(action_dim, int) or isinstance(action_dim, bool) or action_dim < 1:
        raise ValueError(f"action_dim must be a positive int, got {action_dim!r}")
    return SCAN_SIZE + action_dim + STATE_SIZE


def legacy_observation_size(action_dim: int) -> int:
    """Length of the older observation without the latency entry (see LEGACY_STATE_SIZE)."""
    return observation_size(action_dim) - STATE_SIZE + LEGACY_STATE_SIZE
