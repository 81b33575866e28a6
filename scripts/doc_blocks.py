"""The generated blocks of the README and docs/: markdown made from the committed results.

A block ``<!-- generate NAME ARG... -->`` ... ``<!-- end generate -->`` in README.md or a page
of docs/ holds ``GENERATORS[NAME](root, *ARGS)``, computed from the committed files under
`root` (the repository); ``scripts/readme_tables.py`` rewrites the blocks and ``--check``
fails when one differs.  Every number the README and docs quote from a committed file is in
such a block or in an ``include`` block, so none of them is typed by hand.

Each generator reads only committed files and says which ones in its block's text.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

Generator = Callable[..., str]
GENERATORS: dict[str, Generator] = {}


class GenerateError(ValueError):
    """A generated block that cannot be made: a bad name or argument, or a file it needs."""


def generator(name: str) -> Callable[[Generator], Generator]:
    def register(fn: Generator) -> Generator:
        GENERATORS[name] = fn
        return fn

    return register


def load(root: Path, rel: str) -> Any:
    path = root / rel
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise GenerateError(f"no file {rel}") from None
    except ValueError as exc:
        raise GenerateError(f"{rel}: not JSON ({exc})") from None


def table(header: Sequence[str], rows: Iterable[Sequence[Any]], align: str = "") -> str:
    """A markdown table; `align` one letter per column (l or r; default: l then r)."""
    header = list(header)
    align = align or "l" + "r" * (len(header) - 1)
    sep = ["--:" if a == "r" else ":--" for a in align]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(sep) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def f(value: float | None, digits: int = 2) -> str:
    """A number with `digits` decimals and thousands separators; – for None or NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:,.{digits}f}"


def x(ratio: float | None, digits: int = 1) -> str:
    return "–" if ratio is None else f"{ratio:,.{digits}f}x"


def pct(share: float | None, digits: int = 0) -> str:
    return "–" if share is None else f"{100 * share:.{digits}f} %"


def source(*files: str) -> str:
    return "Source: " + ", ".join(f"`{p}`" for p in files) + "."


def load_range(doc: dict[str, Any]) -> str:
    """The 1-minute load average a timing ran under, as its JSON recorded it."""
    for a, b in (("loadavg_start", "loadavg_end"), ("load_average_start", "load_average_end")):
        if a in doc and b in doc:
            return f"load average {doc[a][0]:.2f} at the start, {doc[b][0]:.2f} at the end"
    if "load_average_1min" in doc:
        return f"load average {doc['load_average_1min']:.2f}"
    return "load average not recorded"


def made(doc: dict[str, Any]) -> str:
    """How a result was made, from its provenance block."""
    prov = doc.get("provenance") or {}
    if prov.get("recorded") is False:
        return f"committed in `{prov['committed_in'][:7]}`; its run-time commit was not recorded"
    if not prov:
        return "provenance not recorded"
    dirty = " with local changes" if prov.get("dirty") else ""
    m = prov.get("machine") or {}
    return (
        f"`{prov['command']}` at `{str(prov.get('commit'))[:7]}`{dirty} on {m.get('cores')} "
        f"cores, {m.get('memory_gb')} GB"
    )


# --- planner core ------------------------------------------------------------------------


@generator("planner")
def planner(root: Path) -> str:
    rel = "results/bench/planner.json"
    d = load(root, rel)
    rows = [
        (r["planner"], r["N"], f(r["c_us"], 0), f(r["c_steps_per_s"] / 1e6, 1),
         f(r["numpy_us"], 0), x(r["speedup_vs_numpy"], 0))
        for r in d["rows"]
    ]  # fmt: skip
    head = ("planner", "N", "C µs/plan", "C Msteps/s", "numpy reference µs/plan", "C vs numpy")
    g, fit = d["grid_build"], d["scaling"]["fit"]
    return "\n\n".join([
        table(head, rows),
        f"Scan-grid build ({g['cells']:,} cells): {f(g['c_us'], 0)} µs in C, "
        f"{f(g['numpy_us'], 0)} µs in numpy. MPPI's cost over K x N: "
        f"{f(fit['ns_per_sample_step'], 1)} ns per sample-step plus "
        f"{f(fit['intercept_us'], 0)} µs (R² {fit['r2']:.3f}; "
        "`results/bench/planner_scaling.png`). One pinned core, medians, "
        f"{load_range(d)}. {source(rel)}",
    ])  # fmt: skip


@generator("planner-peers")
def planner_peers(root: Path) -> str:
    rel = "results/bench/planner.json"
    d = load(root, rel)
    rows = [
        (r["N"], f(r["c_side_by_side_us"], 0), f(r["c_point_footprint_us"], 0),
         f(r["pytorch_mppi_us"], 0), x(r["speedup_vs_pytorch_mppi"]),
         x(r["speedup_vs_pytorch_mppi_point_footprint"]), f(r["numpy_vectorised_mppi_us"], 0),
         x(r["speedup_vs_numpy_vectorised"]), pct(r["exact_check_share"]))
        for r in d["rows"] if r["kind"] == "mppi"
    ]  # fmt: skip
    head = ("N", "C, exact box", "C, point footprint", "pytorch-mppi", "ratio (exact)",
            "ratio (point)", "numpy vectorised", "ratio", "poses the field cannot decide")  # fmt: skip
    t = d["targets"]

    def met(ok: bool) -> str:
        return "met" if ok else "**missed**"

    return "\n\n".join([
        table(head, rows),
        f"Targets: MPPI 550 x 20 within {f(t['mppi_550x20_us_target'], 0)} µs: "
        f"{met(t['mppi_550x20_met'])} ({f(t['mppi_550x20_us'], 0)} µs); 20x its numpy twin: "
        f"{met(t['vs_numpy_met'])} ({x(t['vs_numpy'], 0)}); 10x pytorch-mppi: "
        f"{met(t['vs_pytorch_mppi_met'])} with the exact footprint test "
        f"({x(t['vs_pytorch_mppi'])}), {x(t['vs_pytorch_mppi_point_footprint'])} without it. "
        f"{source(rel)}",
    ])  # fmt: skip


# --- simulation ----------------------------------------------------------------------------


@generator("raycast")
def raycast(root: Path) -> str:
    rel = "results/bench/raycast.json"
    d = load(root, rel)
    t = d["timings"]
    c = t["c_scan_us"]
    rows = [
        ("C ray caster: one sweep of the circles over the beams", f(c / 1e3, 3), "1.0x"),
        ("C ray caster: ray by ray over a 0.15 m grid", f(t["c_walk_scan_us"] / 1e3, 3),
         x(t["c_walk_scan_us"] / c)),
        ("numpy twin", f(t["numpy_twin_scan_us"] / 1e3, 3), x(t["numpy_twin_scan_us"] / c, 0)),
        ("pybullet `rayTestBatch`, one merged mesh", f(t["pybullet_mesh_scan_us"] / 1e3, 3),
         x(t["pybullet_mesh_scan_us"] / c, 0)),
        ("pybullet `rayTestBatch`, the cylinder bodies", f(t["pybullet_bodies_scan_us"] / 1e3, 3),
         x(t["pybullet_bodies_scan_us"] / c, 0)),
    ]  # fmt: skip
    return "\n\n".join([
        table(("720-beam scan", "ms", "vs the C sweep"), rows),
        f"World {d['world']}: {d['cylinders_kept']} cylinders built, "
        f"{d['cylinders_skipped_enclosed']} enclosed ones skipped; the first world takes "
        f"{f(t['world_build_first_ms'], 0)} ms to build, the next ones {f(t['world_reload_pool_ms'], 1)} "
        f"ms from the pool. {source(rel)}",
    ])  # fmt: skip


@generator("tracking")
def tracking(root: Path) -> str:
    rel = "results/bench/raycast.json"
    d = load(root, rel)["tracking"]
    rows = []
    for key, r in d.items():
        rate, v, w = key.split()
        rise = [f"v {f(r['v_rise_90_s'], 2)} s" if "v_rise_90_s" in r else "",
                f"w {f(r['w_rise_90_s'], 2)} s" if "w_rise_90_s" in r else ""]  # fmt: skip
        err = max(abs(r.get("v_steady_err_pct", 0.0)), abs(r.get("w_steady_err_pct", 0.0)))
        rows.append((rate.replace("hz", " Hz"), v.split("=")[1], w.split("=")[1],
                     ", ".join(s for s in rise if s), f"{err:.3f} %"))  # fmt: skip
    head = ("physics", "v (m/s)", "w (rad/s)", "90 % rise from rest", "steady-state error")
    return table(head, rows, "lrrll") + "\n\n" + source(rel)


@generator("sim")
def sim(root: Path, rel: str = "results/bench/sim.json") -> str:
    d = load(root, rel)
    rows = []
    for plant in ("barn", "ideal"):
        s = d["summary"].get(plant)
        if s is None:
            continue
        passes = s["rtf_passes"]
        o = s["outcomes"]
        rows.append((plant, x(s["rtf_median_of_passes"]), f"{min(passes):.1f}-{max(passes):.1f}x",
                     x(s["rtf_with_adp_policy"]), f(s["ms_per_sim_s_total"], 1),
                     f(s["latency_ms_mean"], 2), s["overruns"],
                     ", ".join(f"{n} {k}" for k, n in sorted(o.items()))))  # fmt: skip
    head = ("plant", "real-time factor (median pass)", "passes", "with an ADP policy",
            "wall ms per simulated s", "planning latency ms", "overruns", "episodes")  # fmt: skip
    ratio = d["rtf_ratio_barn_to_ideal"]
    floor = d["floor_ms_per_sim_s"]
    hz = f"{d['physics_hz']:g}hz"
    od = d["summary"]["barn"]["odometry"]
    return "\n\n".join([
        table(head, rows),
        f"Barn / ideal pass by pass: median {ratio['median']:.2f} (range "
        f"{min(ratio['passes']):.2f}-{max(ratio['passes']):.2f}); target "
        f"{d['target_rtf']:g}x real time: {'met' if d['target_met'] else 'missed'}. The floor, bare "
        f"`stepSimulation` at {d['physics_hz']:g} Hz: {f(floor[hz], 2)} ms per simulated second. "
        f"Odometry at the end of a barn episode: {f(od['drift_m_median'], 3)} m from the truth "
        f"(median of {od['episodes']}; at most {f(od['drift_m_max'], 3)} m) after "
        f"{f(od['distance_m_median'], 1)} m, heading error {f(od['heading_error_rad_median'], 3)} "
        f"rad. {d['method']} at {d['max_speed']:g} m/s over {len(d['worlds'])} official worlds, "
        f"{d['repeats']} passes, one core, {load_range(d)}. {source(rel)}",
    ])  # fmt: skip


SIM_PARTS = (
    ("physics", "physics (plant, `stepSimulation`, contacts, odometry)"),
    ("laser", "laser (720 beams, noise)"),
    ("grid_build", "scan-grid build (distance field within the plan's reach)"),
    ("plan_core", "the local planner in the C core"),
    ("planner_py", "Python around the planner, local goal"),
    ("mapping", "occupancy-map update"),
    ("astar", "A* replans"),
    ("rest", "the rest (observation, rules, environment step)"),
)


@generator("sim-parts")
def sim_parts(root: Path) -> str:
    rel = "results/bench/sim.json"
    s = load(root, rel)["summary"]
    rows = [
        (label, f(s["barn"]["ms_per_sim_s"][k], 1), f(s["barn"]["us_per_cycle"][k], 0),
         f(s["ideal"]["ms_per_sim_s"][k], 1), f(s["ideal"]["us_per_cycle"][k], 0))
        for k, label in SIM_PARTS
    ]  # fmt: skip
    rows.append(
        (
            "total",
            f(s["barn"]["ms_per_sim_s_total"], 1),
            "",
            f(s["ideal"]["ms_per_sim_s_total"], 1),
            "",
        )
    )
    head = ("part", "barn: ms per simulated s", "µs per cycle", "ideal: ms per simulated s",
            "µs per cycle")  # fmt: skip
    return table(head, rows) + "\n\n" + source(rel)


@generator("sim-runs")
def sim_runs(root: Path) -> str:
    rows = []
    files = (
        "results/bench/sim.json",
        "results/bench/sim_rerun.json",
        "results/bench/sim_40hz.json",
    )
    for rel in files:
        d = load(root, rel)
        hz = d["physics_hz"]
        floor = d["floor_ms_per_sim_s"][f"{hz:g}hz"]
        for plant in ("barn", "ideal", None):
            s = d["summary"].get(plant) if plant else d["summary"]
            if plant is None and "rtf_median_of_passes" not in s:
                continue
            if s is None:
                continue
            o = s["outcomes"]
            rows.append((f"`{rel}`", plant or "ideal (the only plant then)", f"{hz:g} Hz",
                         x(s["rtf_median_of_passes"]),
                         f(floor, 2), ", ".join(f"{n} {k}" for k, n in sorted(o.items())),
                         made(d)))  # fmt: skip
    head = ("file", "plant", "physics", "real-time factor", "floor ms per simulated s",
            "episodes", "made by")  # fmt: skip
    return table(head, rows, "lllrrll")


@generator("planner-cost")
def planner_cost(root: Path) -> str:
    rel = "results/bench/planner_cost.json"
    d = load(root, rel)
    rows = []
    for kind, k in d["kinds"].items():
        same = k["same_plan_repeated"]
        rows.append((d["methods"][kind], f(k["measured_us_median"] / 1e3, 2),
                     f(k["modelled_us_median"] / 1e3, 2),
                     pct(abs(k["modelled_us_median"] / k["measured_us_median"] - 1)),
                     f(k["r2"], 2), pct(k["relative_error_median"]),
                     pct(same["spread_p10_p90_of_median"])))  # fmt: skip
    head = ("planner (method)", "measured ms (median cycle)", "model ms", "model vs measured",
            "R²", "cycle error (median)", "same plan 300 times: p10-p90 spread")  # fmt: skip
    return "\n\n".join([
        table(head, rows),
        f"{d['cycles_per_kind']:,} cycles per planner on training worlds {d['worlds']}, "
        f"random actions, one pinned core, {load_range(d)}. {source(rel)}",
    ])  # fmt: skip


# --- navigation ----------------------------------------------------------------------------


@generator("global-planning")
def global_planning(root: Path) -> str:
    rel = "results/bench/global_planning.json"
    d = load(root, rel)
    rows = [
        ("occupancy-map update, one 720-beam scan", f(d["map_update_ms"], 3), f(d["map_update_max_ms"], 3)),
        ("replan: inflate the map by 0.3 m, A* to the goal", f(d["replan_ms"], 3), f(d["replan_max_ms"], 3)),
        ("local goal (C core)", f(d["local_goal_ms"], 3), f(d["local_goal_max_ms"], 3)),
        ("local goal, its numpy twin", f(d["local_goal_numpy_ms"], 3), ""),
        ("the generator's A* on the 30 x 30 grid", f(d["astar_barn_ms"], 3), ""),
    ]  # fmt: skip
    return "\n\n".join([
        table(("step", "median ms", "max ms"), rows),
        f"{d['poses']} poses along world {d['world']}'s path, map {d['map_shape'][0]} x "
        f"{d['map_shape'][1]} cells, beams to {d['max_range_m']:g} m; the local goal is "
        f"{x(d['local_goal_speedup'], 0)} its numpy twin; {d['replans_without_path']} replans "
        f"found no path. {source(rel)}",
    ])  # fmt: skip


def _post_cell(rows: list[dict[str, Any]]) -> str:
    n = sum(r["episodes"] for r in rows)
    ok = sum(r["success"] * r["episodes"] for r in rows)
    coll = round(sum(r["collision"] * r["episodes"] for r in rows))
    t_o = round(sum(r["timeout"] * r["episodes"] for r in rows))
    return f"{100 * ok / n:.1f} % ({coll} coll., {t_o} t/o)"


@generator("post-fields")
def post_fields(root: Path) -> str:
    a, b = "results/bench/post_fields.json", "results/bench/post_fields_acc.json"
    base, acc = load(root, a)["summary"], load(root, b)["summary"]
    acc = [r for r in acc if r["planner_acc_v"] != 20.0]
    methods = list(dict.fromkeys(r["method"] for r in base))
    accs = sorted({r["planner_acc_v"] for r in acc})
    rows = []
    for m in methods:
        row = [m]
        for plant in ("ideal", "barn"):
            row.append(_post_cell([r for r in base if r["method"] == m and r["plant"] == plant]))
        for v in accs:
            row.append(_post_cell([r for r in acc if r["method"] == m and r["planner_acc_v"] == v]))
        rows.append(row)
    n = sum(r["episodes"] for r in base if r["method"] == methods[0] and r["plant"] == "barn")
    head = ["Method", "ideal robot", "barn robot",
            *(f"barn robot, planners at {v:g} m/s²" for v in accs)]  # fmt: skip
    return "\n\n".join([
        table(head, rows),
        f"Success over the {n} episodes of each method and robot (every field, both speeds); "
        f"coll.: collisions, t/o: timeouts. {source(a, b)}",
    ])  # fmt: skip


# --- training -----------------------------------------------------------------------------


@generator("transport")
def transport(root: Path) -> str:
    rel = "results/bench/transport.json"
    d = load(root, rel)
    rows = []
    for name, r in d["results"].items():
        t, s = r["transitions_per_s"], r["speed_vs_pickle_steps"]
        rows.append((name, f(t["replay"], 0), x(s["replay"], 2), f(t["arrays"], 0),
                     f(t["torchrl"], 0), f(r["bytes_per_transition"], 0),
                     f(r["write_ms_per_episode_median"], 1)))  # fmt: skip
    head = ("format", "transitions/s into a replay array", "vs pickle-steps", "into arrays",
            "into a torchrl ReplayBuffer", "bytes per transition", "write ms per episode")  # fmt: skip
    return "\n\n".join([
        table(head, rows),
        f"{d['episodes_per_format']} synthetic episodes of {d['steps_per_episode']} steps per "
        f"format, {d['obs_dim']} observation values, {d['repeats']} passes, warm page cache; "
        f"pickle-steps is the public code's one-pickle-per-episode scheme. {source(rel)}",
    ])  # fmt: skip


@generator("learner")
def learner(root: Path) -> str:
    rel = "results/bench/learner.json"
    d = load(root, rel)
    u, r = d["updates_per_s"], d["ratio_vs_sb3"]
    labels = {"adp-fast": "adp (the learner)", "adp-torchrl": "adp, torchrl's own TD3 losses",
              "sb3": "stable-baselines3 TD3, same networks"}  # fmt: skip
    rows = [(labels.get(k, k), f(v["median"], 0), x(r[k], 2)) for k, v in u.items()]
    i = d["ingest"]
    return "\n\n".join([
        table(("contender", "updates/s", "vs stable-baselines3"), rows),
        f"Batch {d['batch_size']}, critics {d['critic_hidden']}, actor `{d['actor_extractor']}` "
        f"({d['actor_params']:,} parameters), {d['threads']} torch threads, {d['repeats']} "
        f"interleaved rounds of {d['steps_per_repeat']} updates, {load_range(d)}. Ingest with "
        f"n-step returns and `extend`: {f(i['ingest_transitions_per_s'], 0)} transitions/s; "
        f"one policy inference {f(d['policy_inference_us_median'], 0)} µs. {source(rel)}",
    ])  # fmt: skip


@generator("local")
def local(root: Path) -> str:
    rel = "results/bench/local.json"
    d = load(root, rel)
    m = d["median"]
    rows = [
        ("the untrained policy every actor starts from", f(m["first_checkpoint_s"], 1)),
        ("the first trained policy", f(m["first_trained_checkpoint_s"], 1)),
        ("STOP to a clean exit", f(m["stop_s"], 1)),
    ]
    return "\n\n".join([
        table((f"`adp local --config {d['config']}`", "s (median)"), rows),
        f"Medians of {d['repeats']} runs, one actor, {load_range(d)}. {source(rel)}",
    ])  # fmt: skip


@generator("local-throughput")
def local_throughput(root: Path, rel: str = "results/bench/local_throughput.json") -> str:
    d = load(root, rel)
    rows = []
    for name, m in d["median"].items():
        rows.append((f"`{name}`", f(m["transitions_per_s"], 1), x(d["speedup_vs_poll"].get(name), 2)
                     if "poll" in d["median"] else "", f(m["updates_per_s"], 1),
                     f(m["updates_per_transition"], 2), f(m["s_per_version"], 2),
                     f(m["learner_updates_per_s_alone"], 1), pct(m["learner_busy_fraction"]),
                     pct(m["actor_busy_fraction"]), f(m["last_episode_to_next_version_s"], 2),
                     f(m["publish_to_next_episode_s"], 2)))  # fmt: skip
    head = ("configuration", "transitions/s", "vs polling", "updates/s", "updates per transition",
            "s per version", "learner alone updates/s", "learner busy", "actor busy",
            "last episode → next version s", "publication → next episode s")  # fmt: skip
    return "\n\n".join([
        table(head, rows),
        f"`{d['command']}`, {d['seconds']:g} s per configuration side by side, the steady part "
        f"after the warm-up, {load_range(d)}. {source(rel)}",
    ])  # fmt: skip


def _version_text(d: dict[str, Any]) -> str:
    """The version of an adaptation summary's policy and its compute scale where it is not 1,
    as ", version V, compute scale X"; nothing for a summary written before they were kept."""
    out = "" if d.get("policy_version") is None else f", version {d['policy_version']}"
    cs = d.get("compute_scale")
    return out + ("" if cs in (None, 1, 1.0) else f", compute scale {cs:g}")


def _policy_files(root: Path) -> list[str]:
    folder = root / "results" / "policies"
    found = [*sorted(folder.glob("*.json")), *sorted((folder / "ideal").glob("*.json"))]
    return [p.relative_to(root).as_posix() for p in found if not p.name.endswith("_curves.json")]


def _threads(d: dict[str, Any]) -> str:
    """A policy's learner threads: "1, 2 from 51,298 updates" when a resumed session changed
    them (its config_changes), else the one count."""
    parts: list[str] = []
    for c in d.get("config_changes", []):
        for change in c["changes"]:
            found = re.fullmatch(r"learner\.threads: (\S+) -> (\S+)", change)
            if found:
                if not parts:
                    parts.append(found[1])
                at = c.get("at_updates")
                parts.append(found[2] + ("" if at is None else f" from {at:,} updates"))
    return ", ".join(parts) if parts else str(d.get("learner_threads", ""))


@generator("budgets")
def budgets(root: Path) -> str:
    rows = []
    for rel in _policy_files(root):
        d = load(root, rel)
        rows.append((f"`{d['policy']}`", d["method"], d.get("plant", "ideal"),
                     d.get("action_mode", ""), f(d["updates"], 0), f(d["transitions"], 0),
                     f(d["episodes"], 0), f(d["wall_s"] / 60, 1), d.get("sessions", "–"),
                     d.get("actors", ""), _threads(d)))  # fmt: skip
    head = ("policy", "method", "trained on", "action mode", "updates", "transitions",
            "episodes", "wall min", "sessions", "actors", "learner threads")  # fmt: skip
    return table(head, rows, "llllrrrrrrr") + (
        "\n\nTrained on: the plant of the training runs (barn-v1: the barn robot before its "
        "turning was corrected). Source: `results/policies/**/NAME.json`."
    )


def _heldout_worlds(held: list[dict[str, Any]]) -> str:
    """The worlds and speeds the archived checkpoints ran on, from the curves files."""
    from adp.evaluation.protocol import speed_key
    from adp.worlds.splits import split_ids

    sets = {(tuple(h["worlds"]), tuple(speed_key(v) for v in h["max_speeds"])) for h in held}
    if len(sets) != 1:
        return "on the held-back worlds and speeds each curves file names"
    ((worlds, speeds),) = sets
    where = " of the train split" if set(worlds) <= set(split_ids("train")) else ""
    shown = " and ".join(", ".join(f"{v:.1f}" for v in speeds).rsplit(", ", 1))
    return f"on the same {len(worlds)} worlds{where} ({' '.join(map(str, worlds))}) at {shown} m/s"


@generator("checkpoints")
def checkpoints(root: Path) -> str:
    rows = []
    held = []
    for rel in _policy_files(root):
        cur = rel[: -len(".json")] + "_curves.json"
        if not (root / cur).exists():
            continue
        h = load(root, cur).get("heldout")
        if not h or not h["series"]:
            continue
        pts = h["series"][0]["points"]
        if not pts:
            continue
        held.append(h)
        best = max(pts, key=lambda p: p["score"])
        later = pts[1:] or pts
        failing = sum(p["success_rate"] < 1.0 for p in pts)
        rows.append((f"`{cur}`", len(pts), f"{pts[0]['updates']:,}", f(pts[0]["score"], 3),
                     f"{min(p['score'] for p in later):.3f}-{max(p['score'] for p in later):.3f}",
                     f"{best['score']:.3f} at {best['updates']:,}", f(pts[-1]["score"], 3),
                     f"{failing} of {len(pts)}"))  # fmt: skip
    head = ("curves", "checkpoints", "first at updates", "its score", "later scores",
            "best", "last", "checkpoints that fail a run")  # fmt: skip
    return table(head, rows, "lrrrrrrr") + (
        f"\n\nEvery archived checkpoint, noise-free, {_heldout_worlds(held)} (mean score and "
        "success of its runs). Source: `results/policies/**/NAME_curves.json`."
    )


# --- results --------------------------------------------------------------------------------


@generator("plant-change")
def plant_change(root: Path, rel: str = "results/tables/plant_change_barn.json") -> str:
    """Where each method moved beyond noise from the old plant to the new (its interval on one
    side of zero), from pipeline/plant_change.py's JSON."""
    d = load(root, rel)

    def moved(rows: list[dict[str, Any]], metric: str) -> str:
        parts = []
        for word, side in (("lower", -1), ("higher", 1)):
            at = [f"{r['max_speed']:.1f}" for r in rows
                  if side * r[metric]["ci"][0] > 0 and side * r[metric]["ci"][1] > 0]  # fmt: skip
            if at:
                parts.append(f"{word} at {', '.join(at)} m/s")
        return "; ".join(parts) or "within noise"

    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in d["rows"]:
        groups.setdefault((r["file"], r["row"]), []).append(r)
    order = sorted(groups, key=lambda k: (not k[0].startswith("baselines"), k[0], k[1]))
    rows = []
    names = [k[1] for k in order]
    for key in order:
        g = groups[key]
        runs = g[0]["runs_per_world"]
        # a method in more than one file (a policy trained on the ideal plant beside its
        # namesake): named with its file
        label = key[1] if names.count(key[1]) == 1 else f"{key[1]} (`{key[0]}`)"
        rows.append((label, moved(g, "score"), moved(g, "success_pct"),
                     f"{runs['old'][0]} → {runs['new'][0]}"))  # fmt: skip
    head = (f"method (on {d['new']} against {d['old']})", "score", "success",
            "runs per world")  # fmt: skip
    parts = [table(head, rows, "lllr")]
    again: dict[str, list[dict[str, Any]]] = {}
    for r in d.get("retrained", []):
        again.setdefault(r["row"], []).append(r)
    if again:
        parts.append(table(
            (f"trained again on {d['new']} (against its predecessor, both on {d['new']})",
             "score", "success", "runs per world"),
            [(row, moved(g, "score"), moved(g, "success_pct"),
              f"{g[0]['runs_per_world']['old'][0]} → {g[0]['runs_per_world']['new'][0]}")
             for row, g in again.items()],
            "lllr",
        ))  # fmt: skip
    parts.append(
        "Beyond noise: the 95 % interval of the paired difference on one side of zero "
        f"(the tables of the source). {source(rel)}"
    )
    return "\n\n".join(parts)


@generator("failures")
def failures(root: Path, rel: str, reverse: str | None = None) -> str:
    """Per speed, how many worlds `adp failures` found where row A fails and row B never does
    (and where A fails more often), with the reverse listing's counts beside them if given,
    and the traced runs: when each ended, how close to an obstacle, the schedule it chose last."""
    d = load(root, rel)
    a, b = d["method"], d["baseline"]
    rev = load(root, reverse) if reverse else None

    def counts(doc: dict[str, Any]) -> dict[float, tuple[int, int, list[int]]]:
        out: dict[float, tuple[int, int, list[int]]] = {}
        for w in doc["worlds"]:
            only, more, every = out.get(w["max_speed"], (0, 0, []))
            if w["only_method_fails"]:
                only += 1
                if w["fails_a"] == w["runs_a"]:
                    every = [*every, w["world_id"]]
            else:
                more += 1
            out[w["max_speed"]] = (only, more, every)
        return out

    mine, theirs = counts(d), counts(rev) if rev else {}
    # the speeds A's listing covers (a listing has none for a speed where A never fails more)
    speeds = sorted(set(mine) | {w["max_speed"] for w in d["traces"]})
    head = ["m/s", f"worlds: {a} fails, {b} never", f"{a} fails more often"]
    if rev:
        head += [f"worlds: {b} fails, {a} never", f"{b} fails more often"]
    head.append(f"worlds where {a} fails every run and {b} none")
    rows = []
    for sp in speeds:
        only, more, every = mine.get(sp, (0, 0, []))
        row: list[Any] = [f"{sp:g}", only, more]
        if rev:
            r_only, r_more, _ = theirs.get(sp, (0, 0, []))
            row += [r_only, r_more]
        row.append(", ".join(str(w) for w in sorted(every)) or "none")
        rows.append(row)
    parts = [table(head, rows, "r" * (len(head) - 1) + "l")]
    traced = []
    for t in d["traces"]:
        tj = load(root, t["json"])
        last = tj["last_decisions"][-1] if tj.get("last_decisions") else None
        feas = f"{last['n_feasible']} of {last['n_samples']}" if last else "–"
        T, N, pp, al = t["last_params"][-1]
        traced.append((f"{t['max_speed']:g}", t["world_id"], t["seed"],
                       f(tj["record"]["time_s"], 1), f(tj["record"]["optimal_time_s"], 1),
                       "yes" if t["reproduced"] else "no",
                       f(t["nearest_obstacle_m"], 2), f"{T:.2f}, {N:.0f}, {pp:.2f}, {al:.2f}",
                       feas, f"[drawing](../{t['png']})"))  # fmt: skip
    if traced:
        parts.append(table(
            ("m/s", "world", "seed", "ended at (s)", "optimal time (s)", "replay reproduced",
             "end to obstacle (m)", "last schedule T, N, p, alpha",
             "samples collision-free at the last decision", "trace"),
            traced, "rrrrrlrlll",
        ))  # fmt: skip
    parts.append(source(rel, *([reverse] if reverse else [])))
    return "\n\n".join(parts)


@generator("action-bounds")
def action_bounds(
    root: Path, rel: str = "results/tables/action_bounds_barn.json", names: str = ""
) -> str:
    """Each schedule policy's (or those of the comma-separated `names`) share of decisions at
    the coarse corner of its action box and its median first interval, in the runs it
    finished and those it failed, by speed and at equal clutter (action_bounds.py)."""
    d = load(root, rel)
    wanted = [n for n in names.split(",") if n]
    reps = [r for r in d["policies"] if not wanted or r["name"] in wanted]
    if wanted and len(reps) != len(wanted):
        missing = sorted(set(wanted) - {r["name"] for r in reps})
        raise GenerateError(f"{rel}: no policy {', '.join(missing)}")

    def share(s: dict[str, Any], key: str) -> str:
        return pct(s[key]) if s["decisions"] else "–"

    rows = []
    for rep in reps:
        for speed, o in rep["by_speed"].items():
            ok, bad = o["success"], o["failure"]
            rows.append((rep["name"], speed, f"{ok['runs']} / {bad['runs']}",
                         share(ok, "coarse_corner"), share(bad, "coarse_corner"),
                         share(bad, "coarse_corner_last"),
                         f(ok["dt_first_median"], 3), f(bad["dt_first_median"], 3) if bad["decisions"] else "–",
                         f(rep["ddp_dt_first"], 4)))  # fmt: skip
    head = ("policy", "m/s", "runs finished / failed", "coarse corner, finished",
            "coarse corner, failed", "failed, last 5 s", "dt_1 median (s), finished",
            "dt_1 median (s), failed", "DDP's dt_1 (s)")  # fmt: skip
    bins = [(rep["name"], f"{b['free_lo']:.2f}-{b['free_hi']:.2f}",
             f"{b['success']['decisions']:,} / {b['failure']['decisions']:,}",
             share(b["success"], "coarse_corner"), share(b["failure"], "coarse_corner"))
            for rep in reps for b in rep["by_free_space"]]  # fmt: skip
    return "\n\n".join([
        table(head, rows, "lrrrrrrrr"),
        "At equal clutter, in quartiles of the free space over each policy's decisions:",
        table(("policy", "free space", "decisions finished / failed", "coarse corner, finished",
               "coarse corner, failed"), bins, "llrrr"),  # fmt: skip
        "Coarse corner: the share of decisions with T at the top of its range and N and p at the "
        "bottom of theirs (the fewest, longest integration steps, uniform from the robot on); "
        "last 5 s: the last 20 decisions of each failed run. "
        f"{source(rel)}",
    ])  # fmt: skip


@generator("adaptation")
def adaptation(root: Path, rel: str) -> str:
    d = load(root, rel)
    speeds = list(d["by_speed"])
    head = ["quantity", *(f"rho at {s} m/s [95 % CI]" for s in speeds)]
    rows = []
    for q in d["quantities"]:
        cells = []
        for s in speeds:
            c = d["by_speed"][s]["spearman_with_free"][q]
            ci = c.get("ci95") or [None, None]
            cells.append("–" if c["rho"] is None else
                         f"{c['rho']:+.2f} [{ci[0]:+.2f}, {ci[1]:+.2f}]")  # fmt: skip
        rows.append((q, *cells))
    n = d["by_speed"][speeds[0]]
    parts = [
        f"{d['method']} (`{d['policy']}`{_version_text(d)}), {d['plant']} plant, {d['worlds']}, "
        f"{d['runs_per_world']} run per world and speed, {n['decisions']:,} decisions at "
        f"{speeds[0]} m/s. Spearman's rho of each quantity with the free space in the scan, "
        "with a bootstrap interval over worlds:",
        table(head, rows),
    ]
    for s in speeds:
        b = d["by_speed"][s]["bins"]
        rows = [(f"{x_['free_lo']:.2f}-{x_['free_hi']:.2f}", f(x_["decisions"], 0),
                 *(f"{x_[q][1]:.3g}" for q in d["quantities"])) for x_ in b]  # fmt: skip
        parts.append(
            f"<details><summary>Medians per free-space bin at {s} m/s</summary>\n\n"
            + table(("free space", "decisions", *d["quantities"]), rows)
            + "\n\n</details>"
        )
    parts.append("`adp adaptation`'s reading:\n\n" + "\n".join(f"- {v}" for v in d["verdict"]))
    parts.append(source(rel))
    return "\n\n".join(parts)


# --- evaluation and dashboard ---------------------------------------------------------------


@generator("replay")
def replay(root: Path) -> str:
    rows = []
    for rel in ("results/bench/replay.json", "results/bench/replay_barn.json"):
        d = load(root, rel)
        rows.append(
            (f"`{d['results']}`", d["sample"], d["identical"], len(d["differ"]), f"`{rel}`")
        )
    head = ("recorded runs", "replayed", "identical", "different", "result")
    return table(head, rows, "lrrrl")


@generator("pool-shutdown")
def pool_shutdown(root: Path) -> str:
    rel = "results/bench/pool_shutdown.json"
    d = load(root, rel)
    rows = [(f"`{k}`", v["trials"], v["hung"], v["cycles_done"]) for k, v in d["summary"].items()]
    return "\n\n".join([
        table(("pool", "trials", "hung", "pools closed"), rows),
        f"{d['cycles_per_trial']} pools opened and closed per trial, {d['timeout_s']:g} s per "
        f"trial. {source(rel)}",
    ])  # fmt: skip


@generator("dashboard")
def dashboard(root: Path) -> str:
    rel = "results/bench/dashboard.json"
    d = load(root, rel)
    r, run = d["results"], d["run"]
    rows = [
        ("reading the whole run once at start", f(r["cold_read_s"], 2)),
        ("a page load on a server started without that read", f(r["cold_page_load_s"], 2)),
        ("the first page load after a normal start", f(r["first_page_load_s"], 2)),
        ("a page load while the run goes on", f(r["steady_page_load_s"], 2)),
        ("headless Chromium, page open to every panel drawn", f(r["browser_load_s"], 2)),
    ]
    return "\n\n".join([
        table(("", "s (median)"), rows),
        f"A synthetic run of {run['checkpoints']:,} checkpoints, {run['episode_lines']:,} "
        f"episodes and {run['actors']} actors ({f(run['metrics_log_mb'], 1)} MB of metrics), "
        f"{d['repeats']} repeats, {load_range(d)}. {source(rel)}",
    ])  # fmt: skip


# --- the index of every benchmark result ----------------------------------------------------


@generator("bench-index")
def bench_index(root: Path) -> str:
    rows = []
    for p in sorted((root / "results" / "bench").glob("*.json")):
        rel = p.relative_to(root).as_posix()
        d = json.loads(p.read_text())
        name = d.get("benchmark") or p.stem
        rows.append((f"`{rel}`", name, made(d)))
    return table(("result", "benchmark", "made by"), rows, "lll")


# --- the README -----------------------------------------------------------------------------


def _minutes(root: Path, rel: str) -> str:
    d = load(root, rel)
    return f"{d['wall_s'] / 60:.0f} min of training ({d['updates']:,} updates)"


BUDGET_NOTES = (
    re.compile(r"(?:pipeline|train)\.sh \S+ (\d+(?:\.\d+)?[smhd])\b"),
    re.compile(r"compute_scale\.sh train \S+ (\d+(?:\.\d+)?[smhd])\b"),
    re.compile(r"(\d+)-minute budget"),
)
"""How the notes of pipeline/pipeline.sh, train.sh and compute_scale.sh (and older ones) name
a policy's wall budget."""
VARIANT = re.compile(
    r"^(?P<base>.+?)(?:-cs(?P<scale>[0-9]+(?:\.[0-9]+)?))?(?:-s(?P<seed>[1-9][0-9]*))?$"
)
"""A run name of pipeline/adp_methods.sh: NAME, NAME-csX (trained at compute scale X), NAME-sK
(training seed K), NAME-csX-sK."""


def _budget(d: dict[str, Any]) -> str:
    """The wall budget a policy was trained with, as its budget file's note gives it; a run
    stopped by hand before its budget, or one whose first budget was shorter than the time it
    trained over its sessions, is reproduced by the time it ran."""
    from adp.config.units import parse_duration

    note = d.get("wall_note", "")
    ran = f"{math.ceil(d['wall_s'] / 60)}m"
    if "STOP file" in note:
        return ran
    for pattern in BUDGET_NOTES:
        m = pattern.search(note)
        if m is not None:
            budget = m.group(1) if m.group(1)[-1] in "smhd" else f"{m.group(1)}m"
            return budget if parse_duration(budget) >= d["wall_s"] else ran
    raise GenerateError(f"{d['policy']}: its budget file's note names no budget")


def _variant(name: str) -> tuple[str, str | None, str | None]:
    """(base name, compute scale, seed) of a run name (VARIANT); None where it has none."""
    v = VARIANT.match(name)
    assert v is not None  # the pattern matches every non-empty name
    return v.group("base"), v.group("scale"), v.group("seed")


def _reproduce_row(name: str, d: dict[str, Any]) -> tuple[str, str, str]:
    """(what, command, output) of a published barn policy, by its run name's variant."""
    base, scale, seed = _variant(name)
    policy = f"`results/policies/{name}.*`"
    if scale is not None and seed is not None:  # compute_scale.sh trains no other seed
        return (
            f"{d['method']} trained at compute scale {scale}, training seed {seed}: its policy",
            f"`bash pipeline/train.sh {name} {_budget(d)}` (then the publish_policy.py line it "
            "prints)",
            policy,
        )
    if scale is not None:  # trained at a compute scale: compute_scale.sh trains and evaluates
        return (
            f"{d['method']} trained at compute scale {scale}: its policy, its runs at that "
            "scale and its adaptation",
            f"`bash pipeline/compute_scale.sh train {scale} {_budget(d)}`, then "
            f"`bash pipeline/compute_scale.sh trained {scale}`",
            f"{policy}, `results/eval/compute_scale.jsonl.gz`, "
            f"`results/adaptation/{name}_barn.*`, `results/tables/compute_scale.*`",
        )
    if seed is not None:  # another training seed: no adaptation; the seeds report
        return (
            f"{d['method']}, training seed {seed}: its policy, runs and comparison",
            f"`bash pipeline/pipeline.sh {name} {_budget(d)} 4`",
            f"{policy}, `results/eval/{name}*`, `results/tables/seeds_{base}.*`",
        )
    return (
        f"{d['method']}: its policy, table rows, comparison and adaptation",
        f"`bash pipeline/pipeline.sh {name} {_budget(d)} 4`",
        f"{policy}, `results/eval/{name}*`, `results/adaptation/{name}_barn.*`",
    )


def _reproduce_order(rel: str, d: dict[str, Any]) -> tuple[Any, ...]:
    """A method's policy first, then its variants by compute scale and seed."""
    from adp.evaluation.method_names import method_sort_key

    _, scale, seed = _variant(Path(rel).stem)
    return (method_sort_key(d["method"]), float(scale or 0), int(seed or 0))


@generator("reproduce")
def reproduce(root: Path) -> str:
    """The README's "Reproduce the paper" table: each result, its command, its files, and how
    long it took where a committed file says so."""
    from adp.sim.plant import is_barn_robot

    timing = root / "results" / "bench" / "docs_build.json"
    rebuild = "not recorded"
    if timing.exists():
        rebuild = f"{load(root, 'results/bench/docs_build.json')['total_s']:.0f} s"
    rows = [
        ("Baselines (the fixed-schedule rows of Tables I and II)",
         "`bash pipeline/baselines.sh 4 2 barn`",
         "`results/eval/baselines_barn.jsonl.gz`, `results/tables/baselines_barn.*`",
         "not recorded"),
    ]  # fmt: skip
    barn = [(rel, load(root, rel)) for rel in _policy_files(root)]
    barn = [(rel, d) for rel, d in barn if is_barn_robot(d.get("plant", "ideal"))]
    for rel, d in sorted(barn, key=lambda rd: _reproduce_order(*rd)):
        what, command, output = _reproduce_row(Path(rel).stem, d)
        if d["plant"] != "barn":  # the command trains on barn now, not on the policy's robot
            what += f" (trained on {d['plant']}; the command trains on barn)"
        rows.append((what, command, output,
                     _minutes(root, rel) + "; evaluation not recorded"))  # fmt: skip
    rows += [
        ("Tables I-III beside the paper's, paired comparisons", "`bash pipeline/tables.sh`",
         "`results/tables/table{1,2,3}_barn.*`, `results/tables/*_vs_paper.*`, "
         "`results/tables/paired_barn.*`", "part of the rebuild below"),
        ("Every generated table and figure of the README and docs/", "`python scripts/docs.py`",
         "`results/tables/`, `results/eval/*_vs_*`, figures, README and docs/ blocks", rebuild),
    ]  # fmt: skip
    return table(("result", "command", "output", "time"), rows, "llll")


@generator("quickstart-time")
def quickstart_time(root: Path) -> str:
    rel = "results/bench/quickstart.json"
    d = load(root, rel)
    p = d["phases_s"]
    return (
        f"On a {d['provenance']['machine']['cores']}-core, "
        f"{d['provenance']['machine']['memory_gb']:.0f} GB machine with the packages installed, "
        f"`main` took {p['total'] / 60:.1f} min: {p['training'] / 60:.1f} min of training "
        f"(its budget) and {p['evaluation'] / 60:.1f} min of evaluation ({source(rel)[8:-1]})."
    )


def names() -> list[str]:
    return sorted(GENERATORS)


ARG = re.compile(r"^[A-Za-z0-9_./{},*-]+$")
