"""The size of ADPNav's observation, without importing the simulation (the learner needs it).

Layout (``adp.envs.nav_env``): the 720 normalised laser ranges, the previous action (k values),
then ``STATE_SIZE`` values: measured (v, w), the episode's maximum speed, and the (distance,
bearing) of the local and of the global goal.
"""

from __future__ import annotations

SCAN_SIZE = 720
"""Laser beams in the observation (the Hokuyo's 720 over 270 degrees)."""
STATE_SIZE = 7
"""Observation entries after the scan and the previous action."""


def observation_size(action_dim: int) -> int:
    """Length of ADPNav's observation for an action of ``action_dim`` values."""
    if not isinstance(action_dim, int) or isinstance(action_dim, bool) or action_dim < 1:
        raise ValueError(f"action_dim must be a positive int, got {action_dim!r}")
    return SCAN_SIZE + action_dim + STATE_SIZE
