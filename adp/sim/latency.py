"""How long the local planner computes: the barn plant's planning latency.

Gazebo runs in real time, so on the BARN robot a planner's computation time passes between
the scan it planned on and the command it sends.  Here simulated time does not wait for the
planner; instead a cycle's command reaches the controller ``latency`` seconds after the cycle
began (adp.sim.navigation.Episode), where the latency is one of:

``model`` (the default, reproducible)
    a linear model of the work the C core counted in that cycle (adp.planning.planners.Work:
    plans, samples, rollout steps, collision checks, scan-grid builds), with per-planner
    constants that ``benchmarks/planner_cost.py`` fits to the core's own timers on one machine
    and writes to ``adp/data/compute_model.json`` (the machine is named there);
``measured``
    the wall time the core took, on whatever machine runs the episode: for studies of this
    machine, not reproducible from one run to the next.

Either way times ``compute_scale``: 1 is the measured machine; a slower on-board computer is
a larger factor (the paper's planners ran in C++ on a Ryzen 9 5900X).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from functools import lru_cache
from pathlib import Path

from adp.planning.planners import Work

MODEL_PATH = Path(__file__).resolve().parents[1] / "data" / "compute_model.json"
MODES = ("model", "measured")


@dataclass(frozen=True)
class ComputeModel:
    """Microseconds per unit of each counter (and per plan)."""

    plan_us: float
    sample_us: float
    rollout_step_us: float
    collision_check_us: float
    grid_build_us: float

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"ComputeModel.{f.name} must be a finite number >= 0, got {v!r}")

    def us(self, w: Work) -> float:
        """Modelled compute time of `w` (microseconds)."""
        return (
            self.plan_us * w.plans
            + self.sample_us * w.samples
            + self.rollout_step_us * w.rollout_steps
            + self.collision_check_us * w.collision_checks
            + self.grid_build_us * w.grid_builds
        )


@lru_cache(maxsize=4)
def load_models(path: Path = MODEL_PATH) -> dict[str, ComputeModel]:
    """The per-planner models of a compute_model.json (ValueError naming the file if bad)."""
    try:
        data = json.loads(Path(path).read_text())
        return {kind: ComputeModel(**m) for kind, m in data["models"].items()}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a compute model ({exc})") from exc


class Latency:
    """The latency of one planner's cycles; see the module docstring."""

    def __init__(self, kind: str, mode: str = "model", scale: float = 1.0) -> None:
        if mode not in MODES:
            raise ValueError(f"compute_time = {mode!r} is not a mode; valid: {', '.join(MODES)}")
        if not (math.isfinite(scale) and scale > 0.0):
            raise ValueError(f"compute_scale must be a finite number > 0, got {scale!r}")
        self.kind, self.mode, self.scale = kind, mode, float(scale)
        self.model: ComputeModel | None = None
        if mode == "model":
            models = load_models()
            if kind not in models:
                raise ValueError(f"{MODEL_PATH}: no compute model for planner {kind!r}")
            self.model = models[kind]

    def seconds(self, work: Work) -> float:
        """Latency (s) of a cycle that did `work`."""
        if self.model is not None:
            return self.scale * self.model.us(work) * 1e-6
        return self.scale * work.core_ns * 1e-9
