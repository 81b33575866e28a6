"""The live-state contract: heartbeats (write, tolerant read, staleness) and metrics lines
(records, writers, the incremental reader)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from adp.config import default_config
from adp.fileio import temp_path
from adp.jobenv import JobContext
from adp.rundir import RunDir
from adp.runstate import (
    LEARNER_METRICS,
    CheckpointMetrics,
    EpisodeMetrics,
    Heartbeat,
    MetricsFollower,
    RunStateError,
    UpdateMetrics,
    append_metric,
    by_kind,
    read_heartbeats,
    read_metrics,
    record_from_dict,
    record_to_dict,
    write_heartbeat,
)


@pytest.fixture()
def run(tmp_path: Path) -> RunDir:
    return RunDir.create(tmp_path / "run", default_config())


def _episode(i: int = 0, **kw: object) -> EpisodeMetrics:
    base: dict[str, object] = dict(
        t=100.0 + i,
        actor_id=1,
        world_id=7,
        policy_version=2,
        episode_index=i,
        updates=10 * i,
        length=40,
        success=True,
        collision=False,
        timeout=False,
        time_s=10.0,
        score=0.3,
        episode_return=12.5,
    )
    base.update(kw)
    return EpisodeMetrics(**base)  # type: ignore[arg-type]


def _update(u: int = 100, **kw: object) -> UpdateMetrics:
    base: dict[str, object] = dict(
        t=50.0,
        updates=u,
        updates_per_s=40.0,
        transitions_ingested=5000,
        ingest_rate=300.0,
        replay_size=5000,
        critic_loss=0.5,
        actor_loss=-3.0,
        q_mean=4.0,
        q_max=9.0,
    )
    base.update(kw)
    return UpdateMetrics(**base)  # type: ignore[arg-type]


# -- heartbeats --------------------------------------------------------------------------------


def test_heartbeat_start_fills_process_and_job() -> None:
    job = JobContext(job_id="77_3", array_job_id="77", array_task_id=3, node="n1")
    hb = Heartbeat.start(5, job=job, now=1000.0)
    assert (hb.actor_id, hb.state, hb.episodes_written, hb.policy_version) == (5, "idle", 0, None)
    assert (hb.started_at, hb.updated_at, hb.host) == (1000.0, 1000.0, "n1")
    assert (hb.job_id, hb.array_job_id, hb.array_task_id) == ("77_3", "77", 3)
    assert hb.pid > 0
    later = hb.beat(now=1010.0, state="running", policy_version=4)
    assert later.updated_at == 1010.0 and later.started_at == 1000.0 and later.state == "running"


def test_heartbeat_roundtrip_through_the_run_dir(run: RunDir) -> None:
    hb = Heartbeat.start(3, job=JobContext(), now=10.0).beat(
        now=20.0, state="running", episodes_written=4, last_return=-3.5, last_success=False
    )
    path = write_heartbeat(run, hb)
    assert path == run.heartbeat_path(3)
    (entry,) = read_heartbeats(run)
    assert entry.warning is None and entry.heartbeat == hb


def test_staleness_rule() -> None:
    hb = Heartbeat.start(0, job=JobContext(), now=0.0).beat(now=100.0, state="running")
    assert hb.status(now=150.0) == "running"
    assert hb.status(now=161.0) == "stale"  # default threshold 60 s
    assert hb.status(now=161.0, stale_after_s=120.0) == "running"
    stopped = hb.beat(now=100.0, state="stopped")
    assert stopped.status(now=10_000.0) == "stopped"  # a stopped actor is meant to go quiet


@pytest.mark.parametrize(
    "change, field",
    [
        ({"state": "sleeping"}, "state"),
        ({"episodes_written": -1}, "episodes_written"),
        ({"last_success": 1}, "last_success"),
        ({"updated_at": float("nan")}, "updated_at"),
        ({"host": 3}, "host"),
    ],
)
def test_heartbeat_validation_names_the_field(change: dict[str, object], field: str) -> None:
    data = Heartbeat.start(0, job=JobContext(), now=1.0).to_dict() | change
    with pytest.raises(RunStateError, match=f"field '{field}'"):
        Heartbeat.from_dict(data, source="x.json")


def test_read_heartbeats_turns_bad_files_into_warnings(run: RunDir) -> None:
    write_heartbeat(run, Heartbeat.start(0, job=JobContext(), now=1.0))
    run.heartbeat_path(1).write_text('{"actor_id": 1, "sta')  # cut short
    other = Heartbeat.start(9, job=JobContext(), now=1.0).to_dict()
    run.heartbeat_path(2).write_text(json.dumps(other))  # the wrong actor's content
    missing = Heartbeat.start(3, job=JobContext(), now=1.0).to_dict()
    del missing["pid"]
    run.heartbeat_path(3).write_text(json.dumps(missing))
    temp_path(run.heartbeat_path(4)).write_text("{")  # an unfinished write: not listed
    entries = {e.actor_id: e for e in read_heartbeats(run)}
    assert sorted(entries) == [0, 1, 2, 3]
    assert entries[0].heartbeat is not None and entries[0].warning is None
    assert entries[1].heartbeat is None and "not valid JSON" in str(entries[1].warning)
    assert "actor 9, not 2" in str(entries[2].warning)
    assert "'pid': missing" in str(entries[3].warning)


def test_heartbeat_ignores_unknown_keys_from_newer_actors() -> None:
    data = Heartbeat.start(0, job=JobContext(), now=1.0).to_dict() | {"gpu": "none"}
    assert Heartbeat.from_dict(data).actor_id == 0


# -- metrics records ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "record",
    [
        _update(),
        _update(actor_loss=None, extra={"t_sample_s": 0.01}),
        CheckpointMetrics(t=5.0, version=3, updates=300, transitions_seen=9000, path="p.pt"),
        _episode(score=None),
        _episode(),
    ],
)
def test_record_roundtrip(record: object) -> None:
    data = record_to_dict(record)  # type: ignore[arg-type]
    assert data["kind"] == record.KIND  # type: ignore[attr-defined]
    again = record_from_dict(json.loads(json.dumps(data)))
    assert again == record


def test_episode_return_is_written_as_return_and_extra_flat() -> None:
    data = record_to_dict(_episode(extra={"planner_ms": 1.5}))
    assert data["return"] == 12.5 and "episode_return" not in data
    assert data["planner_ms"] == 1.5 and "extra" not in data
    with pytest.raises(RunStateError, match="shadows"):
        record_to_dict(_episode(extra={"success": 1.0}))


@pytest.mark.parametrize(
    "change, message",
    [
        ({"kind": "bogus"}, "unknown record kind"),
        ({"updates": -1}, "field 'updates'"),
        ({"success": "yes"}, "field 'success'"),
        ({"t": None}, "field 't'"),
        ({"world_id": 1.5}, "field 'world_id'"),
    ],
)
def test_bad_records_name_the_field(change: dict[str, object], message: str) -> None:
    data = record_to_dict(_episode()) | change
    with pytest.raises(RunStateError, match=message):
        record_from_dict(data, source="m.jsonl:3")


def test_missing_field_is_named() -> None:
    data = record_to_dict(_episode())
    del data["length"]
    with pytest.raises(RunStateError, match="m.jsonl:3: field 'length': missing"):
        record_from_dict(data, source="m.jsonl:3")


def test_append_metric_writes_lines_and_nulls_non_finite(run: RunDir) -> None:
    append_metric(run, _update(critic_loss=math.inf, q_mean=np.float32(2.5)))
    append_metric(run, _episode(world_id=np.int64(4)))  # numpy scalars as the learner has them
    records, warnings = read_metrics(run.metrics_path(LEARNER_METRICS))
    assert warnings == []
    update, episode = records
    assert isinstance(update, UpdateMetrics) and update.critic_loss is None
    assert update.q_mean == 2.5
    assert isinstance(episode, EpisodeMetrics) and episode.world_id == 4
    assert by_kind(records, "episode") == [episode]
    with pytest.raises(RunStateError, match="field 'updates'"):
        append_metric(run, _update(updates=-5))
    with pytest.raises(RunStateError, match="field 't'"):
        append_metric(run, _update(t=math.inf))  # a required field is never nulled
    assert len(read_metrics(run.metrics_path(LEARNER_METRICS))[0]) == 2  # nothing appended


# -- the incremental reader --------------------------------------------------------------------


def test_follower_returns_only_new_complete_lines(run: RunDir) -> None:
    path = run.metrics_path(LEARNER_METRICS)
    follower = MetricsFollower(path)
    assert follower.poll().records == []  # no file yet: nothing, no warning
    for i in range(3):
        append_metric(run, _episode(i))
    assert [r.episode_index for r in follower.poll().records] == [0, 1, 2]  # type: ignore[union-attr]
    assert follower.poll().records == []
    line = json.dumps(record_to_dict(_episode(3))).encode() + b"\n"
    with open(path, "ab") as f:
        f.write(line[:20])  # a writer in the middle of its line
    offset = follower.offset
    assert follower.poll().records == [] and follower.offset == offset
    with open(path, "ab") as f:
        f.write(line[20:])
    (r,) = follower.poll().records
    assert r.episode_index == 3  # type: ignore[union-attr]
    assert follower.offset == path.stat().st_size and follower.records_read == 4


def test_follower_skips_and_reports_corrupt_lines(run: RunDir) -> None:
    path = run.metrics_path(LEARNER_METRICS)
    append_metric(run, _episode(0))
    with open(path, "ab") as f:
        f.write(b"{not json\n")
        f.write(b'{"kind": "episode", "t": 1}\n')
    append_metric(run, _episode(1))
    follower = MetricsFollower(path)
    result = follower.poll()
    assert [r.episode_index for r in result.records] == [0, 1]  # type: ignore[union-attr]
    assert follower.bad_lines == 2 and len(result.warnings) == 2
    assert f"{path}:2: not valid JSON" in result.warnings[0]
    assert f"{path}:3: field" in result.warnings[1]
    append_metric(run, _episode(2))
    again = follower.poll()
    assert again.warnings == [] and len(again.records) == 1  # the bad lines are not re-read


def test_follower_rereads_a_replaced_file(run: RunDir) -> None:
    path = run.metrics_path(LEARNER_METRICS)
    for i in range(3):
        append_metric(run, _episode(i))
    follower = MetricsFollower(path)
    assert len(follower.poll().records) == 3
    path.unlink()
    append_metric(run, _episode(9))
    result = follower.poll()
    assert follower.resets == 1 and "truncated or replaced" in result.warnings[0]
    assert [r.episode_index for r in result.records] == [9]  # type: ignore[union-attr]


def test_follower_reads_large_files_in_bounded_pieces(run: RunDir) -> None:
    path = run.metrics_path(LEARNER_METRICS)
    for i in range(50):
        append_metric(run, _episode(i))
    follower = MetricsFollower(path, max_bytes_per_poll=1000)
    got: list[int] = []
    for _ in range(100):
        records = follower.poll().records
        if not records and follower.offset == path.stat().st_size:
            break
        got += [r.episode_index for r in records]  # type: ignore[union-attr]
    assert got == list(range(50))


def _slow(data: dict[str, object]) -> object:
    # The careful path alone: what the type-signature fast path must agree with.
    from adp import runstate

    saved = runstate._fast
    try:
        runstate._fast = lambda d, k: None  # type: ignore[assignment]
        return record_from_dict(data, source="s")
    finally:
        runstate._fast = saved


@pytest.mark.parametrize(
    "change",
    [
        {},
        {"score": None},
        {"t": 5},  # an integer time is a number
        {"updates": -1},
        {"world_id": True},  # a bool is not a count
        {"time_s": float("nan")},
        {"t": float("inf")},
        {"success": 0},
        {"extra_key": 1.5},
        {"extra_key": "text"},
        {"length": 3.0},
        {"return": None},
    ],
)
def test_fast_and_careful_parsing_agree(change: dict[str, object]) -> None:
    data = record_to_dict(_episode()) | change
    try:
        expected: object = _slow(data)
    except RunStateError as exc:
        with pytest.raises(RunStateError) as got:
            record_from_dict(data, source="s")
        assert str(got.value) == str(exc)
        return
    assert record_from_dict(data, source="s") == expected


def test_fast_path_fills_absent_optional_fields() -> None:
    data = record_to_dict(_update())
    del data["q_max"], data["actor_loss"]
    r = record_from_dict(data)
    assert isinstance(r, UpdateMetrics) and r.q_max is None and r.actor_loss is None
    assert r == _slow(data)
