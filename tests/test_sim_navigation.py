"""The navigation stack's own rules: the line-of-sight local goal, the horizon-long lookahead,
replanning from outside the map, and the planner clock of an episode."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from adp.methods import make_controller
from adp.planning import schedules
from adp.planning.global_planner import lookahead_point
from adp.sim.navigation import Episode, Navigator, NavSettings
from adp.sim.simulation import Simulation
from adp.worlds.layout import load_world


def _navigator(lookahead: float = 2.0) -> Navigator:
    return Navigator(make_controller("dwa", system=False), NavSettings(lookahead=lookahead))


def _block(nav: Navigator, x0: float, x1: float, y0: float, y1: float) -> None:
    """Mark the map cells of a rectangle occupied."""
    i0, j0 = nav.map.cell_of(x0, y0)
    i1, j1 = nav.map.cell_of(x1, y1)
    nav.map.logodds[i0 : i1 + 1, j0 : j1 + 1] = 3.0


def test_local_goal_is_the_lookahead_point_in_the_open() -> None:
    nav = _navigator(lookahead=2.0)
    nav.path = np.array([[-2.0, 3.0], [-2.0, 8.0]])
    g = nav.local_goal((-2.0, 3.0))
    np.testing.assert_allclose(g, [-2.0, 5.0], atol=1e-9)


def test_local_goal_is_pulled_back_before_a_corner() -> None:
    # The path goes north, east around a block, then north again; the straight line to the
    # lookahead point on the last leg cuts through the block, so the local goal must stay on
    # the part of the path the robot sees.
    nav = _navigator(lookahead=2.5)
    nav.path = np.array([[-2.0, 3.0], [-2.0, 4.5], [-1.0, 4.5], [-1.0, 8.0]])
    _block(nav, -1.6, -1.2, 3.6, 4.2)
    robot = (-2.0, 3.6)
    far, _ = lookahead_point(nav.path, robot, 2.5)
    g = nav.local_goal(robot)
    assert np.hypot(*(g - far)) > 0.3, "the hidden lookahead point was not rejected"
    assert g[1] >= 4.0, "pulled back further than needed"
    seg = np.linspace(np.array(robot), g, 60)
    occ = nav.map.obstacle_centres(robot, 3.0)
    d = np.hypot(seg[:, None, 0] - occ[None, :, 0], seg[:, None, 1] - occ[None, :, 1]).min()
    assert d >= nav.settings.sight_clearance


def test_local_goal_keeps_going_through_a_gap_narrower_than_the_sight_clearance() -> None:
    # A straight path through a 0.4 m wide gap: every point of it is closer than 0.25 m to a
    # wall, so the sight line need only be as clear as the path itself.
    nav = _navigator(lookahead=2.0)
    nav.path = np.array([[-2.0, 3.0], [-2.0, 8.0]])
    _block(nav, -2.6, -2.2, 4.0, 4.6)
    _block(nav, -1.8, -1.4, 4.0, 4.6)
    g = nav.local_goal((-2.0, 3.5))
    np.testing.assert_allclose(g, [-2.0, 5.5], atol=1e-9)


def test_lookahead_is_at_least_the_horizon_reach() -> None:
    nav = _navigator(lookahead=2.0)
    nav.path = np.array([[-2.0, 3.0], [-2.0, 12.0]])
    nav.reach = 3.0  # 1.5 m/s over a 2 s horizon
    np.testing.assert_allclose(nav.local_goal((-2.0, 3.0)), [-2.0, 6.0], atol=1e-9)


def test_replan_from_outside_the_map_does_not_raise() -> None:
    nav = _navigator()
    nav.replan((-2.25, 14.6), 0.0)  # past the goal, beyond the map's y_max
    assert nav.path is not None and len(nav.path) >= 1


def test_bad_settings_are_named() -> None:
    with pytest.raises(ValueError, match="sight_clearance"):
        NavSettings(sight_clearance=-0.1)
    with pytest.raises(ValueError, match="sight_step"):
        NavSettings(sight_step=0.0)


def test_planner_runs_at_its_rate_when_physics_steps_do_not_divide_the_cycle(
    generated_worlds: Path,
) -> None:
    # 20 Hz over 50 Hz physics is 2.5 steps per cycle: the episode alternates 2 and 3 steps so
    # that 20 cycles take one simulated second (not 0.8 s, which rounding each cycle gives).
    sim = Simulation(physics_hz=50.0)
    try:
        ep = Episode(sim, make_controller("dwa", system=False), NavSettings())
        ep.reset(load_world(generated_worlds, 0).grid, seed=0)
        dts = schedules.uniform(2.0, 20)
        for _ in range(20):
            ep.cycle(dts)
            if ep.outcome.done:
                break
        assert ep.cycles == 20
        assert math.isclose(sim.sim_time, 1.0, abs_tol=1e-9)
    finally:
        sim.close()


def test_global_path_runs_on_past_the_goal() -> None:
    # Success is being within 1 m of the goal: the path goes on straight along its final
    # approach, so the local goal near the end is not the goal itself (no braking for it).
    nav = _navigator()
    nav.replan((-2.25, 11.0), 0.0)
    assert nav.path is not None
    end = nav.path[-1]
    np.testing.assert_allclose(end, [-2.25, 13.0 + nav.settings.past_goal], atol=0.06)
    g = nav.local_goal((-2.25, 12.0))
    assert g[1] > 13.5


@pytest.mark.parametrize("scatter", [False, True])
def test_local_goal_equals_its_numpy_twin_on_random_maps(scatter: bool) -> None:
    # The C local goal (adp/csrc/localgoal.c) against adp.planning.reference.sight_goal,
    # bit for bit: random blocks, random polylines, robots on and beside the path.  The C
    # code reads only the cells near the sight lines, the twin every cell of the window:
    # `scatter` adds single obstacle cells all over the window, many of them just inside or
    # outside the C code's box.
    from adp.planning.reference import sight_goal

    rng = np.random.default_rng(8 if scatter else 7)
    checked = pulled_back = 0
    nav = _navigator()
    for case in range(60):
        nav.map.reset()
        nav.settings = NavSettings(lookahead=float(rng.uniform(1.0, 3.5)))
        k = int(rng.integers(2, 8))
        steps = rng.uniform([-0.8, 0.2], [0.8, 1.5], size=(k, 2))
        nav.path = np.cumsum(steps, axis=0) + (-2.25, 2.0)
        for _ in range(int(rng.integers(2, 16))):  # blocks beside the path
            x0, y0 = nav.path[int(rng.integers(0, k))] + rng.uniform(-1.0, 0.6, 2)
            _block(nav, x0, x0 + rng.uniform(0.05, 0.5), y0, y0 + rng.uniform(0.05, 0.5))
        nav.reach = float(rng.uniform(0.0, 4.0))
        if scatter:
            reach = max(nav.settings.lookahead, nav.reach)
            for x, y in nav.path[0] + rng.uniform(-reach - 1.0, reach + 1.0, (300, 2)):
                _block(nav, x, x, y, y)
        for _ in range(5):
            i = int(rng.integers(0, k))
            xy = (
                float(nav.path[i, 0] + rng.normal(0, 0.3)),
                float(nav.path[i, 1] + rng.normal(0, 0.3)),
            )
            st = nav.settings
            want = sight_goal(
                nav.path, xy, max(st.lookahead, nav.reach), st.sight_step,
                st.sight_clearance, 0.05, nav.map,
            )  # fmt: skip
            got = nav.local_goal(xy)
            assert np.array_equal(got, want), (case, xy, got, want)
            far, _ = lookahead_point(nav.path, xy, max(st.lookahead, nav.reach))
            pulled_back += not np.array_equal(got, far)
            checked += 1
    assert checked == 300
    assert pulled_back > (15 if scatter else 30), f"the random maps hid the lookahead point only {pulled_back} times"
