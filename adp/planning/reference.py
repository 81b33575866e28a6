"""A slow numpy twin of the C planner core, written from the same specification, used as the
test oracle (parity tests) and as the numpy baseline of the benchmark.

It covers the schedules, the rollout, the scan grid (distance field by brute force) and the
exact footprint check, the critics and their normalisation, DWA selection, and the DDP
sampler, MPPI and Log-MPPI given their noise (drawn by the caller, or read back from the C
planner with ``Planner.last_noise()``), and the navigation stack's line-of-sight local goal.
The specification is in adp/csrc/rollout.h, scangrid.h, costs.h, planners.h and
localgoal.h; nothing here calls the C core's planners (the local goal's candidates come from
``lookahead_point``, tested on its own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from adp.planning.scan import Scan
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
    RobotLimits,
)

FAR = 1.0e6
"""Distance reported where there is no endpoint (and outside the grid)."""
N_CRITICS = 7


# ----------------------------------------------------------------------------- schedules


def schedule_uniform(T: float, N: int) -> np.ndarray:
    return np.full(N, T / N)


def schedule_adp_decremental(T: float, N: int, p: float, alpha: float) -> np.ndarray:
    s = np.arange(N + 1) / N
    knots = alpha * s * T + (1.0 - alpha) * s**p * T
    knots[-1] = T
    return np.diff(knots)


def schedule_ddp(T: float, N: int, p: float) -> np.ndarray:
    return schedule_adp_decremental(T, N, p, 0.0)


def schedule_adp_incremental(T: float, N: int, p: float, alpha: float) -> np.ndarray:
    return schedule_adp_decremental(T, N, p, alpha)[::-1].copy()


# ----------------------------------------------------------------------------- rollout


def rollout(
    controls: np.ndarray, dt: np.ndarray, v0: float, w0: float, limits: RobotLimits, v_max: float
) -> np.ndarray:
    """(K, N, 2) commands -> (K, N+1, 5) knots (x, y, yaw, v, w); semi-implicit Euler."""
    controls = np.asarray(controls, dtype=np.float64)
    K, N, _ = controls.shape
    out = np.zeros((K, N + 1, 5))
    out[:, 0, 3] = v0
    out[:, 0, 4] = w0
    for i in range(N):
        prev = out[:, i]
        h = dt[i]
        target_v = np.clip(controls[:, i, 0], limits.v_min, v_max)
        target_w = np.clip(controls[:, i, 1], -limits.w_max, limits.w_max)
        v = np.clip(target_v, prev[:, 3] - limits.acc_v * h, prev[:, 3] + limits.acc_v * h)
        w = np.clip(target_w, prev[:, 4] - limits.acc_w * h, prev[:, 4] + limits.acc_w * h)
        out[:, i + 1, 0] = prev[:, 0] + v * np.cos(prev[:, 2]) * h
        out[:, i + 1, 1] = prev[:, 1] + v * np.sin(prev[:, 2]) * h
        out[:, i + 1, 2] = prev[:, 2] + w * h
        out[:, i + 1, 3] = v
        out[:, i + 1, 4] = w
    return out


# ----------------------------------------------------------------------------- scan grid


@dataclass
class RefGrid:
    """Endpoints inside the grid and the brute-force distance field."""

    settings: GridSettings
    n: int
    origin: float
    points: np.ndarray
    """(m, 2) endpoints inside the grid, in scan order"""
    dist: np.ndarray
    """(n, n) [iy, ix]"""

    def cell_index(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        inv = 1.0 / self.settings.resolution
        fx = (np.asarray(x) - self.origin) * inv
        fy = (np.asarray(y) - self.origin) * inv
        inside = (fx >= 0) & (fy >= 0) & (fx < self.n) & (fy < self.n)
        ix = np.where(inside, np.floor(np.where(inside, fx, 0)), 0).astype(np.int64)
        iy = np.where(inside, np.floor(np.where(inside, fy, 0)), 0).astype(np.int64)
        return ix, iy, inside

    def lookup(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        ix, iy, inside = self.cell_index(x, y)
        return np.where(inside, self.dist[iy, ix], FAR)


def scan_points(scan: Scan, settings: GridSettings) -> np.ndarray:
    """Endpoints (m, 2) in the robot frame of the beams within the range limits."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    a = scan.angle_min + np.arange(len(r)) * scan.angle_increment + settings.sensor_yaw
    keep = (r >= scan.range_min) & (r <= scan.range_max)
    x = settings.sensor_x + r * np.cos(a)
    y = settings.sensor_y + r * np.sin(a)
    return np.stack([x[keep], y[keep]], axis=1)


def build_grid(scan: Scan, settings: GridSettings | None = None) -> RefGrid:
    settings = settings or GridSettings()
    n = max(1, math.ceil(2.0 * settings.half_extent / settings.resolution - 1e-9))
    origin = -0.5 * n * settings.resolution
    pts = scan_points(scan, settings)
    g = RefGrid(settings, n, origin, np.zeros((0, 2)), np.full((n, n), FAR))
    ix, iy, inside = g.cell_index(pts[:, 0], pts[:, 1])
    g.points = pts[inside]
    if not inside.any():
        return g
    occ = np.unique(np.stack([iy[inside], ix[inside]], axis=1), axis=0)
    cols = np.arange(n)
    dx2 = (cols[:, None] - occ[None, :, 1]) ** 2  # (n, m)
    for row in range(n):
        d2 = dx2 + (row - occ[None, :, 0]) ** 2
        g.dist[row] = np.sqrt(d2.min(axis=1).astype(np.float64)) * settings.resolution
    return g


def box_collides(points: np.ndarray, poses: np.ndarray, hx: float, hy: float) -> np.ndarray:
    """Brute force: does the box at each (P, 3) pose contain any of the points? -> bool (P,)."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0:
        return np.zeros(len(poses), dtype=bool)
    dx = points[None, :, 0] - poses[:, None, 0]
    dy = points[None, :, 1] - poses[:, None, 1]
    c = np.cos(poses[:, 2])[:, None]
    s = np.sin(poses[:, 2])[:, None]
    lx = c * dx + s * dy
    ly = -s * dx + c * dy
    return np.asarray(((np.abs(lx) <= hx) & (np.abs(ly) <= hy)).any(axis=1))


# ----------------------------------------------------------------------------- scoring


@dataclass(frozen=True)
class Scoring:
    """Everything the critics need besides the samples."""

    limits: RobotLimits
    footprint: Footprint
    collision: CollisionSettings
    costs: CostSettings
    weights: CostWeights

    @property
    def half_sizes(self) -> tuple[float, float]:
        f = self.footprint
        return 0.5 * f.length + f.inflation, 0.5 * f.width + f.inflation


def check_poses(
    traj: np.ndarray, dt: np.ndarray, scoring: Scoring
) -> tuple[np.ndarray, np.ndarray]:
    """(P, 3) poses where one trajectory (N+1, 5) is checked, in order, and their times (P,)."""
    hx, hy = scoring.half_sizes
    half_diag = math.hypot(hx, hy)
    col = scoring.collision
    poses, times = [], []
    t0 = np.concatenate([[0.0], np.cumsum(dt)])
    for i in range(len(traj) - 1):
        q, p = traj[i], traj[i + 1]
        d = p[:3] - q[:3]
        n = col.checks_per_step
        if col.max_check_spacing > 0:
            travel = math.sqrt(d[0] ** 2 + d[1] ** 2) + half_diag * abs(d[2])
            n = max(n, min(4096, math.ceil(travel / col.max_check_spacing)))
        f = np.arange(1, n + 1) / n
        step = q[None, :3] + f[:, None] * d[None, :]
        step[-1] = p[:3]
        poses.append(step)
        times.append(t0[i] + dt[i] * np.arange(1, n + 1) / n)
    return np.concatenate(poses), np.concatenate(times)


def score(
    grid: RefGrid,
    controls: np.ndarray,
    dt: np.ndarray,
    goal: tuple[float, float],
    state: tuple[float, float],
    prev_cmd: tuple[float, float],
    v_max: float,
    scoring: Scoring,
) -> dict[str, Any]:
    """Roll out and score (K, N, 2) commands: trajectories, critics (K, 7), collided (K,),
    normalised costs (K,), the time of each sample's first collision (T if none), and the
    rollout-step and footprint-check counts."""
    controls = np.asarray(controls, dtype=np.float64)
    K, N, _ = controls.shape
    traj = rollout(controls, dt, state[0], state[1], scoring.limits, v_max)
    hx, hy = scoring.half_sizes
    r_in = min(hx, hy)
    cs = scoring.costs
    critics = np.zeros((K, N_CRITICS))
    collided = np.zeros(K, dtype=bool)
    hit_times = np.full(K, dt.sum())
    checks = 0
    for k in range(K):
        poses, times = check_poses(traj[k], dt, scoring)
        d = grid.lookup(poses[:, 0], poses[:, 1])
        hits = box_collides(grid.points, poses, hx, hy)
        if hits.any():
            collided[k] = True
            first = int(np.argmax(hits))
            checks += first + 1
            hit_times[k] = times[first]
        else:
            checks += len(poses)
        dmin = d.min()
        costmap = np.where(
            d <= r_in,
            1.0,
            np.where(d > cs.inflation_radius, 0.0, np.exp(-cs.cost_scaling * (d - r_in))),
        )
        critics[k, 2] = max(0.0, cs.clearance_cap - dmin)
        critics[k, 5] = np.mean(cs.free_cap - np.minimum(d, cs.free_cap))
        # the costmap critic is only computed when it is weighted (it costs an exp per pose)
        critics[k, 6] = np.mean(costmap) if scoring.weights.costmap != 0 else 0.0
    end = traj[:, -1]
    ex, ey = goal[0] - end[:, 0], goal[1] - end[:, 1]
    critics[:, 0] = np.hypot(ex, ey)
    bearing = np.arctan2(ey, ex) - end[:, 2]
    critics[:, 1] = np.abs(np.mod(bearing + np.pi, 2 * np.pi) - np.pi)
    critics[:, 3] = (np.abs(traj[:, 1:, 4]) * dt[None, :]).sum(axis=1) / dt.sum()
    u_prev = np.concatenate(
        [np.broadcast_to(np.asarray(prev_cmd, float), (K, 1, 2)), controls], axis=1
    )
    critics[:, 4] = (np.diff(u_prev, axis=1) ** 2).sum(axis=(1, 2))
    return {
        "trajectories": traj,
        "critics": critics,
        "collided": collided,
        "hit_times": hit_times,
        "costs": normalise(critics, collided, scoring.weights),
        "rollout_steps": K * N,
        "collision_checks": checks,
    }


def normalise(critics: np.ndarray, collided: np.ndarray, weights: CostWeights) -> np.ndarray:
    """Sum of weighted min-max normalised critics; min/max over the collision-free samples."""
    w = np.array(
        [weights.goal, weights.heading, weights.obstacle, weights.angular, weights.smooth,
         weights.free, weights.costmap]
    )  # fmt: skip
    ref = critics[~collided] if (~collided).any() else critics
    lo, hi = ref.min(axis=0), ref.max(axis=0)
    span = hi - lo
    use = (w != 0) & (span > 1e-12)
    norm = (critics[:, use] - lo[use]) / span[use]
    return (norm * w[use]).sum(axis=1)


# ----------------------------------------------------------------------------- planners


def window(
    state: tuple[float, float], limits: RobotLimits, v_max: float, window_dt: float
) -> tuple[float, float, float, float]:
    v0, w0 = state
    vlo, vhi = (
        max(limits.v_min, v0 - limits.acc_v * window_dt),
        min(v_max, v0 + limits.acc_v * window_dt),
    )
    if vlo > vhi:
        vlo = vhi = float(np.clip(v0, limits.v_min, v_max))
    wlo = max(-limits.w_max, w0 - limits.acc_w * window_dt)
    whi = min(limits.w_max, w0 + limits.acc_w * window_dt)
    if wlo > whi:
        wlo = whi = float(np.clip(w0, -limits.w_max, limits.w_max))
    return vlo, vhi, wlo, whi


def _line(lo: float, hi: float, n: int) -> np.ndarray:
    return np.array([0.5 * (lo + hi)]) if n == 1 else lo + (hi - lo) * np.arange(n) / (n - 1)


def dwa(
    grid: RefGrid,
    dt: np.ndarray,
    goal: tuple[float, float],
    state: tuple[float, float],
    prev_cmd: tuple[float, float],
    v_max: float,
    scoring: Scoring,
    settings: DWASettings,
) -> dict[str, Any]:
    """DWA selection: the lowest-cost collision-free command of the velocity grid."""
    vlo, vhi, wlo, whi = window(state, scoring.limits, v_max, settings.window_dt)
    vv, ww = np.meshgrid(_line(vlo, vhi, settings.nv), _line(wlo, whi, settings.nw), indexing="ij")
    cmds = np.stack([vv.ravel(), ww.ravel()], axis=1)
    controls = np.repeat(cmds[:, None, :], len(dt), axis=1)
    res = score(grid, controls, dt, goal, state, prev_cmd, v_max, scoring)
    costs = np.where(res["collided"], np.inf, res["costs"])
    best = int(np.argmin(costs)) if np.isfinite(costs).any() else -1
    cmd = cmds[best] if best >= 0 else np.zeros(2)
    return {**res, "costs": costs, "best": best, "v": float(cmd[0]), "w": float(cmd[1])}


def ddp(
    grid: RefGrid,
    dt: np.ndarray,
    goal: tuple[float, float],
    state: tuple[float, float],
    prev_cmd: tuple[float, float],
    v_max: float,
    scoring: Scoring,
    settings: DDPSettings,
    noise: np.ndarray,
    seed_cmd: tuple[float, float],
    extra: np.ndarray | None = None,
) -> dict[str, Any]:
    """The DDP sampler given its noise (K+M, N+1, 2): row 0 uniforms, rows 1.. normals."""
    lim = scoring.limits
    K = settings.samples
    extra = np.zeros((0, 4)) if extra is None else np.asarray(extra, dtype=np.float64)
    vlo, vhi, wlo, whi = window(state, lim, v_max, settings.window_dt)
    base = np.stack(
        [vlo + noise[:K, 0, 0] * (vhi - vlo), wlo + noise[:K, 0, 1] * (whi - wlo)], axis=1
    )
    base[:: settings.seed_every] = seed_cmd
    sig = np.tile([settings.sigma_v, settings.sigma_w], (K, 1))
    base = np.concatenate([base, extra[:, :2]])
    sig = np.concatenate([sig, extra[:, 2:]])
    u = base[:, None, :] + sig[:, None, :] * noise[:, 1:, :]
    u[..., 0] = np.clip(u[..., 0], lim.v_min, v_max)
    u[..., 1] = np.clip(u[..., 1], -lim.w_max, lim.w_max)
    u[:, : hold_steps(dt, settings.control_period)] = u[:, :1]
    res = score(grid, u, dt, goal, state, prev_cmd, v_max, scoring)
    costs = np.where(res["collided"], np.inf, res["costs"])
    feasible = np.flatnonzero(~res["collided"])
    order = feasible[np.lexsort((feasible, costs[feasible]))][: settings.top_k]
    if len(order) == 0:
        return {**res, "costs": costs, "best": -1, "v": 0.0, "w": 0.0, "controls": u}
    rank = np.arange(len(order))
    wts = np.exp(-(costs[order] - costs[order[0]]) / settings.avg_lambda)
    wts *= ((settings.top_k - rank) / settings.top_k) ** 2
    cmd = (wts[:, None] * u[order, 0, :]).sum(axis=0) / wts.sum()
    return {**res, "costs": costs, "best": int(order[0]), "v": float(cmd[0]), "w": float(cmd[1]),
            "controls": u}  # fmt: skip


def hold_steps(dt: np.ndarray, period: float) -> int:
    """Leading steps that start within the control period (at least one)."""
    starts = np.concatenate([[0.0], np.cumsum(dt)[:-1]])
    return max(1, int(np.sum(starts < period - 1e-12)))


def savgol(U: np.ndarray, window_len: int, order: int) -> np.ndarray:
    """Savitzky-Golay smoothing of an (N, 2) sequence; windows shifted inside at the ends."""
    N = len(U)
    if window_len > N:
        window_len = N if N % 2 == 1 else N - 1
    if window_len < 3:
        return U.copy()
    order = min(order, window_len - 1, 7)
    h = window_len // 2
    out = np.empty_like(U)
    for i in range(N):
        lo = min(max(i - h, 0), N - window_len)
        t = np.arange(lo, lo + window_len) - i
        V = np.vander(t.astype(np.float64), order + 1, increasing=True)
        coef, *_ = np.linalg.lstsq(V, U[lo : lo + window_len], rcond=None)
        out[i] = coef[0]
    return out


def mppi(
    grid: RefGrid,
    dt: np.ndarray,
    goal: tuple[float, float],
    state: tuple[float, float],
    prev_cmd: tuple[float, float],
    v_max: float,
    scoring: Scoring,
    settings: MPPISettings | LogMPPISettings,
    noise: np.ndarray,
    nominal: np.ndarray,
) -> dict[str, Any]:
    """One MPPI / Log-MPPI iteration around `nominal` (N, 2) given the noise (K, N, 2 or 4)."""
    lim = scoring.limits
    hold = hold_steps(dt, settings.control_period)
    nominal = nominal.copy()
    nominal[:hold] = nominal[0]
    sigma = np.array([settings.sigma_v, settings.sigma_w])
    du = sigma * noise[..., :2]
    if isinstance(settings, LogMPPISettings):
        m, sd = settings.ln_mean, settings.ln_std
        s2 = math.log(1.0 + sd**2 / m**2)
        du = du * np.exp(math.log(m) - 0.5 * s2 + math.sqrt(s2) * noise[..., 2:])
    u = nominal[None] + du
    u[..., 0] = np.clip(u[..., 0], lim.v_min, v_max)
    u[..., 1] = np.clip(u[..., 1], -lim.w_max, lim.w_max)
    u[:, :hold] = u[:, :1]
    res = score(grid, u, dt, goal, state, prev_cmd, v_max, scoring)
    if not settings.normalise:
        w = scoring.weights
        weights = [w.goal, w.heading, w.obstacle, w.angular, w.smooth, w.free, w.costmap]
        res["costs"] = res["critics"] @ np.array(weights)
    T = dt.sum()
    costs = res["costs"] + settings.collision_cost * res["collided"] * (
        1.0 + (T - res["hit_times"]) / T
    )
    wts = np.exp(-(costs - costs.min()) / settings.temperature)
    U = np.tensordot(wts / wts.sum(), u, axes=1)
    if settings.sg_window > 0:
        U = savgol(U, settings.sg_window, settings.sg_order)
        U[:, 0] = np.clip(U[:, 0], lim.v_min, v_max)
        U[:, 1] = np.clip(U[:, 1], -lim.w_max, lim.w_max)
        U[:hold] = U[0]
    return {**res, "costs": costs, "best": int(np.argmin(costs)), "v": float(U[0, 0]),
            "w": float(U[0, 1]), "nominal": U, "controls": u}  # fmt: skip


def mppi_initial(
    state: tuple[float, float], N: int, limits: RobotLimits, v_max: float
) -> np.ndarray:
    """The nominal sequence of a first plan: the current velocities held."""
    return np.tile(
        [np.clip(state[0], limits.v_min, v_max), np.clip(state[1], -limits.w_max, limits.w_max)],
        (N, 1),
    )


def mppi_warm_start(
    prev_U: np.ndarray,
    prev_dt: np.ndarray,
    dt: np.ndarray,
    limits: RobotLimits,
    v_max: float,
    shift: float,
) -> np.ndarray:
    """Shift the previous sequence by `shift` seconds (the control period), onto the new schedule."""
    mid = np.cumsum(dt) - 0.5 * dt + shift
    ends = np.cumsum(prev_dt)
    j = np.minimum(np.searchsorted(ends, mid, side="right"), len(prev_dt) - 1)
    U = prev_U[j].copy()
    U[:, 0] = np.clip(U[:, 0], limits.v_min, v_max)
    return U


# ----------------------------------------------------------------------------- local goal


def sight_goal(
    path: np.ndarray,
    xy: tuple[float, float],
    lookahead: float,
    step: float,
    clearance: float,
    tolerance: float,
    occupancy_map: Any,
) -> np.ndarray:
    """The local goal of adp/csrc/localgoal.h (Navigator.local_goal) for an (n >= 2, 2) path
    and an ``OccupancyMap``."""
    from adp.planning.global_planner import lookahead_point

    n = max(1, int(math.ceil(lookahead / step - 1e-9)))
    dists = np.minimum(lookahead, step * np.arange(1, n + 1))
    cands = np.array([lookahead_point(path, xy, float(d))[0] for d in dists])
    if clearance <= 0:
        return cands[-1]
    p = np.asarray(xy, dtype=np.float64)
    obst = occupancy_map.obstacle_centres(xy, lookahead + clearance)
    obst = obst[np.hypot(*(obst - p).T) > clearance]
    if len(obst) == 0:
        return cands[-1]
    seg = cands - p  # (n, 2)
    len2 = np.maximum((seg * seg).sum(axis=1), 1e-12)
    rel = obst - p  # (m, 2)
    t = np.clip(
        (rel[:, None, 0] * seg[None, :, 0] + rel[:, None, 1] * seg[None, :, 1]) / len2, 0.0, 1.0
    )
    dx = rel[:, None, 0] - t * seg[None, :, 0]
    dy = rel[:, None, 1] - t * seg[None, :, 1]
    clear = np.hypot(dx, dy).min(axis=0)
    path_clear = np.minimum.accumulate(
        np.hypot(cands[None, :, 0] - obst[:, None, 0], cands[None, :, 1] - obst[:, None, 1]).min(
            axis=0
        )
    )
    need = np.minimum(clearance, path_clear - tolerance)
    ok = np.nonzero(clear >= need)[0]
    return cands[ok[-1]] if len(ok) else cands[0]
