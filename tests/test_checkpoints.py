"""Policy checkpoints: round trip, atomic latest pointer, retention, corrupt files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

import adp.checkpoints as ckpt
from adp.errors import CheckpointError
from adp.policy import ActorSpec, build_actor, set_initial_action

SPEC = ActorSpec(obs_dim=26, action_dim=2, scan_dim=20, pool=4, hidden=(8,))


def publish(folder: Path, version: int, **kw: int) -> Path:
    actor = build_actor(SPEC, seed=version)
    return ckpt.publish_policy(
        folder,
        actor,
        version=version,
        updates=10 * version,
        transitions_seen=100 * version,
        config_hash="abc123",
        **kw,
    )


def test_round_trip(tmp_path: Path) -> None:
    actor = build_actor(ActorSpec(obs_dim=730, action_dim=4, extractor="conv1d"), seed=0)
    set_initial_action(actor, [1.0, -1.0, 0.0, 0.5])
    path = ckpt.publish_policy(
        tmp_path, actor, version=3, updates=3072, transitions_seen=5000, config_hash="deadbeef"
    )
    assert path.name == "policy-000003.pt"
    loaded, meta = ckpt.load_policy(path)
    assert (meta.version, meta.updates, meta.transitions_seen, meta.config_hash) == (
        3,
        3072,
        5000,
        "deadbeef",
    )
    assert meta.spec == actor.spec
    obs = torch.randn(5, 730)
    with torch.no_grad():
        assert torch.equal(loaded(obs), actor(obs))
    for (k, a), b in zip(actor.state_dict().items(), loaded.state_dict().values(), strict=True):
        assert torch.equal(a, b), k
    # the file holds plain data only: loadable with weights_only and without the learner
    raw = torch.load(path, weights_only=True)
    assert raw["spec"]["extractor"] == "conv1d"


def test_latest_pointer(tmp_path: Path) -> None:
    assert ckpt.latest_version(tmp_path) is None
    assert ckpt.load_latest(tmp_path) is None
    publish(tmp_path, 1)
    publish(tmp_path, 2)
    assert ckpt.latest_version(tmp_path) == 2
    record = json.loads((tmp_path / "latest.json").read_text())
    assert record["file"] == "policy-000002.pt" and record["updates"] == 20
    loaded = ckpt.load_latest(tmp_path)
    assert loaded is not None and loaded[1].version == 2
    # no temporaries left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "latest.json",
        "policy-000001.pt",
        "policy-000002.pt",
    ]
    with pytest.raises(CheckpointError, match="not newer"):
        publish(tmp_path, 2)


def test_failed_write_leaves_latest_untouched(tmp_path: Path, monkeypatch) -> None:
    publish(tmp_path, 1)

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", boom)
    with pytest.raises(OSError, match="disk full"):
        publish(tmp_path, 2)
    assert ckpt.latest_version(tmp_path) == 1
    assert ckpt.list_versions(tmp_path) == [1]


def test_retention_keeps_last_and_best(tmp_path: Path) -> None:
    for v in range(1, 5):
        publish(tmp_path, v, keep_last=3)
    assert ckpt.list_versions(tmp_path) == [2, 3, 4]
    ckpt.record_score(tmp_path, 2, 40.0)
    ckpt.record_score(tmp_path, 3, -5.0)
    ckpt.record_score(tmp_path, 4, 10.0)
    for v in range(5, 9):
        publish(tmp_path, v, keep_last=3)
    # newest three plus the best scored (version 2)
    assert ckpt.list_versions(tmp_path) == [2, 6, 7, 8]
    assert ckpt.read_scores(tmp_path) == {2: 40.0, 3: -5.0, 4: 10.0}
    assert ckpt.prune_checkpoints(tmp_path, keep_last=1, keep_best=0) == [2, 6, 7]
    assert ckpt.list_versions(tmp_path) == [8]
    with pytest.raises(ValueError, match="keep_last"):
        ckpt.prune_checkpoints(tmp_path, keep_last=0)


@pytest.mark.parametrize(
    "damage",
    ["truncate", "garbage", "empty", "not_policy", "future_format"],
)
def test_corrupt_checkpoint_raises_naming_the_file(tmp_path: Path, damage: str) -> None:
    path = publish(tmp_path, 1)
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x00not a zip\xff" * 50)
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "not_policy":
        torch.save({"hello": torch.zeros(2)}, path)
    else:
        raw = torch.load(path, weights_only=True)
        raw["format_version"] = 99
        torch.save(raw, path)
    with pytest.raises(CheckpointError, match=r"policy-000001\.pt"):
        ckpt.load_policy(path)


def test_inconsistent_and_missing_checkpoints(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match=r"policy-000009\.pt: no such checkpoint"):
        ckpt.load_policy(tmp_path / "policy-000009.pt")
    path = publish(tmp_path, 1)
    raw = torch.load(path, weights_only=True)
    raw["spec"]["hidden"] = [16]  # weights no longer fit the architecture
    torch.save(raw, path)
    with pytest.raises(CheckpointError, match="inconsistent"):
        ckpt.load_policy(path)
    (tmp_path / "latest.json").write_text("{not json")
    with pytest.raises(CheckpointError, match=r"latest\.json"):
        ckpt.latest_version(tmp_path)
    (tmp_path / "latest.json").write_text('{"version": 2, "file": "policy-000001.pt"}')
    with pytest.raises(CheckpointError, match="pointer"):
        ckpt.latest_version(tmp_path)


def test_checkpoints_do_not_import_the_learner() -> None:
    code = (
        "import sys, adp.checkpoints, adp.policy; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('learner', 'actors', 'cluster')]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_load_latest_with_vanished_file(tmp_path: Path) -> None:
    publish(tmp_path, 1)
    (tmp_path / "policy-000001.pt").unlink()
    with pytest.raises(CheckpointError, match=r"policy-000001\.pt: no such checkpoint"):
        ckpt.load_latest(tmp_path)


def test_policy_argument_resolves_a_run_or_checkpoint_folder(tmp_path: Path) -> None:
    """`adp eval --policy` takes a checkpoint file, a run directory (its checkpoints folder, in
    the run-directory layout of adp.rundir) or a checkpoints folder; an empty one is an error
    that names it."""
    from adp.evaluation.episode import resolve_policy_path
    from adp.rundir import RunDir

    run = tmp_path / "run"
    folder = RunDir(run).checkpoints_dir
    publish(folder, 3)
    newest = str(publish(folder, 4))
    assert resolve_policy_path(str(run)) == newest
    assert resolve_policy_path(str(folder)) == newest
    assert resolve_policy_path(newest) == newest
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(CheckpointError, match="empty: no published checkpoint"):
        resolve_policy_path(str(empty))
