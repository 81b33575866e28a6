"""adp.watch.DirWatcher: wake on a complete file, time out without one, fall back to sleeping,
folders that appear later, and no descriptor left open."""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path

import pytest

from adp import watch
from adp.fileio import atomic_write_text
from adp.watch import DirWatcher

linux = pytest.mark.skipif(not watch.inotify_available(), reason="inotify is Linux only")
LONG = 5.0
"""A timeout no wake-up in these tests comes near: "woke before it" cannot flake."""


def later(delay: float, fn) -> threading.Thread:  # type: ignore[no-untyped-def]
    t = threading.Thread(target=lambda: (time.sleep(delay), fn()), daemon=True)
    t.start()
    return t


def timed_wait(w: DirWatcher, timeout: float) -> tuple[bool, float]:
    t0 = time.monotonic()
    got = w.wait(timeout)
    return got, time.monotonic() - t0


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


@linux
def test_wakes_on_a_file_renamed_in(tmp_path: Path) -> None:
    with DirWatcher(tmp_path) as w:
        assert w.active
        t = later(0.1, lambda: atomic_write_text(tmp_path / "latest.json", "{}"))
        got, dt = timed_wait(w, LONG)
        t.join()
        assert got and dt < LONG


@linux
def test_an_event_before_wait_is_not_lost(tmp_path: Path) -> None:
    with DirWatcher(tmp_path) as w:
        os.replace(_tmp(tmp_path, "a"), tmp_path / "a")
        assert w.wait(LONG)
        assert not w.drain(), "one event, one wake-up"


@linux
def test_hard_link_wakes_and_temporaries_do_not(tmp_path: Path) -> None:
    with DirWatcher(tmp_path) as w:
        tmp = _tmp(tmp_path, "ep-000001.mcap")  # created, written, closed: all ignored
        assert not w.drain()
        os.link(tmp, tmp_path / "ep-000001.mcap")  # how EpisodeWriter completes a file
        assert w.drain()


@linux
def test_match_filters_names(tmp_path: Path) -> None:
    with DirWatcher(tmp_path, match=lambda n: n == "latest.json") as w:
        atomic_write_text(tmp_path / "policy-000001.pt", "x")
        assert not w.drain()
        atomic_write_text(tmp_path / "latest.json", "{}")
        assert w.drain()


@linux
def test_times_out_without_an_event(tmp_path: Path) -> None:
    with DirWatcher(tmp_path) as w:
        (tmp_path / "sub").mkdir()  # a folder is not a file: no wake-up
        got, dt = timed_wait(w, 0.3)
        assert not got and dt >= 0.29


def test_fallback_sleeps_for_the_timeout(tmp_path: Path) -> None:
    with DirWatcher(tmp_path, enabled=False) as w:
        assert not w.active
        atomic_write_text(tmp_path / "a", "x")
        got, dt = timed_wait(w, 0.2)
        assert not got and dt >= 0.19
        assert not w.drain()


def test_fallback_when_inotify_is_missing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(watch, "_LIBC", None)
    with DirWatcher(tmp_path) as w:
        assert not w.active
        got, dt = timed_wait(w, 0.1)
        assert not got and dt >= 0.09


@linux
def test_fallback_when_inotify_init_fails(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    class Failing:
        @staticmethod
        def inotify_init1(flags: int) -> int:
            return -1  # e.g. EMFILE: the per-user instance limit

    monkeypatch.setattr(watch, "_LIBC", Failing)
    w = DirWatcher(tmp_path)
    assert not w.active
    assert not w.wait(0.01)
    w.close()


@linux
def test_no_descriptor_leaks_over_many_watchers(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    before = open_fds()
    for i in range(300):  # well past the default of 128 inotify instances per user
        with DirWatcher([tmp_path, tmp_path / "missing"], subdirs=lambda n: True) as w:
            atomic_write_text(tmp_path / f"f{i % 3}", "x")
            assert w.wait(LONG)
        w.close()  # closing twice is fine
    for _ in range(50):
        DirWatcher(tmp_path).close()
    assert open_fds() == before


@linux
def test_folder_created_later(tmp_path: Path) -> None:
    target = tmp_path / "run" / "checkpoints"  # neither exists yet
    with DirWatcher(target) as w:
        assert not w.drain()
        target.mkdir(parents=True)
        w.drain()  # its appearance may wake: the caller just looks and finds nothing
        t = later(0.1, lambda: atomic_write_text(target / "latest.json", "{}"))
        got, dt = timed_wait(w, LONG)
        t.join()
        assert got and dt < LONG
        assert not w.drain()


@linux
def test_new_subfolders_are_watched(tmp_path: Path) -> None:
    from adp.rundir import parse_actor_name

    (tmp_path / "actor-000").mkdir()
    is_actor = lambda n: parse_actor_name(n) is not None  # noqa: E731
    with DirWatcher(tmp_path, subdirs=is_actor) as w:
        atomic_write_text(tmp_path / "actor-000" / "ep-000000.mcap", "x")
        assert w.drain()
        (tmp_path / "actor-001").mkdir()  # an actor that starts after the watcher
        assert w.wait(LONG)  # a new watched folder wakes (files may be in it already)
        t = later(0.1, lambda: atomic_write_text(tmp_path / "actor-001" / "ep-000000.mcap", "x"))
        got, dt = timed_wait(w, LONG)
        t.join()
        assert got and dt < LONG
        (tmp_path / "quarantine").mkdir()
        atomic_write_text(tmp_path / "quarantine" / "actor-001-ep-000000.mcap", "x")
        assert not w.drain(), "folders the filter refuses are not watched"


@linux
def test_folder_removed_and_recreated(tmp_path: Path) -> None:
    target = tmp_path / "checkpoints"
    target.mkdir()
    with DirWatcher(target) as w:
        target.rmdir()
        w.wait(0.2)
        target.mkdir()
        w.wait(0.2)
        atomic_write_text(target / "latest.json", "{}")
        assert w.wait(LONG)


@pytest.mark.skipif(sys.platform.startswith("linux"), reason="the non-Linux path")
def test_not_linux_sleeps(tmp_path: Path) -> None:
    assert not watch.inotify_available()
    assert not DirWatcher(tmp_path).active


def _tmp(folder: Path, final: str) -> Path:
    from adp.fileio import temp_path

    p = temp_path(folder / final)
    p.write_text("x")
    return p


# --- the two processes of a run ---------------------------------------------------------------
REPO = Path(__file__).resolve().parents[1]


def _run(tmp_path: Path, overrides: list[str]):  # type: ignore[no-untyped-def]
    from adp.config import load_config
    from adp.rundir import RunDir

    cfg = load_config(REPO / "configs" / "debug.yaml", overrides)
    return RunDir.create(tmp_path / "run", cfg)


@linux
@pytest.mark.slow
def test_waiting_actor_wakes_on_a_publication(tmp_path: Path, generated_worlds: Path) -> None:
    from actors.actor import Actor
    from adp.checkpoints import publish_policy
    from adp.config import config_hash

    rd = _run(tmp_path, [
        f"run.worlds={generated_worlds}", "run.world_ids=[0]",
        "actors.poll_interval=20", "actors.poll_max_interval=20",
    ])  # fmt: skip
    actor = Actor(rd.path, 0)
    try:
        policy = actor.initial_policy()
        publish = lambda: publish_policy(  # noqa: E731
            rd.checkpoints_dir, policy.act.actor, version=1, updates=1, transitions_seen=1,
            config_hash=config_hash(rd.config),
        )  # fmt: skip
        t = later(0.3, publish)
        t0 = time.monotonic()
        newer = actor.wait_for_newer(policy)
        dt = time.monotonic() - t0
        t.join()
        assert newer.version == 1
        assert dt < 15, f"woke after {dt:.1f} s; the poll alone would take 20 s"
    finally:
        actor.env.close()
        if actor._wake is not None:  # noqa: SLF001
            actor._wake.close()  # noqa: SLF001


@linux
@pytest.mark.slow
def test_idle_learner_ingests_a_new_episode_at_once(tmp_path: Path) -> None:
    import json
    import subprocess

    import numpy as np

    from adp.checkpoints import latest_version
    from adp.config import config_hash
    from adp.transport.synthetic import synthetic_episode, write_synthetic

    rd = _run(tmp_path, [
        "learner.batch_size=32", "learner.warmup_transitions=64", "learner.replay_size=4096",
        "learner.critic_hidden=[64, 64]", "learner.feature_hidden=[32]", "learner.log_every=20",
        "learner.ingest_interval=60",
    ])  # fmt: skip
    rng = np.random.default_rng(0)

    def episode(actor: int, i: int) -> None:
        rd.ensure_actor_dir(actor)
        ep = synthetic_episode(rng, n=25, terminal="truncated")
        write_synthetic(
            rd.episode_path(actor, i), ep, foxglove=False, actor_id=actor, world_id=0,
            policy_version=0, episode_index=i, config_hash=config_hash(rd.config),
        )  # fmt: skip

    episode(0, 0)  # 25 transitions, below the warm-up: the learner republishes the initial actor
    p = subprocess.Popen([sys.executable, "-m", "adp.cli", "learner", "--run-dir", str(rd.path)])
    try:
        deadline = time.monotonic() + 120
        while (latest_version(rd.checkpoints_dir) or 0) < 1:  # its first scan is done
            assert time.monotonic() < deadline and p.poll() is None
            time.sleep(0.1)
        time.sleep(1.0)  # idle now: no new files, the next scan is 60 s away
        t0 = time.monotonic()
        for i in range(3):  # into a folder that appears after the learner started
            episode(1, i)
        while (latest_version(rd.checkpoints_dir) or 0) < 2:
            assert p.poll() is None
            assert time.monotonic() - t0 < 30, "not ingested before the 60 s scan"
            time.sleep(0.1)
        st = json.loads((rd.learner_state_dir / "ingest.json").read_text())
        assert st["transitions"] > 25, "the new version follows new files"
    finally:
        rd.stop_path.touch()
        try:
            assert p.wait(timeout=60) == 0
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
