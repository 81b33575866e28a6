"""Command-line overrides `section.key=value`: applied in order, type-checked like the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from adp.config import apply_overrides, default_config, load_config, parse_config
from adp.errors import ConfigError

DEBUG = Path(__file__).resolve().parents[1] / "configs" / "debug.yaml"


def test_good_overrides_are_typed() -> None:
    cfg = load_config(
        DEBUG,
        [
            "learner.gamma=0.9",
            "learner.actor_lr=3e-4",
            "learner.device=cuda",
            "actions.schedule.p=[1.1, 1.7]",
            "actions.schedule.initial.N=16",
            "transport.foxglove=true",
            "slurm.account=proj42",
            "slurm.extra_sbatch_lines=['#SBATCH --constraint=avx2']",
        ],
    )
    assert cfg.learner.gamma == 0.9 and isinstance(cfg.learner.gamma, float)
    assert cfg.learner.actor_lr == 3e-4
    assert cfg.learner.device == "cuda"
    assert cfg.actions.schedule.p == (1.1, 1.7)
    assert cfg.actions.schedule.initial.N == 16
    assert cfg.transport.foxglove is True
    assert cfg.slurm.account == "proj42"
    assert cfg.slurm.extra_sbatch_lines == ("#SBATCH --constraint=avx2",)
    # Untouched values keep the file's.
    assert cfg.learner.batch_size == load_config(DEBUG).learner.batch_size


def test_later_override_wins_and_value_may_hold_equals() -> None:
    cfg = apply_overrides(default_config(), ["env.planner=mppi", "env.planner=ddp"])
    assert cfg.env.planner == "ddp"
    cfg = apply_overrides(default_config(), ["slurm.env_setup=export A=1"])
    assert cfg.slurm.env_setup == "export A=1"


def test_null_override_for_optional() -> None:
    cfg = apply_overrides(default_config(), ["slurm.partition=gpu", "slurm.partition=null"])
    assert cfg.slurm.partition is None


def test_section_override_with_a_mapping_merges() -> None:
    cfg = apply_overrides(default_config(), ["env.reward={success: 10, time: -1}"])
    assert cfg.env.reward.success == 10.0 and cfg.env.reward.time == -1.0
    assert cfg.env.reward.collision == -100.0


@pytest.mark.parametrize(
    ("override", "needles"),
    [
        ("learner.gama=0.9", ["'learner.gama=0.9'", "unknown key 'gama'", "valid keys:", "gamma"]),
        ("lerner.gamma=0.9", ["unknown key 'lerner'", "learner"]),
        ("learner.gamma.x=1", ["learner.gamma", "not a section"]),
        ("learner.gamma=high", ["learner.gamma", "expected float", "'high'"]),
        ("learner.gamma=2", ["learner.gamma = 2.0", "<= 1.0"]),
        ("learner.batch_size=1.5", ["learner.batch_size", "expected int"]),
        ("learner.device=gpu", ["learner.device", "'gpu'", "'cuda'"]),
        ("env.reward=3", ["env.reward", "mapping"]),
        ("learner.gamma", ["'learner.gamma'", "section.key=value"]),
        ("=3", ["section.key=value"]),
        ("learner..gamma=1", ["empty part"]),
        ("learner.gamma=[0.9", ["invalid YAML"]),
    ],
)
def test_bad_overrides_name_the_override(override: str, needles: list[str]) -> None:
    with pytest.raises(ConfigError) as info:
        apply_overrides(default_config(), [override])
    msg = str(info.value)
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


def test_cross_field_rules_run_after_overrides() -> None:
    # The file alone is valid; the override breaks a cross-field rule, and the message says so.
    with pytest.raises(ConfigError) as info:
        parse_config("eval:\n  runs: 20\n", "f.yaml", ["eval.trim=10"])
    msg = str(info.value)
    assert "f.yaml with overrides eval.trim=10" in msg and "eval.trim = 10" in msg
    # ...and an override can repair what the file alone would break in combination.
    cfg = parse_config("eval:\n  trim: 6\n", "f.yaml", ["eval.runs=20"])
    assert cfg.eval.trim == 6
