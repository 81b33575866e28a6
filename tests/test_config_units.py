"""Budget durations and SLURM time limits, as the launcher and the sbatch renderer read them."""

from __future__ import annotations

import pytest

from adp.config import parse_config, parse_duration, parse_slurm_time


@pytest.mark.parametrize(
    ("text", "seconds"),
    [("90s", 90.0), ("10m", 600.0), ("1.5h", 5400.0), ("2d", 172800.0), (" 5m ", 300.0)],
)
def test_parse_duration(text: str, seconds: float) -> None:
    assert parse_duration(text) == seconds


@pytest.mark.parametrize("text", ["", "10", "m", "10 m", "-5m", "10min"])
def test_parse_duration_rejects(text: str) -> None:
    with pytest.raises(ValueError, match=repr(text)):
        parse_duration(text)


@pytest.mark.parametrize(
    ("text", "seconds"),
    [
        ("30", 1800),
        ("30:15", 1815),
        ("1:30:00", 5400),
        ("2-12", 216000),
        ("1-02:03", 93780),
        ("1-00:00:01", 86401),
    ],
)
def test_parse_slurm_time(text: str, seconds: int) -> None:
    assert parse_slurm_time(text) == seconds


@pytest.mark.parametrize("text", ["", "1:2:3:4", "1-", "x", "1h"])
def test_parse_slurm_time_rejects(text: str) -> None:
    with pytest.raises(ValueError, match=repr(text)):
        parse_slurm_time(text)


def test_local_budget_seconds() -> None:
    assert parse_config("local:\n  budget: 7m\n").local.budget_seconds() == 420.0
