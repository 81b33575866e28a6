"""Planning: the Python face of the C planner core (adp._core).

- ``schedules``: the dynamics schedules (dt sequences) of DDP and ADP.
- ``scan``: laser scans and the scan grid (endpoints + distance field) built once per scan.
- ``settings``: the settings dataclasses, defaults from REFERENCE.
- ``planners``: DWA, MPPI, Log-MPPI and the DDP sampler; ``make_planner``.
- ``reference``: the slow numpy twin used as the test oracle.
- ``synthetic``: analytic scans of circular obstacles (demo, tests).
"""

from adp.planning.planners import (
    CRITICS,
    Counters,
    DDPPlanner,
    DWAPlanner,
    LogMPPIPlanner,
    MPPIPlanner,
    Planner,
    PlanResult,
    make_planner,
)
from adp.planning.scan import Scan, ScanGrid
from adp.planning.settings import (
    CollisionSettings,
    CostSettings,
    CostWeights,
    DDPSettings,
    DWASettings,
    Footprint,
    GridSettings,
    LogMPPISettings,
    MPPISettings,
    PlannerConfig,
    RobotLimits,
)

__all__ = [
    "CRITICS",
    "CollisionSettings",
    "CostSettings",
    "CostWeights",
    "Counters",
    "DDPPlanner",
    "DDPSettings",
    "DWAPlanner",
    "DWASettings",
    "Footprint",
    "GridSettings",
    "LogMPPIPlanner",
    "LogMPPISettings",
    "MPPIPlanner",
    "MPPISettings",
    "PlanResult",
    "Planner",
    "PlannerConfig",
    "RobotLimits",
    "Scan",
    "ScanGrid",
    "make_planner",
]
