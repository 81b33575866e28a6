"""Atomic writes, JSON-lines appends and tolerant reads of files shared between processes."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from adp.fileio import (
    FileFormatError,
    append_jsonl,
    atomic_open,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    is_temp,
    read_json,
    read_jsonl,
    remove_stale_temps,
    temp_path,
)

REPO = Path(__file__).resolve().parents[1]


def visible(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if not is_temp(p))


def test_atomic_writes_replace_whole_file(tmp_path: Path) -> None:
    target = tmp_path / "a.bin"
    atomic_write_bytes(target, b"first")
    atomic_write_bytes(target, b"second")
    assert target.read_bytes() == b"second"
    atomic_write_text(tmp_path / "t.txt", "h\u00e9\n")
    assert (tmp_path / "t.txt").read_text(encoding="utf-8") == "h\u00e9\n"
    atomic_write_json(tmp_path / "j.json", {"version": 3, "path": "policy-000003.pt"})
    assert read_json(tmp_path / "j.json") == {"version": 3, "path": "policy-000003.pt"}
    assert sorted(os.listdir(tmp_path)) == ["a.bin", "j.json", "t.txt"]  # no temporaries left


def test_temp_names_are_hidden_and_unique(tmp_path: Path) -> None:
    a, b = temp_path(tmp_path / "x.json"), temp_path(tmp_path / "x.json")
    assert a != b and a.parent == tmp_path
    assert a.name.startswith(".x.json.") and a.name.endswith(".tmp")
    assert is_temp(a) and not is_temp(tmp_path / "x.json")


def test_exception_before_rename_leaves_no_file(tmp_path: Path) -> None:
    target = tmp_path / "ep.mcap"
    with pytest.raises(RuntimeError, match="writer failed"):
        with atomic_open(target) as handle:
            handle.write(b"half an episode")
            raise RuntimeError("writer failed")
    assert os.listdir(tmp_path) == []
    atomic_write_bytes(target, b"old")
    with pytest.raises(RuntimeError):
        with atomic_open(target) as handle:
            handle.write(b"new but partial")
            raise RuntimeError("writer failed")
    assert target.read_bytes() == b"old"


def test_killed_writer_leaves_only_a_hidden_temporary(tmp_path: Path) -> None:
    target = tmp_path / "policy.pt"
    atomic_write_bytes(target, b"complete old policy")
    code = textwrap.dedent(
        f"""
        import os, signal
        from adp.fileio import atomic_open
        with atomic_open({str(target)!r}) as f:
            f.write(b"x" * 100000)
            f.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert target.read_bytes() == b"complete old policy"
    names = os.listdir(tmp_path)
    assert len(names) == 2 and visible(tmp_path) == ["policy.pt"]
    # The leftover temporary is cleared only once it is old enough.
    assert remove_stale_temps(tmp_path, older_than_s=3600) == []
    leftover = next(tmp_path / n for n in names if n != "policy.pt")
    old = time.time() - 7200
    os.utime(leftover, (old, old))
    assert remove_stale_temps(tmp_path, older_than_s=3600) == [leftover]
    assert os.listdir(tmp_path) == ["policy.pt"]


def test_no_overwrite_refuses_existing(tmp_path: Path) -> None:
    target = tmp_path / "config.yaml"
    atomic_write_text(target, "a", overwrite=False)
    with pytest.raises(FileExistsError):
        atomic_write_text(target, "b", overwrite=False)
    assert target.read_text() == "a" and os.listdir(tmp_path) == ["config.yaml"]


def test_atomic_text_mode(tmp_path: Path) -> None:
    with atomic_open(tmp_path / "s.txt", "w") as handle:
        handle.write("line\n")
    assert (tmp_path / "s.txt").read_text() == "line\n"
    with pytest.raises(ValueError, match="'a'"):
        atomic_open(tmp_path / "s.txt", "a")  # type: ignore[call-overload]


def test_json_refuses_nan(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        atomic_write_json(tmp_path / "n.json", {"loss": math.nan})
    assert os.listdir(tmp_path) == []


def test_append_jsonl_and_read_back(tmp_path: Path) -> None:
    log = tmp_path / "learner.jsonl"
    append_jsonl(log, {"update": 1, "loss": 0.5})
    append_jsonl(log, {"update": 2, "loss": math.inf, "q": [1.0, math.nan]})
    lines = log.read_text().splitlines()
    assert len(lines) == 2 and all(json.loads(line) for line in lines)
    assert read_jsonl(log) == [
        {"update": 1, "loss": 0.5},
        {"update": 2, "loss": None, "q": [1.0, None]},
    ]


def test_read_jsonl_skips_unfinished_last_line(tmp_path: Path) -> None:
    log = tmp_path / "actor-001.jsonl"
    log.write_bytes(b'{"a": 1}\n\n{"a": 2}\n{"a": 3, "b"')
    assert read_jsonl(log) == [{"a": 1}, {"a": 2}]
    log.write_bytes(b'{"a": 1}\nnot json\n{"a": 2}\n')
    with pytest.raises(FileFormatError, match=r"actor-001\.jsonl: line 2"):
        read_jsonl(log)


def test_concurrent_appenders_never_interleave(tmp_path: Path) -> None:
    log = tmp_path / "shared.jsonl"
    code = textwrap.dedent(
        f"""
        import sys
        from adp.fileio import append_jsonl
        for i in range(300):
            append_jsonl({str(log)!r}, {{"writer": int(sys.argv[1]), "i": i, "pad": "x" * 2000}})
        """
    )
    procs = [subprocess.Popen([sys.executable, "-c", code, str(w)], cwd=REPO) for w in range(3)]
    assert all(p.wait(timeout=60) == 0 for p in procs)
    records = read_jsonl(log)
    assert len(records) == 900
    for w in range(3):
        assert [r["i"] for r in records if r["writer"] == w] == list(range(300))


def test_read_json_errors_name_the_file(tmp_path: Path) -> None:
    missing = tmp_path / "latest.json"
    assert read_json(missing, default=None) is None
    with pytest.raises(FileFormatError, match=r"latest\.json: no such file"):
        read_json(missing)
    missing.write_text('{"version": ')
    with pytest.raises(FileFormatError, match=r"latest\.json: not valid JSON") as info:
        read_json(missing, default=None)  # a corrupt file is never silently the default
    assert info.value.path == missing


def test_non_durable_write_is_still_atomic(tmp_path: Path) -> None:
    target = tmp_path / "actor-001.json"
    atomic_write_json(target, {"state": "running"}, durable=False)
    atomic_write_json(target, {"state": "idle"}, durable=False)
    assert read_json(target) == {"state": "idle"} and os.listdir(tmp_path) == ["actor-001.json"]


class _Interrupt(BaseException):
    """What a signal handler raises (the actor's Stop, KeyboardInterrupt)."""


def _open_then_interrupt(real_open):  # type: ignore[no-untyped-def]
    """``open`` as a signal handler run at its return makes it: the file exists, then raises."""

    def opener(*args, **kwargs):  # type: ignore[no-untyped-def]
        real_open(*args, **kwargs).close()
        raise _Interrupt

    return opener


def test_a_signal_at_opens_return_leaves_no_temporary_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import builtins

    import adp.fileio as fileio

    monkeypatch.setattr(fileio, "open", _open_then_interrupt(builtins.open), raising=False)
    with pytest.raises(_Interrupt):
        atomic_write_bytes(tmp_path / "a.json", b"{}")
    assert list(tmp_path.iterdir()) == []


def test_an_episode_writer_interrupted_at_opens_return_leaves_no_temporary_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import builtins

    import adp.transport.writer as writer
    from adp.transport.synthetic import synthetic_episode, write_synthetic

    monkeypatch.setattr(writer, "open", _open_then_interrupt(builtins.open), raising=False)
    with pytest.raises(_Interrupt):
        write_synthetic(tmp_path / "ep-000000.mcap", synthetic_episode(np.random.default_rng(0), 5))
    assert list(tmp_path.iterdir()) == []
