"""World building in pybullet, and the C ray caster against pybullet's own ray test on official worlds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adp._core import RayIndex
from adp.errors import WorldError
from adp.sim import world
from adp.sim.bullet import pybullet as p
from adp.sim.laser import ANGLES, RANGE_MAX
from adp.worlds import geometry
from adp.worlds.layout import load_world as read_world


@pytest.fixture
def client():
    c = p.connect(p.DIRECT)
    yield c
    p.disconnect(physicsClientId=c)


def test_enclosed_cells_by_hand() -> None:
    g = np.zeros((30, 30), dtype=np.int64)
    g[10:13, 10:13] = 1  # a 3x3 block: only its centre is enclosed
    g[0, :] = 1  # the border row: never enclosed (off-grid neighbours count empty)
    m = world.enclosed_cells(g)
    assert m.sum() == 1 and m[11, 11]
    g[11, 12] = 0
    assert not world.enclosed_cells(g).any()
    assert len(world.world_circles(np.ones((30, 30), int))) == 4 * 29 + len(geometry.wall_centres())


def test_grid_validation() -> None:
    with pytest.raises(WorldError, match="shape"):
        world.world_circles(np.zeros((29, 30), dtype=np.int64))
    with pytest.raises(WorldError, match="0 or 1"):
        world.world_circles(np.full((30, 30), 2))


def test_pool_places_every_kept_cylinder_and_parks_the_rest(barn_dir, client) -> None:
    grid = read_world(barn_dir, 250).grid
    centres = world.world_circles(grid)
    n_walls = len(geometry.wall_centres())
    assert len(centres) == (grid == 1).sum() - world.enclosed_cells(grid).sum() + n_walls
    pool = world.CylinderPool(client)
    pool.place(centres)
    assert len(pool.bodies) == len(set(pool.bodies)) == len(centres)
    placed = np.array(
        [p.getBasePositionAndOrientation(b, physicsClientId=client)[0] for b in pool.bodies]
    )
    np.testing.assert_allclose(placed[:, :2], centres)
    np.testing.assert_allclose(placed[:, 2], 0.5)
    # a smaller world reuses bodies and parks the rest below the ground; one extra is created
    few = centres[:10]
    pool.place(few)
    assert len(pool.bodies) == len(centres) and pool.n_active == 10
    z = [p.getBasePositionAndOrientation(b, physicsClientId=client)[0][2] for b in pool.bodies]
    assert z[:10] == [0.5] * 10 and set(z[10:]) == {-10.0}
    pool.place(np.concatenate([centres, [[5.0, 5.0]]]))
    assert len(pool.bodies) == len(centres) + 1
    assert p.getBasePositionAndOrientation(pool.bodies[-1], physicsClientId=client)[0] == (
        5.0,
        5.0,
        0.5,
    )


def pybullet_ranges(client: int, x: float, y: float, heading: float) -> np.ndarray:
    """pybullet's rayTestBatch over the same beams, exact cylinders; inf where nothing is hit."""
    z = 0.3
    a = ANGLES + heading
    start = [[x, y, z]] * len(a)
    end = np.column_stack(
        [x + RANGE_MAX * np.cos(a), y + RANGE_MAX * np.sin(a), np.full(len(a), z)]
    )
    res = p.rayTestBatch(start, end.tolist(), physicsClientId=client)
    return np.array([r[2] * RANGE_MAX if r[0] >= 0 else math.inf for r in res])


@pytest.fixture(scope="module")
def shared_pool():
    """One client and pool for the agreement tests, so that each world reuses moved bodies."""
    c = p.connect(p.DIRECT)
    yield c, world.CylinderPool(c)
    p.disconnect(physicsClientId=c)


PB_TOL = 1e-3
"""pybullet's convex ray cast reports hits up to ~1 mm outside an exact cylinder (measured here:
hit points 0.2-0.96 mm off the surface), so its ranges are compared with the exact caster's
through a bracket: no shorter than the exact range to cylinders 1 mm fatter, no longer than the
exact range, each less 1 mm.  At normal incidence that is agreement within 1 mm; at grazing
incidence a 1 mm offset of the surface moves the range more (and a ray passing within 1 mm of a
cylinder may hit it in pybullet only), and the bracket bounds exactly that."""


@pytest.mark.parametrize("idx", [250, 0, 77, 299])
def test_c_raycast_agrees_with_pybullet(barn_dir, shared_pool, idx: int) -> None:
    client, pool = shared_pool
    grid = read_world(barn_dir, idx).grid
    centres = world.world_circles(grid)
    pool.place(centres)  # after the first world: moved bodies, parked ones, some new ones
    exact = RayIndex(centres, geometry.CYLINDER_RADIUS)
    fat = RayIndex(centres, geometry.CYLINDER_RADIUS + PB_TOL)
    rng = np.random.default_rng(idx)
    poses = [(-2.25, 3.0, 1.57), (-2.25, 11.0, -1.57)]
    while len(poses) < 6:  # free spots in and around the obstacle field
        x, y = rng.uniform([-4.3, 0.3], [-0.2, 10.5])
        if np.hypot(*(centres - [x, y]).T).min() > 0.3:
            poses.append((x, y, rng.uniform(-math.pi, math.pi)))
    hi, lo = np.empty(len(ANGLES)), np.empty(len(ANGLES))
    close = total = 0
    for x, y, h in poses:
        exact.cast(x, y, h, ANGLES, hi, RANGE_MAX)
        fat.cast(x, y, h, ANGLES, lo, RANGE_MAX)
        pb = pybullet_ranges(client, x, y, h)
        where = f"world {idx} pose {(x, y, h)}"
        hit = np.isfinite(pb)
        # every exact hit is a pybullet hit, every pybullet hit is a hit of the fat cylinders
        assert hit[np.isfinite(hi)].all(), f"pybullet misses an exact hit, {where}"
        assert np.isfinite(lo[hit]).all(), f"pybullet hits where nothing is within 1 mm, {where}"
        assert (pb[hit] >= lo[hit] - PB_TOL).all(), where
        assert (pb[hit] <= hi[hit] + PB_TOL).all(), where
        same = hit & np.isfinite(hi)
        close += int((np.abs(pb[same] - hi[same]) < PB_TOL).sum())
        total += int(hit.sum())
    assert total > 1000
    assert close >= 0.8 * total  # most beams (measured ~90 %) agree within 1 mm outright
