"""Results files: fsync'd appends, truncated-tail handling and repair, resume keys, concurrency."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
from eval_support import make_record

from adp.evaluation.records import ResultsError, ResultsWarning, RunRecord
from adp.evaluation.results_file import ResultsWriter, read_records, recorded_keys


def _write(path: Path, n: int, first_seed: int = 0) -> list[RunRecord]:
    records = [make_record(seed=first_seed + i) for i in range(n)]
    with ResultsWriter(path) as w:
        for r in records:
            w.append(r)
    return records


def test_append_and_read(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "results.jsonl"  # the parent is created
    records = _write(path, 3)
    data = path.read_bytes()
    assert data.endswith(b"\n") and data.count(b"\n") == 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean file reads without warnings
        assert read_records(path) == records
    more = _write(path, 2, first_seed=3)  # a second writer appends, it does not overwrite
    assert read_records(path) == records + more


def test_empty_missing_and_directory(tmp_path: Path) -> None:
    empty = tmp_path / "empty.jsonl"
    empty.write_bytes(b"")
    assert read_records(empty) == []
    assert recorded_keys(empty) == set()
    assert recorded_keys(tmp_path / "not-yet.jsonl") == set()
    with pytest.raises(ResultsError, match="no such results file"):
        read_records(tmp_path / "missing.jsonl")
    with pytest.raises(ResultsError, match="is a directory"):
        read_records(tmp_path)


@pytest.mark.parametrize(
    "tail",
    [b'{"v": 1, "method": "AD', b"\x00" * 300, b"x" * 9000],  # cut line, crash zeros, long tail
    ids=["cut", "nul", "long"],
)
def test_truncated_tail_ignored_then_repaired(tmp_path: Path, tail: bytes) -> None:
    path = tmp_path / "r.jsonl"
    records = _write(path, 2)
    with open(path, "ab") as fh:
        fh.write(tail)
    with pytest.warns(ResultsWarning, match=r"r.jsonl:3: ignoring a truncated last line"):
        assert read_records(path) == records
    with pytest.warns(ResultsWarning, match="truncated"):
        assert recorded_keys(path) == {r.key() for r in records}

    extra = make_record(seed=99)
    with pytest.warns(
        ResultsWarning, match=rf"removed a truncated last line \({len(tail)} bytes\)"
    ):
        with ResultsWriter(path) as w:
            w.append(extra)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_records(path) == records + [extra]


def test_repair_of_a_file_with_only_a_partial_line(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    path.write_bytes(b'{"v": 1')
    with pytest.warns(ResultsWarning, match="removed"):
        with ResultsWriter(path) as w:
            w.append(make_record())
    assert read_records(path) == [make_record()]


def test_corrupt_complete_line_is_an_error_not_skipped(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    _write(path, 1)
    with open(path, "ab") as fh:  # a complete but broken line, then a good one
        fh.write(b'{"v": 1, "method"\n' + make_record(seed=5).to_json().encode() + b"\n")
    with pytest.raises(ResultsError, match=r"r.jsonl:2: not valid JSON"):
        read_records(path)


def test_resume_skips_recorded_runs(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    planned = [make_record(world_id=w, seed=s) for w in range(3) for s in range(2)]
    with ResultsWriter(path) as w:
        for r in planned[:4]:
            w.append(r)
    with open(path, "ab") as fh:  # the fifth run was being written when the job was killed
        fh.write(planned[4].to_json().encode()[:40])
    with pytest.warns(ResultsWarning):
        done = recorded_keys(path)
    todo = [r for r in planned if r.key() not in done]
    assert todo == planned[4:]
    # A different policy version is a different run.
    assert make_record(world_id=0, seed=0, policy_version=8).key() not in done


def test_writer_misuse(tmp_path: Path) -> None:
    w = ResultsWriter(tmp_path / "r.jsonl")
    with pytest.raises(TypeError, match="expected a RunRecord"):
        w.append({"method": "ADP"})  # type: ignore[arg-type]
    w.close()
    with pytest.raises(ValueError, match="already closed"):
        w.append(make_record())
    with pytest.raises(ResultsError, match="cannot open for appending"):
        ResultsWriter(tmp_path)  # a directory


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_write_error_is_a_results_error() -> None:
    with ResultsWriter("/dev/full") as w:  # every write fails with ENOSPC
        with pytest.raises(ResultsError, match="/dev/full: cannot append"):
            w.append(make_record())


def _append_in_child(w: ResultsWriter) -> None:
    try:
        w.append(make_record())
    except RuntimeError as exc:
        os._exit(0 if "open one writer per process" in str(exc) else 1)
    os._exit(1)


def test_writer_refuses_use_after_fork(tmp_path: Path) -> None:
    with ResultsWriter(tmp_path / "r.jsonl") as w:
        child = mp.get_context("fork").Process(target=_append_in_child, args=(w,))
        child.start()
        child.join(timeout=30)
        assert child.exitcode == 0
        w.append(make_record())  # still fine in the process that opened it
    assert len(read_records(tmp_path / "r.jsonl")) == 1


def _worker(path: str, worker: int, n: int) -> None:
    with ResultsWriter(path) as w:
        for i in range(n):
            w.append(make_record(world_id=worker, seed=i, method=f"M{worker}"))


def test_concurrent_processes_append_whole_lines(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_worker, args=(str(path), k, 25)) for k in range(3)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        records = read_records(path)
    assert len(records) == 75
    assert len({r.key() for r in records}) == 75


_KILLED_WRITER = """
import sys
sys.path.insert(0, sys.argv[2])
from eval_support import make_record
from adp.evaluation.results_file import ResultsWriter
with ResultsWriter(sys.argv[1]) as w:
    i = 0
    while True:
        w.append(make_record(seed=i))
        i += 1
"""


def test_killed_writer_leaves_a_readable_file(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    tests_dir = str(Path(__file__).resolve().parent)
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_WRITER, str(path), tests_dir])
    try:
        deadline = time.monotonic() + 30
        while (not path.exists() or path.stat().st_size < 5000) and time.monotonic() < deadline:
            assert proc.poll() is None, "the writer exited early"
            time.sleep(0.05)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResultsWarning)  # a cut tail is allowed, nothing else
        records = read_records(path)
    assert len(records) >= 10
    assert [r.seed for r in records] == list(range(len(records)))


def test_a_compressed_file_is_read_as_it_is_and_never_appended_to(tmp_path: Path) -> None:
    import gzip

    plain = tmp_path / "r.jsonl"
    with ResultsWriter(plain) as w:
        for seed in range(3):
            w.append(make_record(seed=seed))
    packed = tmp_path / "r.jsonl.gz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    assert read_records(packed) == read_records(plain)
    assert recorded_keys(packed) == recorded_keys(plain)
    with pytest.raises(ResultsError, match="compressed results file is read-only"):
        ResultsWriter(packed)
    assert read_records(packed) == read_records(plain)  # untouched
    cut = tmp_path / "cut.jsonl.gz"
    cut.write_bytes(packed.read_bytes()[:-10])
    with pytest.raises(ResultsError, match="cut.jsonl.gz: not a complete gzip file"):
        read_records(cut)
