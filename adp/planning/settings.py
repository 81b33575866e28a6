"""Settings of the planner core as dataclasses, with the defaults of REFERENCE ("Clearpath
Jackal", "Planners").

Each dataclass is one section of the flat ``"section.field"`` dict that the C binding reads;
the binding is the one place that validates values (it raises ValueError naming the setting),
and ``tests/test_planning_planners.py`` checks that these defaults equal the binding's.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class RobotLimits:
    """Velocity and acceleration limits of the differential-drive model (Jackal defaults)."""

    v_max: float = 2.0
    """Maximum linear velocity (m/s); a plan may lower it with max_speed."""
    v_min: float = 0.0
    """Minimum linear velocity (m/s); negative allows reversing."""
    w_max: float = 4.0
    """Maximum |angular velocity| (rad/s)."""
    acc_v: float = 20.0
    """Linear acceleration limit (m/s^2)."""
    acc_w: float = 25.0
    """Angular acceleration limit (rad/s^2)."""


@dataclass(frozen=True)
class Footprint:
    """The robot's footprint: an oriented box centred on the base."""

    length: float = 0.508
    """Extent along the robot's x axis (m)."""
    width: float = 0.430
    """Extent along the robot's y axis (m)."""
    inflation: float = 0.0
    """Safety margin added on every side (m)."""


@dataclass(frozen=True)
class CollisionSettings:
    """Collision-checking density along a trajectory (the second fidelity knob)."""

    checks_per_step: int = 1
    """Footprint checks per integration step (1 = at the knots only)."""
    max_check_spacing: float = 0.0
    """If > 0, also check at least every this many metres of footprint travel (m)."""


@dataclass(frozen=True)
class CostWeights:
    """Weights of the min-max normalised critics.  The defaults were chosen by a small
    closed-loop sweep over random circle scenes (adp demo --drive); REFERENCE gives the critics
    but not their weights."""

    goal: float = 1.0
    """Distance from the trajectory's end to the goal."""
    heading: float = 0.1
    """Angle between the final heading and the bearing to the goal."""
    obstacle: float = 0.5
    """How far the trajectory's minimum clearance falls below costs.clearance_cap."""
    angular: float = 0.02
    """Time-weighted mean |w|."""
    smooth: float = 0.05
    """Sum of squared command changes, starting from the previous command."""
    free: float = 0.05
    """Mean lack of free space (free_cap minus clearance) along the trajectory."""
    costmap: float = 0.0
    """Mean inflated-costmap value along the trajectory (Log-MPPI's critic)."""


@dataclass(frozen=True)
class CostSettings:
    """Parameters of the critics."""

    clearance_cap: float = 0.6
    """Clearance (m, base centre to nearest scan point) above which the obstacle critic is 0.
    Measured from the centre, so the footprint (half-width 0.215 m, half-diagonal 0.333 m)
    is 0.27-0.39 m from the obstacle at the cap; a cap of 0.3 m only woke the critic once a
    corner was within a few centimetres of contact."""
    free_cap: float = 2.0
    """Clearance (m) counted as fully free space."""
    inflation_radius: float = 0.75
    """Costmap: distance (m) beyond which the inflated cost is 0."""
    cost_scaling: float = 5.0
    """Costmap: exponential decay rate (1/m) of the cost beyond the inscribed radius."""


@dataclass(frozen=True)
class GridSettings:
    """The local scan grid (robot frame) and where the laser sits on the robot."""

    resolution: float = 0.05
    """Cell size (m)."""
    half_extent: float = 5.0
    """The grid covers [-half_extent, half_extent]^2 m around the base (>= horizon reach)."""
    sensor_x: float = -0.065
    """Laser position on the robot, x (m): the ideal plant's default; the barn plant's laser
    is 0.055 m ahead of the base centre (adp.sim.jackal.laser_offset_x)."""
    sensor_y: float = 0.0
    """Laser position on the robot, y (m)."""
    sensor_yaw: float = 0.0
    """Laser yaw on the robot (rad)."""


@dataclass(frozen=True)
class DWASettings:
    """DWA: a grid of constant commands over the dynamic window."""

    nv: int = 20
    """Linear velocities in the grid."""
    nw: int = 20
    """Angular velocities in the grid."""
    window_dt: float = 0.05
    """The window holds the velocities reachable within this time (s; one 20 Hz period)."""


@dataclass(frozen=True)
class MPPISettings:
    """MPPI: Gaussian perturbations of a warm-started control sequence."""

    samples: int = 550
    """Sampled control sequences per plan."""
    sigma_v: float = 0.152
    """Noise std of v (m/s)."""
    sigma_w: float = 0.166
    """Noise std of w (rad/s)."""
    temperature: float = 0.1
    """Softmax temperature lambda over the normalised costs.  The public value 0.572 is for
    raw costs; over min-max normalised ones (a spread of about 1.7) it weights the samples
    almost uniformly, so the nominal sequence barely moves: the robot crept at 0.2-0.6 m/s
    with a 1.5 m/s limit and drifted into obstacles (train worlds, measured)."""
    collision_cost: float = 1e7
    """Added to the cost of a colliding sample."""
    iterations: int = 1
    """Optimisation passes per plan."""
    sg_window: int = 0
    """Savitzky-Golay window over the sequence (odd; 0 = no smoothing)."""
    sg_order: int = 3
    """Savitzky-Golay polynomial order."""
    control_period: float = 0.05
    """How long the robot holds a command (s, 20 Hz): sequences hold their first command over
    the steps starting within it, and the warm start shifts by it."""
    normalise: int = 1
    """1: min-max normalised critics (as the DDP sampler); 0: raw weighted critic values."""


@dataclass(frozen=True)
class LogMPPISettings:
    """Log-MPPI: normal times log-normal perturbations, scored on the inflated costmap.

    The public implementation draws 2496 samples over 300 steps; here the schedule sets the
    steps and samples default to 550 like the other planners (2 shared cores)."""

    samples: int = 550
    """Sampled control sequences per plan."""
    sigma_v: float = 0.045
    """Noise std of v (m/s)."""
    sigma_w: float = 0.047
    """Noise std of w (rad/s)."""
    temperature: float = 0.169
    """Softmax temperature lambda."""
    collision_cost: float = 1e7
    """Added to the cost of a colliding sample."""
    iterations: int = 1
    """Optimisation passes per plan."""
    sg_window: int = 5
    """Savitzky-Golay window (public: 51 of 300 steps; scaled to ~20 steps)."""
    sg_order: int = 3
    """Savitzky-Golay polynomial order."""
    ln_mean: float = 1.023
    """Mean of the log-normal factor."""
    ln_std: float = 0.222
    """Std of the log-normal factor."""
    control_period: float = 0.05
    """How long the robot holds a command (s, 20 Hz): sequences hold their first command over
    the steps starting within it, and the warm start shifts by it."""
    normalise: int = 1
    """1: min-max normalised critics (as the DDP sampler); 0: raw weighted critic values."""


@dataclass(frozen=True)
class DDPSettings:
    """The DDP sampler: seeded (v, w) pairs with per-step noise, top-k averaged command."""

    samples: int = 550
    """Regular samples per plan (extra caller samples come on top)."""
    sigma_v: float = 0.05
    """Per-step noise std of v (m/s)."""
    sigma_w: float = 0.05
    """Per-step noise std of w (rad/s)."""
    seed_every: int = 20
    """Every seed_every-th sample starts from the previous command."""
    top_k: int = 10
    """The command averages this many lowest-cost collision-free samples."""
    avg_lambda: float = 1.0
    """Temperature of the averaging weights exp(-(J_k - J_min)/lambda) ((K-k)/K)^2."""
    max_extra: int = 256
    """Capacity for extra caller samples per plan."""
    window_dt: float = 0.05
    """The (v, w) pairs are drawn over the velocities reachable within this time (s)."""
    control_period: float = 0.05
    """How long the robot holds a command (s, 20 Hz): sequences hold their first command over
    the steps starting within it."""


PlannerSettings = DWASettings | MPPISettings | LogMPPISettings | DDPSettings

KINDS: dict[str, type[Any]] = {
    "dwa": DWASettings,
    "mppi": MPPISettings,
    "log_mppi": LogMPPISettings,
    "ddp": DDPSettings,
}


def default_weights(kind: str) -> CostWeights:
    """Log-MPPI scores on the costmap instead of the clearance critic; the others do not."""
    if kind == "log_mppi":
        return CostWeights(obstacle=0.0, costmap=0.5)
    return CostWeights()


@dataclass(frozen=True)
class PlannerConfig:
    """Everything a planner of one kind is built from."""

    kind: str
    limits: RobotLimits = field(default_factory=RobotLimits)
    footprint: Footprint = field(default_factory=Footprint)
    collision: CollisionSettings = field(default_factory=CollisionSettings)
    weights: CostWeights | None = None
    """None: default_weights(kind)."""
    costs: CostSettings = field(default_factory=CostSettings)
    planner: PlannerSettings | None = None
    """None: the kind's settings class with its defaults."""
    grid: GridSettings = field(default_factory=GridSettings)

    def resolved_weights(self) -> CostWeights:
        return self.weights if self.weights is not None else default_weights(self.kind)

    def resolved_planner(self) -> PlannerSettings:
        if self.kind not in KINDS:
            raise ValueError(f"planner kind must be one of {sorted(KINDS)}, got {self.kind!r}")
        p = self.planner if self.planner is not None else KINDS[self.kind]()
        if not isinstance(p, KINDS[self.kind]):
            raise TypeError(
                f"planner settings for kind {self.kind!r} must be {KINDS[self.kind].__name__}, "
                f"got {type(p).__name__}"
            )
        return p

    def core_dict(self) -> dict[str, float | int]:
        """The flat dict the C binding reads (grid settings go to the ScanGrid instead)."""
        sections: dict[str, Any] = {
            "limits": self.limits,
            "footprint": self.footprint,
            "collision": self.collision,
            "weights": self.resolved_weights(),
            "costs": self.costs,
            "planner": self.resolved_planner(),
        }
        return {
            f"{name}.{f.name}": getattr(obj, f.name)
            for name, obj in sections.items()
            for f in dataclasses.fields(obj)
        }


def grid_dict(grid: GridSettings) -> dict[str, float]:
    """The flat dict of a GridSettings for adp._core.ScanGrid."""
    return {f"grid.{f.name}": getattr(grid, f.name) for f in dataclasses.fields(grid)}
