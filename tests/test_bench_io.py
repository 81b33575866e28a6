"""benchmarks/bench_io.py, the one writer of result JSONs: each records how it was made and names
files portably; no script writes a committed result unless asked; no committed result names a
machine's directories."""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
import bench_io  # noqa: E402

SCRIPT_DIRS = ("benchmarks", "pipeline")


def test_a_result_records_its_command_commit_and_machine(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("ADP_BARN_DIR", str(tmp_path / "barn"))
    out = tmp_path / "r.json"
    argv = [str(REPO / "benchmarks" / "sim_bench.py"), "--json", str(REPO / "results/x.json")]
    doc = {"world_dir": str(tmp_path / "barn"), "file": str(REPO / "results" / "a.jsonl"), "n": 1}
    assert bench_io.write_result(out, doc, argv=argv)
    saved = json.loads(out.read_text())
    prov = saved.pop("provenance")
    assert saved == {"world_dir": "$ADP_BARN_DIR", "file": "results/a.jsonl", "n": 1}
    assert prov["command"] == "python benchmarks/sim_bench.py --json results/x.json"
    assert re.fullmatch(r"[0-9a-f]{40}", prov["commit"]) and isinstance(prov["dirty"], bool)
    machine = prov["machine"]
    assert machine["cores"] >= 1 and machine["memory_gb"] > 0 and machine["cpu"]
    assert "wrote" in capsys.readouterr().out


def test_the_commit_and_dirty_state_are_the_checkouts_when_the_script_started(
    tmp_path, monkeypatch
) -> None:
    """A file changed outside results/ and runs/ makes the checkout dirty, one inside does not;
    a commit made while the script runs does not become the result's commit (the code that
    ran is the start's): it is recorded as commit_at_write."""
    import subprocess

    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(tmp_path), *args], check=True,
                              capture_output=True, text=True)  # fmt: skip
        return done.stdout.strip()

    git("init", "-q")
    git("config", "user.email", "t@example.org")
    git("config", "user.name", "t")
    (tmp_path / "results").mkdir()
    (tmp_path / "code.py").write_text("a = 1\n")
    (tmp_path / "results" / "r.json").write_text("{}\n")
    git("add", ".")
    git("commit", "-q", "-m", "one")
    first = git("rev-parse", "HEAD")
    monkeypatch.setattr(bench_io, "REPO", tmp_path)
    assert bench_io.git_state() == {"commit": first, "dirty": False, "dirty_files": []}
    (tmp_path / "results" / "r.json").write_text('{"n": 1}\n')  # a result: not dirty
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "x.log").write_text("x\n")
    assert bench_io.git_state()["dirty"] is False
    (tmp_path / "code.py").write_text("a = 2\n")
    (tmp_path / "new.py").write_text("b = 1\n")
    state = bench_io.git_state()
    assert state["dirty"] is True and sorted(state["dirty_files"]) == ["code.py", "new.py"]
    # the script starts here; a commit is made while it runs
    monkeypatch.setattr(bench_io, "_started", None)
    assert bench_io.started_state()["commit"] == first
    git("add", "code.py", "new.py")
    git("commit", "-q", "-m", "two")
    prov = bench_io.provenance(["x.py"])
    assert prov["commit"] == first and prov["dirty"] is True
    assert prov["commit_at_write"] == git("rev-parse", "HEAD") != first


def test_the_same_content_leaves_the_file_alone_and_other_content_replaces_it(tmp_path) -> None:
    out = tmp_path / "r.json"
    assert bench_io.write_result(out, {"a": [1, 2.5]})
    before = out.read_bytes()
    assert not bench_io.write_result(out, {"a": (1, 2.5)})  # the same numbers: unchanged
    assert out.read_bytes() == before
    assert bench_io.write_result(out, {"a": [1, 2.6]})
    assert json.loads(out.read_text())["a"] == [1, 2.6]
    # a file without provenance (written before it was recorded) gets one
    out.write_text(json.dumps({"a": [1, 2.6]}))
    assert bench_io.write_result(out, {"a": [1, 2.6]})
    assert "provenance" in json.loads(out.read_text())


def test_no_path_prints_instead_of_writing(tmp_path, capsys) -> None:
    assert not bench_io.write_result(None, {"a": 1})
    captured = capsys.readouterr()
    assert json.loads(captured.out) == {"a": 1} and "--json PATH" in captured.err
    assert list(tmp_path.iterdir()) == []


def test_paths_are_named_from_the_repository_and_the_worlds(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("ADP_BARN_DIR", str(tmp_path / "barn"))
    assert bench_io.portable(str(REPO)) == "."
    assert bench_io.portable(str(REPO / "runs" / "x")) == "runs/x"
    assert bench_io.portable(str(tmp_path / "barn" / "grid_files")) == "$ADP_BARN_DIR/grid_files"
    assert bench_io.portable("results/x.json") == "results/x.json"
    assert bench_io.portable("1.0,1.5") == "1.0,1.5"


def _add_argument_calls(text: str) -> list[str]:
    """The text of every ``add_argument(...)`` call (balanced parentheses)."""
    calls = []
    for m in re.finditer(r"add_argument\(", text):
        depth, i = 1, m.end()
        while depth:
            depth += {"(": 1, ")": -1}.get(text[i], 0)
            i += 1
        calls.append(text[m.start() : i])
    return calls


def _scripts() -> list[Path]:
    return sorted(p for d in SCRIPT_DIRS for p in (REPO / d).glob("*.py"))


@pytest.mark.parametrize("script", _scripts(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_no_script_writes_a_result_unless_asked(script: Path) -> None:
    """Every output option (--json, --out, --png, --summary) has no default: a benchmark run
    without it prints its result, and a committed file changes only when named."""
    for call in _add_argument_calls(script.read_text()):
        if re.search(r'"--(json|out|png|summary)"', call):
            assert "default=None" in call or "required=True" in call, call


@pytest.mark.parametrize("script", _scripts(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_result_json_goes_through_the_one_writer(script: Path) -> None:
    text = script.read_text()
    if script.name == "bench_io.py":
        return
    assert "atomic_write_json" not in text and "json.dump(" not in text
    # json.dumps into a file: only planner_cost's latency model, package data read by adp.sim
    for m in re.finditer(r"write_text\([^\n]*json\.dumps", text):
        assert script.name == "planner_cost.py" and "MODEL_PATH" in m.group(0), m.group(0)


def _strings(obj):
    if isinstance(obj, str):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _strings(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _strings(v)


def test_no_committed_result_names_a_machines_directories() -> None:
    """Committed JSON results name files relative to the repository or to $ADP_BARN_DIR: no
    value is an absolute path whose top folder exists here (URL paths such as /api/runs are
    not)."""
    found = []
    for path in sorted((REPO / "results").rglob("*.json")):
        for s in _strings(json.loads(path.read_text())):
            top = re.match(r"/([^/\s]+)/", s)
            if top and os.path.isdir("/" + top.group(1)):
                found.append(f"{path.relative_to(REPO)}: {s}")
    assert not found, found


def test_every_script_result_json_records_how_it_was_made() -> None:
    """results/bench and results/tables (the scripts' outputs) and the published policies'
    budgets carry a provenance block; the older ones say that theirs was not recorded.  An
    ``adp`` command's own output kept there (``kind`` ``adp.*``, as ``adp failures`` writes)
    records its sources instead, as ``adp compare``'s comparisons do."""
    files = [
        *(REPO / "results" / "bench").glob("*.json"),
        *(REPO / "results" / "tables").glob("*.json"),
        *(p for p in (REPO / "results" / "policies").rglob("*.json")
          if not p.name.endswith("_curves.json")),
    ]  # fmt: skip
    assert files
    for path in files:
        doc = json.loads(path.read_text())
        if str(doc.get("kind", "")).startswith("adp."):
            assert doc.get("sources"), path
            continue
        prov = doc.get("provenance")
        assert isinstance(prov, dict), path
        if prov.get("recorded") is False:
            assert re.fullmatch(r"[0-9a-f]{40}", prov["committed_in"]), path
        else:
            assert prov["command"].startswith("python ") and "machine" in prov, path
            assert re.fullmatch(r"[0-9a-f]{40}", prov["commit"]), path
