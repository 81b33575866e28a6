"""The dashboard page in headless Chromium: actors, checkpoints, curves and the episode viewer
show the run's numbers.

Needs Debian's ``chromium`` (installed here with apt-get when absent; never a downloaded
browser build) and Playwright's Python package (the dev extra).  Set
``ADP_DASHBOARD_DOCS_SCREENSHOT=1`` to also write the README's screenshot, docs/dashboard.png.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from adp.dashboard.server import BackgroundServer
from adp.dashboard.synthetic import SyntheticRun, build_run

pytestmark = pytest.mark.browser

CHROMIUM = "/usr/bin/chromium"
LAUNCH_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
REPO = Path(__file__).resolve().parents[1]


def _ensure_chromium() -> None:
    if Path(CHROMIUM).exists():
        return
    if shutil.which("apt-get") is None or os.geteuid() != 0:
        pytest.skip(
            "chromium is not installed and cannot be installed here (needs apt-get as root)"
        )
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    subprocess.run(["apt-get", "update", "-q"], check=True, env=env, timeout=600)
    subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], check=True, env=env, timeout=900)


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    playwright = pytest.importorskip("playwright.sync_api", reason="pip install -e .[dev]")
    _ensure_chromium()
    profile = tmp_path_factory.mktemp("chromium-profile")
    with playwright.sync_playwright() as p:
        # A persistent context is how Playwright takes a fresh --user-data-dir of our own.
        context = p.chromium.launch_persistent_context(
            str(profile),
            executable_path=CHROMIUM,
            args=LAUNCH_FLAGS,
            headless=True,
            viewport={"width": 1400, "height": 900},
        )
        yield context
        context.close()


@pytest.fixture(scope="module")
def run_dirs(tmp_path_factory: pytest.TempPathFactory) -> list[SyntheticRun]:
    """The runs the page shows.  A realistic synthetic run for now; once a short local
    training exists, build the first one with it here instead (the checks read the numbers
    from the run directory's own files through the API, not from the synthetic builder)."""
    root = tmp_path_factory.mktemp("runs")
    return [
        build_run(root / "adp-ddp-start", name="adp-ddp-start", checkpoints=12, episodes=900),
        build_run(
            root / "adp-slow",
            name="adp-slow",
            checkpoints=8,
            episodes=500,
            seed=5,
            skill=0.4,
            recorded=0,
            evaluations=False,
        ),  # fmt: skip
    ]


def _api(url: str, path: str) -> Any:
    import json
    import urllib.request

    with urllib.request.urlopen(url + path, timeout=10) as r:
        return json.loads(r.read())


def test_page_shows_the_run(browser: Any, run_dirs: list[SyntheticRun], tmp_path: Path) -> None:
    with BackgroundServer([r.rundir.path for r in run_dirs], squeue=False) as url:
        page = browser.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(url)
        page.wait_for_selector("body[data-loaded='1']", timeout=20_000)

        actors = _api(url, "/api/runs/0/actors")["actors"]
        rows = page.locator("#actors tbody tr")
        assert rows.count() == len(actors) == 4
        for a in actors:
            row = page.locator(f"#actors tr[data-actor='{a['actor_id']}']")
            assert row.locator(".pill").inner_text() == a["status"]
            assert row.locator("td").nth(3).inner_text() == f"{a['episodes_written']:,}"
        assert page.locator("#actors .pill.stale").count() == 1

        ck = _api(url, "/api/runs/0/checkpoints")
        latest = page.locator("#checkpoints tr.latest")
        assert latest.get_attribute("data-version") == str(ck["latest"]) == "12"
        assert "latest" in latest.inner_text()
        best = page.locator(f"#checkpoints tr[data-version='{ck['best']}']")
        assert "best" in best.inner_text()
        assert page.locator("#checkpoints a[download]").count() == 3  # the files kept on disk

        updates = _api(url, "/api/runs/0/learner")["latest"]["updates"]
        card = page.locator("#learner-cards .card[data-key='updates'] .v")
        assert card.inner_text() == f"{updates:,}"

        curves = [_api(url, f"/api/runs/{i}/curves?group=split") for i in (0, 1)]
        n_series = sum(len(c["groups"]) for c in curves)  # both runs are compared by default
        paths = page.locator("#chart-success path.series")
        assert paths.count() == n_series
        for k, g in enumerate(g for c in curves for g in c["groups"]):
            assert paths.nth(k).get_attribute("data-points") == str(len(g["x"]))
        page.locator("#compare input").nth(1).uncheck()
        page.wait_for_function(
            f"document.querySelectorAll('#chart-success path.series').length == "
            f"{len(curves[0]['groups'])}"
        )
        page.locator("#compare input").nth(1).check()
        page.wait_for_function(
            f"document.querySelectorAll('#chart-success path.series').length == {n_series}"
        )

        # The episode viewer: world, path coloured by fidelity, plan, schedule.
        listing = _api(url, "/api/runs/0/episodes")["episodes"]
        first = listing[0]
        page.select_option("#episode-pick", first["file"])
        page.wait_for_selector("#episode:not([hidden]) #world svg .robot-path")
        episode = _api(url, f"/api/runs/0/episode?file={first['file']}")
        assert page.locator("#world circle.obstacle").count() == len(episode["world"]["obstacles"])
        assert page.locator("#world .robot-path").get_attribute("data-points") == str(
            len(episode["poses"]["xyyaw"])
        )
        colours = {
            page.locator("#world .robot-path line").nth(i).get_attribute("stroke")
            for i in range(0, episode["steps"] - 1, 5)
        }
        assert len(colours) > 2  # fidelity varies along the path
        assert page.locator("#world .plan line").count() > 0
        page.eval_on_selector(
            "#step", "e => { e.value = 10; e.dispatchEvent(new Event('input')); }"
        )
        assert page.locator("#step-label").inner_text().startswith("10 /")
        assert page.locator("#chart-dt rect.marker").count() == 1
        assert page.locator("#chart-schedule path.series").count() == 4  # T, p, alpha, N/10
        assert "world" in page.locator("#episode-info").inner_text()
        assert page.locator("#tables table").count() >= 3
        assert errors == []

        page.evaluate("window.scrollTo(0, 0)")
        shot = tmp_path / "dashboard.png"
        page.screenshot(path=str(shot), full_page=True)
        assert shot.stat().st_size > 10_000
        if os.environ.get("ADP_DASHBOARD_DOCS_SCREENSHOT"):
            (REPO / "docs").mkdir(exist_ok=True)
            page.screenshot(path=str(REPO / "docs" / "dashboard.png"), full_page=True)
        page.close()


def test_page_survives_bad_files(browser: Any, tmp_path: Path) -> None:
    from adp.dashboard.synthetic import add_bad_files

    synth = build_run(tmp_path / "run", checkpoints=3, episodes=60, recorded=1)
    add_bad_files(synth.rundir)
    with BackgroundServer([synth.rundir.path], squeue=False) as url:
        page = browser.new_page()
        page.goto(url)
        page.wait_for_selector("body[data-loaded='1']", timeout=20_000)
        assert page.locator("#warnings-section").is_visible()
        assert int(page.locator("#warning-count").inner_text()) >= 5
        assert page.locator("#actors .pill.unreadable").count() == 1
        assert page.locator("#checkpoints tbody tr").count() == 3
        page.close()
