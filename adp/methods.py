"""The paper's navigation methods by name: which planner, where its schedule comes from, and
whether the standalone navigation system's modes run around it.

Every method runs through ``ADPNav-v0``: a fixed-schedule method is the environment driven by
a constant action (the uniform baseline is the ``fixed`` mode's initial action, 20 steps of
0.1 s; DDP is the ``decremental`` mode's initial action, T = 2, N = 20, p = 1.7, alpha = 0),
an ADP method by a policy checkpoint.  So ADP with a policy that outputs the DDP schedule is
the very same computation as DDP, and reproduces its runs bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from adp.evaluation.method_names import ABLATION_MODEL_NAMES, ABLATION_TRAIN_NAMES, METHOD_NAMES
from adp.planning.planners import make_planner
from adp.planning.settings import GridSettings, RobotLimits
from adp.sim.navigation import Controller, PlannerController

ScheduleSource = Literal["uniform", "ddp", "policy"]


@dataclass(frozen=True)
class Method:
    """One navigation method of the paper."""

    name: str
    planner: str
    """Planner kind: dwa, mppi, log_mppi or ddp (the DDP sampler)."""
    schedule: ScheduleSource
    system: bool
    """The standalone DDP/ADP navigation system (modes and recovery) around the planner."""
    action_mode: str
    """The environment action mode that expresses the schedule."""

    @property
    def needs_policy(self) -> bool:
        return self.schedule == "policy"


def _build() -> dict[str, Method]:
    out: dict[str, Method] = {}
    for base, kind in (("DWA", "dwa"), ("MPPI", "mppi"), ("Log-MPPI", "log_mppi")):
        out[base] = Method(base, kind, "uniform", False, "fixed")
        out[f"{base}-DDP"] = Method(f"{base}-DDP", kind, "ddp", False, "decremental")
        out[f"{base}-ADP"] = Method(f"{base}-ADP", kind, "policy", False, "decremental")
    out["DDP"] = Method("DDP", "ddp", "ddp", True, "decremental")
    out["ADP"] = Method("ADP", "ddp", "policy", True, "decremental")
    for name, mode in zip(
        ABLATION_MODEL_NAMES, ("unconstrained", "decremental", "incremental"), strict=True
    ):
        out[name] = Method(name, "ddp", "policy", True, mode)
    for name in ABLATION_TRAIN_NAMES:  # ADP trained on that many worlds (Table III, bottom)
        out[name] = Method(name, "ddp", "policy", True, "decremental")
    assert set(METHOD_NAMES) <= set(out), "every table method has a definition"
    return out


METHODS: dict[str, Method] = _build()


def get_method(name: str) -> Method:
    """The method called `name` (the paper's spelling); ValueError listing the known names."""
    try:
        return METHODS[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; known methods: {', '.join(METHODS)}") from None


def ddp_counterpart(name: str) -> str:
    """The hand-made-schedule method an ADP method is measured against: the one with the DDP
    schedule on the same planner, with or without the standalone system as it has (MPPI-ADP:
    MPPI-DDP; ADP and its ablation variants: DDP).  ValueError for a method without a policy."""
    m = get_method(name)
    if not m.needs_policy:
        raise ValueError(f"{name} has no learned schedule, so no DDP counterpart")
    found = [
        c.name
        for c in METHODS.values()
        if c.schedule == "ddp" and (c.planner, c.system) == (m.planner, m.system)
    ]
    if len(found) != 1:
        raise ValueError(
            f"{name}: {len(found)} methods with the DDP schedule on planner {m.planner} and "
            f"system {m.system} ({', '.join(found) or 'none'}); a DDP counterpart must be one"
        )
    return found[0]


def make_controller(
    planner: str,
    *,
    system: bool,
    seed: int = 0,
    limits: RobotLimits | None = None,
    laser_x: float | None = None,
) -> Controller:
    """The local controller: the plain planner, or the standalone system's mode machine;
    ``limits`` is the planner's robot model (default: the Jackal controller's limits),
    ``laser_x`` where the laser sits ahead of the base (default: GridSettings' sensor_x)."""
    grid = GridSettings() if laser_x is None else GridSettings(sensor_x=float(laser_x))
    p = make_planner(planner, seed=seed, limits=limits, grid=grid)
    if system:
        from adp.sim.ddp_system import DDPSystem

        return DDPSystem(p)
    return PlannerController(p)
