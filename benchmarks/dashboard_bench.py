"""Latency of the dashboard's API on a large synthetic run: 1,000 checkpoints, 100,000 episodes.

The run is written by ``adp.dashboard.synthetic.build_run`` (one learner metrics log of
~100,000 episode lines, ~1,000 update lines and 1,000 checkpoint lines; 4 actors; the newest
3 policy files; 3 recorded episodes; an evaluation file).  Then, over HTTP against a server
on this machine (``BackgroundServer``, refresh interval 0 so every request re-reads what
changed, the worst case):

- ``cold_read_s``: what a server does once at start: reading the whole run (``preload``).
- ``cold_page_load_s``: the page's requests on a server started *without* preload (the
  initial read is paid by the first request).
- ``first_page_load_s``: the page's requests right after a normal (preloaded) start.
- ``steady_page_load_s``: the page's requests while the run goes on: before each load, 20
  episode lines and 1 update line are appended (what a live run adds between two polls).
- ``browser_load_s``: in headless Chromium (when Playwright and Debian's chromium are
  installed), from opening the page on a started server until every panel is drawn.

A page load is the sequential sum of the requests the page makes (HTML, JS, CSS, overview,
actors, learner, checkpoints, tables, warnings, curves, episode list); the browser issues
most in parallel, so this is an upper bound.  Figures are medians over repeats; the
per-endpoint steady-state medians are in ``endpoints_ms``.

Usage: python benchmarks/dashboard_bench.py [--quick] [--json PATH] [--keep DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import tempfile
import time
import urllib.request
from datetime import UTC, datetime
from pathlib import Path

from bench_io import write_result

from adp.dashboard.server import BackgroundServer
from adp.dashboard.state import RunView
from adp.dashboard.synthetic import build_run
from adp.runstate import append_metric

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]  # fmt: skip
PAGE = (
    "/",
    "/app.js",
    "/charts.js",
    "/style.css",
    "/api/runs",
    "/api/runs/0/overview",
    "/api/runs/0/actors",
    "/api/runs/0/learner",
    "/api/runs/0/checkpoints",
    "/api/runs/0/tables",
    "/api/runs/0/warnings",
    "/api/runs/0/curves?group=split",
    "/api/runs/0/episodes?limit=500",
)


def fetch(url: str) -> tuple[float, int]:
    t = time.perf_counter()
    with urllib.request.urlopen(url, timeout=60) as r:
        n = len(r.read())
    return time.perf_counter() - t, n


def page_load(base: str) -> tuple[float, dict[str, float], int]:
    times, total = {}, 0
    for path in PAGE:
        dt, n = fetch(base + path)
        times[path] = dt
        total += n
    return sum(times.values()), times, total


def browser_loads(path: Path, repeats: int) -> list[float] | None:
    """Seconds from opening the page in headless Chromium until every panel is drawn (the
    page sets body[data-loaded]); None without Playwright or Debian's chromium."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None
    if not Path(CHROMIUM).exists():
        return None
    out = []
    with BackgroundServer([path], squeue=False) as url, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        for _ in range(repeats):
            page = browser.new_page()
            t = time.perf_counter()
            page.goto(url)
            page.wait_for_selector("body[data-loaded='1']", timeout=30_000)
            out.append(time.perf_counter() - t)
            page.close()
        browser.close()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 repeats instead of 7 (same run size)")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    ap.add_argument("--keep", type=Path, default=None, help="build the run here and keep it")
    ap.add_argument("--episodes", type=int, default=100_000, help="episode lines (default 1e5)")
    ap.add_argument("--checkpoints", type=int, default=1000, help="checkpoints (default 1000)")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="adp-dash-bench-") as tmp:
        return run(args, (args.keep or Path(tmp)) / "big")


def run(args: argparse.Namespace, path: Path) -> int:
    repeats = 3 if args.quick else 7
    t = time.perf_counter()
    synth = build_run(
        path,
        name="bench",
        checkpoints=args.checkpoints,
        episodes=args.episodes,
        log_every=1024,
        recorded=3,
        now=time.time(),
    )
    build_s = time.perf_counter() - t
    log = synth.rundir.metrics_path("learner")
    print(f"built {path} in {build_s:.1f} s ({log.stat().st_size / 1e6:.1f} MB metrics log)")

    cold_read = []
    for _ in range(repeats):
        t = time.perf_counter()
        RunView(path, squeue=False).refresh(force=True)
        cold_read.append(time.perf_counter() - t)

    cold_load = []
    for _ in range(repeats):
        with BackgroundServer([path], squeue=False, preload=False, refresh_interval_s=0) as url:
            cold_load.append(page_load(url)[0])

    first, steady, bytes_ = [], [], 0
    per_endpoint: dict[str, list[float]] = {p: [] for p in PAGE}
    last = synth.episodes[-1]
    index = last.episode_index
    for _ in range(repeats):
        with BackgroundServer([path], squeue=False, refresh_interval_s=0) as url:
            first.append(page_load(url)[0])
            for _ in range(5):
                for _ in range(20):
                    index += 1
                    append_metric(synth.rundir, dataclasses.replace(last, episode_index=index))
                append_metric(synth.rundir, synth.updates[-1])
                total, times, bytes_ = page_load(url)
                steady.append(total)
                for p, v in times.items():
                    per_endpoint[p].append(v)

    browser = browser_loads(path, max(5, repeats))  # noisier than the API: more repeats
    med = statistics.median
    out = {
        "benchmark": "dashboard",
        "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "quick": args.quick,
        "run": {
            "checkpoints": args.checkpoints,
            "episode_lines": args.episodes,
            "update_lines": len(synth.updates),
            "metrics_log_mb": round(log.stat().st_size / 1e6, 2),
            "actors": len(synth.heartbeats),
            "build_s": round(build_s, 2),
        },
        "repeats": repeats,
        "statistic": "median over repeats; a page load is the sequential sum of its requests",
        "load_average_1min": round(__import__("os").getloadavg()[0], 2),
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": __import__("os").cpu_count(),
        },
        "results": {
            "cold_read_s": med(cold_read),
            "cold_page_load_s": med(cold_load),
            "first_page_load_s": med(first),
            "steady_page_load_s": med(steady),
            "browser_load_s": None if browser is None else med(browser),
            "browser_load_range_s": None if browser is None else [min(browser), max(browser)],
            "page_bytes": bytes_,
            "endpoints_ms": {p: round(1e3 * med(v), 2) for p, v in per_endpoint.items()},
        },
    }
    r = out["results"]
    print(f"{'cold read (server start)':32s} {r['cold_read_s'] * 1e3:8.1f} ms")
    print(f"{'page load, no preload':32s} {r['cold_page_load_s'] * 1e3:8.1f} ms")
    print(f"{'first page load':32s} {r['first_page_load_s'] * 1e3:8.1f} ms")
    print(f"{'steady page load (live run)':32s} {r['steady_page_load_s'] * 1e3:8.1f} ms")
    if browser is not None:
        print(f"{'browser: open to drawn (Chromium)':32s} {r['browser_load_s'] * 1e3:8.1f} ms")
    for p, v in r["endpoints_ms"].items():
        print(f"  {p:38s} {v:8.2f} ms")
    if args.json:
        write_result(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
