"""The `adp config` command: show (round trip), validate, keys, errors as ConfigError."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from adp.config import config_hash, load_config, parse_config
from adp.config_cli import register
from adp.errors import ConfigError
from adp.rundir import RunDir

DEBUG = str(Path(__file__).resolve().parents[1] / "configs" / "debug.yaml")


def run(argv: list[str]) -> int:
    # Only this command's parser: the test does not depend on other engineers' entry points.
    parser = argparse.ArgumentParser(prog="adp")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return int(args.func(args))


@pytest.mark.parametrize("comments", [[], ["--comments"]])
def test_show_prints_resolved_yaml_that_loads_back(
    capsys: pytest.CaptureFixture[str], comments: list[str]
) -> None:
    assert run(["config", "show", DEBUG, "learner.gamma=0.9", *comments]) == 0
    out = capsys.readouterr().out
    expected = load_config(DEBUG, ["learner.gamma=0.9"])
    assert parse_config(out, "stdout") == expected
    assert f"# config hash {config_hash(expected)}" in out
    assert "n_step: 6" in out  # a default the file does not set
    if comments:
        assert "# n of the n-step returns" in out


def test_validate_prints_hash(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["config", "validate", DEBUG]) == 0
    assert config_hash(load_config(DEBUG)) in capsys.readouterr().out


def test_show_accepts_a_run_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = load_config(DEBUG)
    RunDir.create(tmp_path / "r", cfg)
    assert run(["config", "show", str(tmp_path / "r")]) == 0
    assert parse_config(capsys.readouterr().out) == cfg


def test_errors_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown key 'gama'"):
        run(["config", "validate", DEBUG, "learner.gama=1"])
    bad = tmp_path / "bad.yaml"
    bad.write_text("learner:\n  gamma: -1\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: learner\.gamma = -1\.0"):
        run(["config", "show", str(bad)])


def test_keys_lists_descriptions_and_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["config", "keys", "learner"]) == 0
    out = capsys.readouterr().out
    assert "learner.gamma" in out and "Discount factor." in out and "default 0.95" in out
    assert "env.planner" not in out
    with pytest.raises(ConfigError, match="no config key"):
        run(["config", "keys", "nosuch"])
