"""pipeline/publish_policy.py: a run's policy, config and training budget under
results/policies, the budget counted from the learner's metrics (sessions apart)."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest

from adp.checkpoints import publish_policy as publish_checkpoint
from adp.policy import ActorSpec, build_actor

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pipeline"))
import publish_policy  # noqa: E402


def _fake_run(run: Path, gap: float) -> None:
    (run / "metrics").mkdir(parents=True)
    (run / "checkpoints").mkdir()
    shutil.copyfile(ROOT / "configs" / "debug.yaml", run / "config.yaml")
    lines = []
    t = 1000.0
    for k in range(6):
        lines.append({"kind": "episode", "t": t, "episode_index": k})
        t += 10.0
        lines.append({"kind": "checkpoint", "t": t, "version": k + 1, "updates": 100 * k,
                      "transitions_seen": 101 * k, "path": f"policy-{k + 1:06d}.pt"})  # fmt: skip
        t += 5.0 if k != 2 else gap  # a resumed run: the learner was away between sessions
    text = "\n".join(json.dumps(r) for r in lines) + '\n{"kind": "epis'  # a torn last line
    (run / "metrics" / "learner.jsonl").write_text(text)
    (run / "logs").mkdir()
    (run / "logs" / "learner.log").write_text("2026-12-18T02:55:04 device cpu (auto: ...)\n")
    actor = build_actor(ActorSpec(obs_dim=26, action_dim=2, scan_dim=20, pool=4, hidden=(8,)))
    for v in (5, 6):  # latest.json points at 5: the learner had not yet logged 6 as published
        publish_checkpoint(
            run / "checkpoints", actor, version=v, updates=1, transitions_seen=1, config_hash="x"
        )
    (run / "checkpoints" / "latest.json").write_text(json.dumps({"file": "policy-000005.pt"}))


def test_budget_counts_the_sessions_apart(tmp_path) -> None:
    _fake_run(tmp_path / "run", gap=3600.0)
    b = publish_policy.budget(tmp_path / "run", 120.0)
    assert b == {"checkpoint_version": 6, "transitions": 505, "updates": 500, "episodes": 6,
                 "wall_s": 6 * 10 + 4 * 5, "sessions": 2}  # fmt: skip
    # Gaps under the threshold are training time: one session.
    assert publish_policy.budget(tmp_path / "run", 7200.0)["wall_s"] == 60 + 20 + 3600
    # Up to a given checkpoint: what had happened when it was published.
    b4 = publish_policy.budget(tmp_path / "run", 120.0, version=4)
    assert b4 == {"checkpoint_version": 4, "transitions": 303, "updates": 300, "episodes": 4,
                  "wall_s": 4 * 10 + 2 * 5, "sessions": 2}  # fmt: skip
    with pytest.raises(SystemExit, match="no checkpoint 9 in"):
        publish_policy.budget(tmp_path / "run", 120.0, version=9)
    (tmp_path / "run" / "metrics" / "learner.jsonl").write_text('{"kind": 1}\nnot json\n{}\n')
    with pytest.raises(SystemExit, match="learner.jsonl:2: not JSON"):
        publish_policy.budget(tmp_path / "run", 120.0)


def test_publish_writes_the_policy_its_config_and_budget(tmp_path, monkeypatch) -> None:
    _fake_run(tmp_path / "run", gap=300.0)
    monkeypatch.setattr(publish_policy, "OUT", tmp_path / "policies")
    rc = publish_policy.main([str(tmp_path / "run"), "dbg", "DWA-ADP", "--source",
                              "configs/debug.yaml", "--skip-curves"])  # fmt: skip
    assert rc == 0
    out = tmp_path / "policies"
    run = tmp_path / "run"
    # The checkpoint latest.json names, with the budget of that checkpoint (not the last
    # one in the metrics).
    assert (out / "dbg.pt").read_bytes() == (run / "checkpoints" / "policy-000005.pt").read_bytes()
    assert (out / "dbg.yaml").read_text() == (ROOT / "configs" / "debug.yaml").read_text()
    info = json.loads((out / "dbg.json").read_text())
    assert info["method"] == "DWA-ADP" and info["checkpoint_version"] == 5
    assert info["sessions"] == 2 and info["updates"] == 400
    assert info["plant"] == "barn" and info["learner_device"] == "cpu"
    assert "source configs/debug.yaml" in info["config"] and info["config_changes"] == []
    assert not list(out.glob("*.tmp"))
    # A failure leaves what was published as it was.
    (run / "checkpoints" / "latest.json").write_text(json.dumps({"file": "policy-000004.pt"}))
    before = (out / "dbg.json").read_text()
    with pytest.raises(Exception, match="policy-000004.pt"):
        publish_policy.main([str(run), "dbg", "DWA-ADP", "--source", "x", "--skip-curves"])
    assert (out / "dbg.json").read_text() == before


def test_a_resumed_sessions_config_change_is_published_with_its_update_count(tmp_path) -> None:
    sys.path.insert(0, str(ROOT / "scripts"))
    import doc_blocks

    run = tmp_path / "run"
    _fake_run(run, gap=300.0)
    assert publish_policy.config_changes(run) == []
    # The learner's metrics stop at t = 1040 (200 updates) and go on at t = 1340 (300 at its
    # first checkpoint line, 1350); a session resumed at t = 1100 with two learner threads,
    # and a torn last line.
    change = {"unix": 1100.0, "from": "a", "to": "b",
              "changes": ["learner.threads: 1 -> 2", "local.budget: 2h -> 150m"]}  # fmt: skip
    (run / "config-history.jsonl").write_text(json.dumps(change) + '\n{"unix": 12')
    (got,) = publish_policy.config_changes(run)
    assert got == {"utc": "1970-01-01T00:18:20Z", "at_updates": 300,
                   "changes": ["learner.threads: 1 -> 2", "local.budget: 2h -> 150m"]}  # fmt: skip
    assert doc_blocks._threads({"learner_threads": 2, "config_changes": [got]}) == (
        "1, 2 from 300 updates"
    )
    assert doc_blocks._threads({"learner_threads": 1, "config_changes": []}) == "1"
    (run / "config-history.jsonl").write_text("not json\n" + json.dumps(change) + "\n")
    with pytest.raises(SystemExit, match="config-history.jsonl:1: not JSON"):
        publish_policy.config_changes(run)


def test_held_out_runs_of_another_run_are_refused(tmp_path, monkeypatch) -> None:
    from eval_support import make_record

    _fake_run(tmp_path / "run", gap=300.0)
    out = tmp_path / "policies"
    out.mkdir()
    monkeypatch.setattr(publish_policy, "OUT", out)
    # runs/run-2 is another run, though its path starts with runs/run's
    other = make_record(policy_path=str(tmp_path / "run-2" / "checkpoints" / "policy-000001.pt"))
    (out / "dbg_heldout.jsonl").write_text(other.to_json() + "\n")
    with pytest.raises(SystemExit, match="another run's checkpoints"):
        publish_policy.main([str(tmp_path / "run"), "dbg", "ADP", "--source", "x"])
    assert not (out / "dbg.pt").exists()


def test_the_checkpoint_panel_says_which_of_its_worlds_a_run_trained_on() -> None:
    assert publish_policy.panel_worlds(None) == "12 fixed training worlds"
    # ADP-25's worlds (pipeline/adp_methods.sh) hold 7 of the panel's 12
    ids = [2, 24, 73, 85, 106, 114, 118, 119, 126, 134, 157, 162, 170, 178, 190, 192, 211,
           234, 244, 264, 276, 279, 282, 292, 295]  # fmt: skip
    assert publish_policy.panel_worlds(ids) == (
        "12 fixed worlds of the train split, 7 of them among this run's 25 training worlds"
    )


def test_a_working_copy_goes_on_from_its_committed_file_and_no_other(tmp_path) -> None:
    import gzip

    import workcopy

    packed, work = tmp_path / "r.jsonl.gz", tmp_path / "r.jsonl"
    workcopy.open_copy(packed, work)  # nothing committed yet: nothing to do
    assert not work.exists()
    work.write_bytes(b'{"run": 1}\n')
    workcopy.pack(work, packed)
    first = packed.read_bytes()
    workcopy.pack(work, packed)
    assert packed.read_bytes() == first  # no timestamp or temporary name in the header
    assert gzip.decompress(first) == b'{"run": 1}\n'
    with open(work, "ab") as f:  # runs appended to the working copy: it goes on
        f.write(b'{"run": 2}\n')
    workcopy.open_copy(packed, work)
    work.unlink()
    workcopy.open_copy(packed, work)  # made again from the committed file
    assert work.read_bytes() == b'{"run": 1}\n'
    # The committed file changed under an old working copy (a pull): refused, both kept.
    packed.write_bytes(gzip.compress(b'{"run": 9}\n'))
    with pytest.raises(SystemExit, match="is not .*r.jsonl.gz with runs appended"):
        workcopy.open_copy(packed, work)
    assert work.read_bytes() == b'{"run": 1}\n'
    with pytest.raises(SystemExit, match="no working copy"):
        workcopy.main(["pack", str(tmp_path / "none.jsonl"), str(packed)])


def test_a_new_policy_is_not_published_over_the_test_runs_of_another(tmp_path, monkeypatch) -> None:
    import gzip

    from eval_support import make_record

    from adp.checkpoints import load_policy

    _fake_run(tmp_path / "run", gap=300.0)
    out, evals = tmp_path / "policies", tmp_path / "eval"
    evals.mkdir()
    monkeypatch.setattr(publish_policy, "OUT", out)
    monkeypatch.setattr(publish_policy, "EVAL", evals)
    meta = load_policy(tmp_path / "run" / "checkpoints" / "policy-000005.pt")[1]
    args = [str(tmp_path / "run"), "dbg", "ADP", "--source", "x", "--skip-curves"]

    def evaluated(version: int, created: float | None) -> None:
        rec = make_record(policy_path="results/policies/dbg.pt", policy_version=version,
                          policy_created_unix=created)  # fmt: skip
        (evals / "dbg.jsonl.gz").write_bytes(gzip.compress((rec.to_json() + "\n").encode()))

    evaluated(4, None)  # the runs of the policy published before
    with pytest.raises(SystemExit, match=r"dbg.jsonl.gz holds the test runs of ADP version 4"):
        publish_policy.main(args)
    assert not out.exists()
    evaluated(5, meta.created_unix + 1.0)  # version 5 of another run
    with pytest.raises(SystemExit, match="move .*dbg.jsonl.gz, .*dbg.jsonl and"):
        publish_policy.main(args)
    evaluated(5, meta.created_unix)  # this very checkpoint, published again: fine
    assert publish_policy.main(args) == 0
    assert (out / "dbg.pt").exists()


def test_packing_leaves_a_committed_file_that_holds_the_runs_already(tmp_path) -> None:
    import gzip

    import workcopy

    packed, work = tmp_path / "r.jsonl.gz", tmp_path / "r.jsonl"
    work.write_bytes(b'{"run": 1}\n')
    other_gzip = gzip.compress(work.read_bytes(), mtime=12345)  # e.g. GNU gzip's bytes
    packed.write_bytes(other_gzip)
    workcopy.pack(work, packed)
    assert packed.read_bytes() == other_gzip
    with open(work, "ab") as f:
        f.write(b'{"run": 2}\n')
    workcopy.pack(work, packed)
    assert gzip.decompress(packed.read_bytes()) == work.read_bytes()


def test_curves_are_made_from_the_repository_with_its_paths(tmp_path, monkeypatch) -> None:
    """`adp curves` runs in the repository and is given paths inside it relative to it, so
    that the committed curves' JSON (which records the run and held-out file as given) names
    no machine's directories; a run outside the repository is named in full."""
    repo = tmp_path / "repo"
    out = repo / "results" / "policies"
    _fake_run(repo / "runs" / "r", gap=300.0)
    monkeypatch.setattr(publish_policy, "ROOT", repo)
    monkeypatch.setattr(publish_policy, "OUT", out)
    calls = []
    real_run = publish_policy.subprocess.run

    def fake_run(cmd, check=False, cwd=None, **kw):
        if cmd[0] == "git":  # the result writer's provenance
            return real_run(cmd, check=check, cwd=cwd, **kw)
        calls.append((cmd, cwd))
        held = Path(cwd) / cmd[cmd.index("--heldout") + 1]
        held.write_text("")  # what adp curves would append its runs to

    monkeypatch.setattr(publish_policy.subprocess, "run", fake_run)
    monkeypatch.chdir(tmp_path)  # the caller's directory is not the repository
    assert publish_policy.main(["repo/runs/r", "dbg", "ADP", "--source", "x"]) == 0
    ((cmd, cwd),) = calls
    assert cwd == repo
    assert cmd[2] == "runs/r"
    assert cmd[cmd.index("--heldout") + 1] == "results/policies/dbg_heldout.jsonl"
    assert cmd[cmd.index("--out") + 1] == "results/policies/dbg_curves.png"
    assert (out / "dbg_heldout.jsonl.gz").exists()
    # Published again from elsewhere, its held-out runs (named from the repository, as adp
    # curves records them there) are this run's own, not another run's.
    from eval_support import make_record

    own = make_record(policy_path="runs/r/checkpoints/archive/policy-000001.pt",
                      policy_created_unix=1.5)  # fmt: skip
    (out / "dbg_heldout.jsonl").write_text(own.to_json() + "\n")
    (out / "dbg_heldout.jsonl.gz").unlink()
    assert publish_policy.main(["repo/runs/r", "dbg", "ADP", "--source", "x"]) == 0
    outside = tmp_path / "elsewhere"
    shutil.copytree(repo / "runs" / "r", outside)
    calls.clear()
    assert publish_policy.main([str(outside), "dbg2", "ADP", "--source", "x"]) == 0
    assert calls[0][0][2] == str(outside.resolve())


def test_moving_a_policys_runs_stopped_halfway_and_made_again_repeats_nothing(tmp_path) -> None:
    """workcopy.move_runs writes the destination first: a move stopped after it and made again
    neither loses a line nor holds one twice."""
    import gzip

    import workcopy

    mine = [b'{"policy_path": "results/policies/adp.pt", "seed": %d}\n' % k for k in range(3)]
    other = [b'{"policy_path": null, "seed": %d}\n' % k for k in range(2)]
    src, dest = tmp_path / "s.jsonl.gz", tmp_path / "kept"
    src.write_bytes(gzip.compress(b"".join([other[0], *mine, other[1]])))
    dest.mkdir()
    (dest / "s.jsonl.gz").write_bytes(gzip.compress(b"".join(mine[:2])))  # stopped halfway
    moved = workcopy.move_runs("results/policies/adp.pt", dest, [src])
    assert moved == {src: 3}
    assert gzip.decompress(src.read_bytes()) == b"".join(other)
    assert gzip.decompress((dest / "s.jsonl.gz").read_bytes()) == b"".join(mine)
    assert workcopy.move_runs("results/policies/adp.pt", dest, [src]) == {}
