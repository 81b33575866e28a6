"""Transition files: exact round trip, Foxglove channels, summaries, the writer's contract."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from adp.envs.observation import observation_size
from adp.errors import TransportError
from adp.fileio import is_temp
from adp.transport import (
    SCHEMA_VERSION,
    EpisodeWriter,
    read_episode,
    read_info,
    verify_file,
)
from adp.transport.schema import FIELD_NAMES, TRANSITIONS_TOPIC
from adp.transport.synthetic import MAX_KNOTS, synthetic_episode, write_synthetic

N = 25


@pytest.fixture()
def ep():
    return synthetic_episode(np.random.default_rng(5), n=N, act_dim=4, terminal="terminated")


def _writer(path: Path, **kw: Any) -> EpisodeWriter:
    args: dict[str, Any] = dict(
        obs_dim=6,
        act_dim=2,
        config_hash="h",
        actor_id=0,
        world_id=1,
        policy_version=0,
        episode_index=0,
        seed=0,
    )
    args.update(kw)
    return EpisodeWriter(path, **args)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
@pytest.mark.parametrize("foxglove", [True, False])
def test_round_trip_is_exact(tmp_path, ep, compression, foxglove):
    path = tmp_path / "ep-0.mcap"
    written = write_synthetic(path, ep, foxglove=foxglove, compression=compression)
    got = read_episode(path)
    a = got.arrays
    assert len(got) == N and got.info == written
    np.testing.assert_array_equal(a["obs"], ep.obs[:-1])
    np.testing.assert_array_equal(a["next_obs"], ep.obs[1:])
    np.testing.assert_array_equal(a["action"], ep.action)
    np.testing.assert_array_equal(a["reward"], ep.reward)
    np.testing.assert_array_equal(a["terminated"], ep.terminated)
    np.testing.assert_array_equal(a["truncated"], ep.truncated)
    np.testing.assert_array_equal(a["sim_time"], ep.sim_time)
    np.testing.assert_array_equal(a["wall_time"], ep.wall_time)
    np.testing.assert_array_equal(a["planner_time"], ep.planner_time)
    np.testing.assert_array_equal(a["schedule_params"], ep.schedule_params)
    np.testing.assert_array_equal(a["step"], np.arange(N))
    for t, dt in enumerate(ep.schedule_dt):
        k = int(a["schedule_len"][t])
        assert k == len(dt)
        np.testing.assert_array_equal(a["schedule_dt"][t, :k], dt.astype(np.float32))
        assert not a["schedule_dt"][t, k:].any()
    assert a["schedule_dt"].shape == (N, MAX_KNOTS)
    for key, value in (
        ("actor_id", 3),
        ("world_id", 42),
        ("policy_version", 7),
        ("episode_index", 11),
    ):
        assert (a[key] == value).all() and a[key].shape == (N,)
    assert a["obs"].dtype == np.float32 and a["terminated"].dtype == np.bool_
    assert not a["obs"].flags.writeable  # views of the file buffer


def test_summary_fields(tmp_path, ep):
    path = tmp_path / "ep-0.mcap"
    write_synthetic(path, ep, foxglove=False)
    info = read_info(path)
    assert info.schema_version == SCHEMA_VERSION
    assert info.config_hash == "cfg-0123abcd"
    assert (info.actor_id, info.world_id, info.policy_version, info.episode_index, info.seed) == (
        3,
        42,
        7,
        11,
        1234,
    )
    assert (info.obs_dim, info.act_dim, info.length) == (observation_size(4), 4, N)
    assert info.episode_return == pytest.approx(float(np.sum(ep.reward, dtype=np.float64)))
    assert (info.success, info.collision, info.timeout) == (True, False, False)
    assert info.schedule_params == ("T", "N", "p", "alpha")
    assert info.sim_duration == pytest.approx(0.25 * N)
    assert info.planner_time_mean == pytest.approx(float(np.mean(ep.planner_time)), rel=1e-6)
    assert info.extra == {"method": "synthetic"} and info.foxglove is False
    assert verify_file(path) == info


def test_summary_is_read_without_the_transition_block(tmp_path, ep):
    """read_info must not touch the block: damage the block's chunk and it still works."""
    path = tmp_path / "ep-0.mcap"
    write_synthetic(path, ep, foxglove=False, compression="none")
    info = read_info(path)
    data = bytearray(path.read_bytes())
    at = data.find(ep.obs[3].tobytes())  # uncompressed chunk: the raw observation row
    assert at > 0
    data[at + 5] ^= 0xFF
    path.write_bytes(bytes(data))
    assert read_info(path) == info
    with pytest.raises(TransportError, match="ep-0.mcap"):
        read_episode(path)


def test_foxglove_channels_and_schemas(tmp_path, ep):
    path = tmp_path / "ep-0.mcap"
    write_synthetic(path, ep, foxglove=True)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        channels = {c.topic: c for c in summary.channels.values()}
        names = {t: summary.schemas[c.schema_id].name for t, c in channels.items()}
        assert names == {
            TRANSITIONS_TOPIC: "adp.TransitionBlock",
            "/scan": "foxglove.LaserScan",
            "/robot/pose": "foxglove.PoseInFrame",
            "/plan": "foxglove.SceneUpdate",
        }
        layout = json.loads(summary.schemas[channels[TRANSITIONS_TOPIC].schema_id].data)
        assert layout["schema_version"] == SCHEMA_VERSION
        assert tuple(c["name"] for c in layout["columns"]) == FIELD_NAMES
        for topic in ("/scan", "/robot/pose", "/plan"):
            assert channels[topic].message_encoding == "json"
            schema = summary.schemas[channels[topic].schema_id]
            assert schema.encoding == "jsonschema"
            assert json.loads(schema.data)["type"] == "object"
        assert summary.statistics is not None
        counts = summary.statistics.channel_message_counts
        assert all(counts[channels[t].id] == N for t in ("/scan", "/robot/pose", "/plan"))
        scans = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/scan"])]
        plans = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/plan"])]
        poses = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/robot/pose"])]
    s = scans[3]
    assert s["frame_id"] == "world" and len(s["ranges"]) == 720
    assert s["timestamp"] == {"sec": 0, "nsec": 750_000_000}  # simulated time of step 3
    np.testing.assert_allclose(s["ranges"], ep.scans[3], atol=5e-4)
    x, y, yaw = ep.poses[3]
    q = poses[3]["pose"]["orientation"]
    assert poses[3]["pose"]["position"]["x"] == pytest.approx(x)
    assert poses[3]["pose"]["position"]["y"] == pytest.approx(y)
    assert 2 * np.arctan2(q["z"], q["w"]) == pytest.approx(yaw)
    line = plans[3]["entities"][0]["lines"][0]
    assert line["type"] == 0 and len(line["points"]) == len(ep.plans[3])
    assert line["points"][0]["x"] == pytest.approx(ep.plans[3][0, 0], abs=1e-4)


def test_foxglove_switch_off_records_no_visualisation(tmp_path, ep):
    path = tmp_path / "ep-0.mcap"
    write_synthetic(path, ep, foxglove=False)  # add_visualisation is called, and ignored
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert [c.topic for c in summary.channels.values()] == [TRANSITIONS_TOPIC]
    assert summary.statistics is not None and summary.statistics.message_count == 1


def test_no_final_file_until_close(tmp_path):
    final = tmp_path / "actor-000" / "ep-000004.mcap"
    w = _writer(final)
    w.add_step(np.zeros(6), [0, 0], 1.0, np.ones(6), False, False, sim_time=0, planner_time=0)
    w.add_step(np.ones(6), [0, 0], 1.0, np.ones(6), False, True, sim_time=0.25, planner_time=0)
    (tmp,) = final.parent.iterdir()
    assert tmp == w.temp_path and is_temp(tmp) and tmp.name.startswith(".ep-000004.mcap.")
    assert not final.exists()
    w.close(success=False, collision=False, timeout=True)
    assert list(final.parent.iterdir()) == [final]
    assert read_episode(final).info.length == 2
    with pytest.raises(TransportError, match="already closed"):
        w.add_step(np.ones(6), [0, 0], 1.0, np.ones(6), False, True, sim_time=1, planner_time=0)


def test_close_never_replaces_an_existing_episode(tmp_path):
    final = tmp_path / "ep-0.mcap"
    w = _writer(final)
    w.add_step(np.zeros(6), [0, 0], 1.0, np.ones(6), True, False, sim_time=0, planner_time=0)
    final.write_bytes(b"another writer's episode")
    with pytest.raises(FileExistsError):
        w.close(success=True, collision=False, timeout=False)
    assert list(tmp_path.iterdir()) == [final]
    assert final.read_bytes() == b"another writer's episode"


def test_abort_leaves_nothing(tmp_path):
    w = _writer(tmp_path / "ep-0.mcap")
    w.add_step(np.zeros(6), [0, 0], 1.0, np.ones(6), False, False, sim_time=0, planner_time=0)
    w.abort()
    w.abort()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(RuntimeError):
        with _writer(tmp_path / "ep-1.mcap") as w2:
            w2.add_step(
                np.zeros(6), [0, 0], 1, np.ones(6), False, False, sim_time=0, planner_time=0
            )
            raise RuntimeError("actor crashed")
    assert list(tmp_path.iterdir()) == []


def test_close_refuses_unfinished_episode_and_discards_it(tmp_path):
    w = _writer(tmp_path / "ep-0.mcap")
    w.add_step(np.zeros(6), [0, 0], 1.0, np.ones(6), False, False, sim_time=0, planner_time=0)
    with pytest.raises(ValueError, match="neither terminated nor truncated"):
        w.close(success=False, collision=False, timeout=False)
    assert list(tmp_path.iterdir()) == []
    w = _writer(tmp_path / "ep-1.mcap")
    with pytest.raises(ValueError, match="no steps"):
        w.close(success=False, collision=False, timeout=False)
    w = _writer(tmp_path / "ep-2.mcap")
    w.add_step(np.zeros(6), [0, 0], 1.0, np.ones(6), True, False, sim_time=0, planner_time=0)
    with pytest.raises(ValueError, match="at most one"):
        w.close(success=True, collision=True, timeout=False)
    assert list(tmp_path.iterdir()) == []


def test_writer_rejects_bad_steps(tmp_path):
    w = _writer(tmp_path / "ep-0.mcap", schedule_params=("T",), max_knots=3)
    ok = dict(sim_time=0.0, planner_time=0.0, schedule_params=[2.0], schedule_dt=[0.5, 0.5])
    with pytest.raises(ValueError, match=r"obs has shape \(5,\)"):
        w.add_step(np.zeros(5), [0, 0], 0, np.zeros(6), False, False, **ok)
    with pytest.raises(ValueError, match="action has non-finite"):
        w.add_step(np.zeros(6), [np.nan, 0], 0, np.zeros(6), False, False, **ok)
    with pytest.raises(ValueError, match="schedule_params"):
        w.add_step(
            np.zeros(6),
            [0, 0],
            0,
            np.zeros(6),
            False,
            False,
            sim_time=0,
            planner_time=0,
            schedule_dt=[0.5],
        )
    with pytest.raises(ValueError, match="more than max_knots"):
        w.add_step(
            np.zeros(6),
            [0, 0],
            0,
            np.zeros(6),
            False,
            False,
            sim_time=0,
            planner_time=0,
            schedule_params=[2.0],
            schedule_dt=[0.5] * 4,
        )
    w.add_step(np.zeros(6), [0, 0], 0, np.ones(6), False, False, **ok)
    with pytest.raises(ValueError, match="must chain"):
        w.add_step(np.zeros(6), [0, 0], 0, np.ones(6), False, False, **ok)
    w.add_step(np.ones(6), [0, 0], 0, np.ones(6), True, False, **{**ok, "sim_time": 0.25})
    with pytest.raises(ValueError, match="already ended"):
        w.add_step(np.ones(6), [0, 0], 0, np.ones(6), False, False, **{**ok, "sim_time": 0.5})
    w.abort()
    (tmp_path / "ep-9.mcap").write_bytes(b"")
    with pytest.raises(FileExistsError, match="ep-9.mcap"):
        _writer(tmp_path / "ep-9.mcap")
    with pytest.raises(ValueError, match="compression"):
        _writer(tmp_path / "ep-8.mcap", compression="gzip")
