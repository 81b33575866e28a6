"""Parsers for the configuration's unit-bearing strings: wall-clock budgets and SLURM time limits.

Kept beside the schema because the schema validates these strings, and the local launcher and
the sbatch renderer convert them with the same functions.
"""

from __future__ import annotations

import re

DURATION_PATTERN = r"(\d+(\.\d+)?)(s|m|h|d)"
"""A budget such as ``90s``, ``10m``, ``1.5h`` or ``2d``."""

SLURM_TIME_PATTERN = r"(\d+-)?\d+(:\d{1,2}){0,2}"
"""SLURM's --time forms: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S."""

MEMORY_PATTERN = r"\d+[KMGT]?"
"""SLURM's --mem form: a number with an optional K/M/G/T suffix (megabytes without one)."""

_SECONDS = {"s": 1.0, "m": 60.0, "h": 3600.0, "d": 86400.0}


def parse_duration(text: str) -> float:
    """Seconds in a budget string like ``10m``; raises ValueError naming the text otherwise."""
    match = re.fullmatch(DURATION_PATTERN, text.strip())
    if match is None:
        raise ValueError(f"duration {text!r} is not of the form <number><s|m|h|d>, e.g. 10m")
    return float(match.group(1)) * _SECONDS[match.group(3)]


def parse_slurm_time(text: str) -> int:
    """Seconds in a SLURM time limit (``30``, ``1:30:00``, ``2-12``, ``1-00:00:00``...)."""
    text = text.strip()
    if not re.fullmatch(SLURM_TIME_PATTERN, text):
        raise ValueError(f"SLURM time {text!r} is not one of M, M:S, H:M:S, D-H, D-H:M, D-H:M:S")
    days = 0
    if "-" in text:
        day_text, text = text.split("-", 1)
        days = int(day_text)
        parts = [int(p) for p in text.split(":")]
        # With a day count the fields are hours[, minutes[, seconds]].
        h, m, s = (parts + [0, 0])[:3]
    else:
        parts = [int(p) for p in text.split(":")]
        if len(parts) == 1:
            h, m, s = 0, parts[0], 0
        elif len(parts) == 2:
            h, m, s = 0, parts[0], parts[1]
        else:
            h, m, s = parts
    return ((days * 24 + h) * 60 + m) * 60 + s
