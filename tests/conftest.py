"""Shared test fixtures: where the official BARN worlds are, and a generated world directory."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def official_barn_dir() -> Path | None:
    env = os.environ.get("ADP_BARN_DIR")
    cand = Path(env) if env else REPO.parent / "shared" / "barn"
    return cand if (cand / "grid_files").is_dir() else None


@pytest.fixture(autouse=True)
def _shared_fs_policy() -> Iterator[None]:
    """Each test starts with adp.sharedfs's default retry policy (a learner or actor built in
    a test process sets the process-wide one from its run's config)."""
    from adp import sharedfs

    yield
    sharedfs.configure(sharedfs.RetryPolicy())


def _ignored_or_blocked() -> set[signal.Signals]:
    """The job signals (slurm_cluster.JOB_SIGNALS) ignored or blocked in this thread: every
    process a test starts inherits them, and a job shell cannot trap them."""
    from slurm_cluster import JOB_SIGNALS

    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    return {s for s in JOB_SIGNALS if s in blocked or signal.getsignal(s) is signal.SIG_IGN}


@pytest.fixture(autouse=True)
def _job_signals_left_as_found() -> Iterator[None]:
    """A test that leaves a job signal ignored or blocked in this process fails, and the
    signal is put back to its default, unblocked, for the tests after it."""
    before = _ignored_or_blocked()
    yield
    left = _ignored_or_blocked() - before
    if left:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, left)
        for s in left:
            if signal.getsignal(s) is signal.SIG_IGN:
                signal.signal(s, signal.SIG_DFL)
        names = ", ".join(sorted(s.name for s in left))
        pytest.fail(f"the test left {names} ignored or blocked in the test process")


@pytest.fixture(scope="session")
def barn_dir() -> Path:
    d = official_barn_dir()
    if d is None:
        pytest.skip("official BARN worlds not found (set ADP_BARN_DIR)")
    return d


@pytest.fixture(scope="session")
def generated_worlds(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small world directory made by the project's own generator (ids 0..5: the easier
    fill levels come first)."""
    from adp.worlds.generator import generate_set

    out = tmp_path_factory.mktemp("worlds")
    generate_set(out, 6, seed=7)
    return out


XDIST_GROUPS = {
    # One real cluster per kind per test process: every test of a kind on one worker, so
    # that one cluster is started (its tests share it and run one at a time, as they were
    # written to) and the two kinds' clusters, which share nothing, run side by side.
    "slurm_cluster": "slurm",
    "multinode_cluster": "multinode",
    # The two page tests share a module fixture that trains for 45 s: one worker builds it.
    "browser": "browser",
}
"""The pytest-xdist group (``--dist loadgroup``) of the tests that use each fixture."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist (``-n N --dist loadgroup``, as ``scripts/dev.sh test`` runs it): the
    tests of :data:`XDIST_GROUPS` get their group; the grouped tests come first (each group is
    one unit of work, the longest), then the ``slow`` tests, then the rest, so that the run
    does not end on one long test.  A serial run keeps the collection order."""
    if not hasattr(config, "workerinput"):  # not an xdist worker
        return
    rank: dict[int, int] = {}
    for item in items:
        fixtures = set(getattr(item, "fixturenames", ()))
        groups = {g for name, g in XDIST_GROUPS.items() if name in fixtures}
        for group in sorted(groups):
            item.add_marker(pytest.mark.xdist_group(group))
        rank[id(item)] = 0 if groups else 1 if item.get_closest_marker("slow") else 2
    items.sort(key=lambda item: rank[id(item)])  # stable: modules keep their order


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--turning-plant",
        default="barn",
        help="the plant tests/test_sim_turning.py holds to the ODE reference (default barn; "
        "barn-v1 shows where the old plant differs)",
    )


@pytest.fixture(scope="session")
def turning_plant(request: pytest.FixtureRequest) -> str:
    """The plant that tests/test_sim_turning.py holds to the ODE reference."""
    return str(request.config.getoption("--turning-plant"))
