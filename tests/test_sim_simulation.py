"""The Simulation facade: collisions, determinism, scans, reuse, bad input, and no leaks."""

from __future__ import annotations

import math
import resource

import numpy as np
import pytest

from adp.errors import ConfigError, WorldError
from adp.sim import Simulation, contacts, jackal, laser
from adp.sim.bullet import pybullet as p
from adp.worlds import geometry
from adp.worlds.layout import load_world as read_world

EMPTY = np.zeros((30, 30), dtype=np.int64)
EMPTY[0] = EMPTY[-1] = 1  # rows 0 and 29 are always filled: the field's side walls


def one_cylinder_grid() -> tuple[np.ndarray, tuple[float, float]]:
    g = EMPTY.copy()
    g[15, 0] = 1
    return g, (geometry.OBSTACLE_X0 + 15 * geometry.CELL, geometry.OBSTACLE_Y0)


@pytest.fixture(scope="module")
def sim():
    s = Simulation()
    yield s
    s.close()


def drive(
    sim: Simulation, v: float, w: float, seconds: float, stop_on_collision: bool = False
) -> None:
    for _ in range(int(round(seconds / 0.05))):
        sim.command(v, w)
        sim.step(0.05)
        if stop_on_collision and sim.in_collision():
            return


def test_driving_into_a_cylinder_collides_and_free_driving_does_not(sim: Simulation) -> None:
    grid, (cx, cy) = one_cylinder_grid()
    sim.load_world(grid)
    sim.reset((cx, cy - 1.5, math.pi / 2), seed=0)
    drive(sim, 1.0, 0.0, 0.5)
    assert not sim.in_collision()
    assert not contacts.outline_hits(sim.pose(), sim.centres)
    drive(sim, 1.0, 0.0, 2.0, stop_on_collision=True)
    assert sim.in_collision()
    x, y, _ = sim.pose()
    # it touched the cylinder's front: the wheels reach 0.229 m ahead, the cylinder 0.075 m back
    assert y < cy
    assert cy - y == pytest.approx(0.229 + 0.075, abs=0.05)
    assert contacts.outline_hits(sim.pose(), sim.centres)
    # free driving: arcs and spins in the open corridor ahead of the start
    sim.reset(seed=0)
    drive(sim, 0.0, 2.0, 1.0)
    drive(sim, 0.5, 0.5, 2.0)
    assert not sim.in_collision()
    sim.reset(seed=0)  # reset clears the collision flag
    assert not sim.in_collision()


def test_asleep_cylinders_move_and_touch_the_robot_as_awake_ones(sim: Simulation) -> None:
    """The pool's cylinders sleep (world.SLEEP) so that Bullet skips them each step; the robot's
    motion, contacts included, is bit for bit that with every cylinder kept awake."""

    def run(awake: bool) -> tuple[np.ndarray, int]:
        grid, (cx, cy) = one_cylinder_grid()
        sim.load_world(grid)
        if awake:
            for b in sim.pool.bodies:
                p.changeDynamics(
                    b, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
                    physicsClientId=sim.client,
                )  # fmt: skip
        sim.reset((cx + 0.1, cy - 1.0, math.pi / 2), seed=0)
        poses, hit = [], -1
        for k in range(60):  # into the cylinder, glancing off its side, and pushing on
            sim.command(1.0, 0.3 * math.sin(0.2 * k))
            sim.step(0.05)
            poses.append(sim.pose())
            if hit < 0 and sim.in_collision():
                hit = k
        return np.array(poses), hit

    asleep, hit_asleep = run(False)
    awake, hit_awake = run(True)
    assert hit_asleep >= 0 and hit_asleep == hit_awake
    np.testing.assert_array_equal(asleep, awake)


def test_bound_radius_holds_every_collision_shape() -> None:
    """jackal.BOUND_RADIUS (the contact screen's base) against the URDF's collision shapes."""
    import xml.etree.ElementTree as ET

    root = ET.parse(jackal.URDF_PATH).getroot()
    origins = {"base_link": np.zeros(3)}
    for j in root.iter("joint"):
        xyz = [float(v) for v in j.find("origin").get("xyz").split()]
        origins[j.find("child").get("link")] = np.array(xyz)
    far = 0.0
    for link in root.iter("link"):
        for col in link.iter("collision"):
            geo = col.find("geometry")
            at = np.linalg.norm(origins[link.get("name")])
            if geo.find("box") is not None:
                half = np.array([float(v) for v in geo.find("box").get("size").split()]) / 2
                far = max(far, at + float(np.linalg.norm(half)))
            else:
                cyl = geo.find("cylinder")
                r, h = float(cyl.get("radius")), float(cyl.get("length"))
                far = max(far, at + math.hypot(r, h / 2))
    assert far <= jackal.BOUND_RADIUS < far + 0.01


def reference_step(sim: Simulation, seconds: float) -> None:
    """Simulation.step without its shortcuts: every call every physics step (the wheel
    targets resent, the contact list read), as a yardstick for them."""
    c, r, g = sim.client, sim.robot, sim.ground
    n = max(1, int(round(seconds * sim.physics_hz)))
    for _ in range(n):
        left, right = sim.drive.update(sim.dt)
        _, orn = p.getBasePositionAndOrientation(r, physicsClientId=c)
        jackal.set_wheel_targets(c, r, left, right)
        jackal.impose_twist(c, r, p.getEulerFromQuaternion(orn)[2])
        p.stepSimulation(physicsClientId=c)
        if not sim.collided and contacts.touching(c, r, g):
            sim.collided = True
    sim._pose = None
    sim.sim_time += n * sim.dt


def weave(s: Simulation, plain: bool = False) -> tuple[np.ndarray, int]:
    """From the perturbed start on into the field, weaving, until well after a collision:
    the poses and the cycle of the first collision (-1: none)."""
    s.reset(seed=3, perturb=True)
    poses, hit = [], -1
    for k in range(160):
        s.command(1.5 if k % 40 < 30 else 0.4, 1.5 * math.sin(0.11 * k))
        reference_step(s, 0.05) if plain else s.step(0.05)
        poses.append(s.pose())
        if hit < 0 and s.in_collision():
            hit = k
    return np.array(poses), hit


def test_step_equals_the_plain_loop_bit_for_bit(barn_dir) -> None:
    """The targets sent only when they change and the contact screen change nothing: through
    an official world, into obstacles, the poses and the collision step are the plain loop's."""
    grid = read_world(barn_dir, 55).grid
    runs = []
    for plain in (False, True):
        with Simulation() as s:
            s.load_world(grid)
            runs.append(weave(s, plain))
    (a, hit_a), (b, hit_b) = runs
    assert hit_a >= 0 and hit_a == hit_b
    np.testing.assert_array_equal(a, b)


def test_cylinders_moved_into_a_new_world_act_as_new_ones(barn_dir) -> None:
    """The pool's asleep cylinders, moved into the next world, collide with the robot as those
    of a simulation that loads only that world."""
    first, grid = read_world(barn_dir, 200).grid, read_world(barn_dir, 55).grid
    runs = []
    for before in (first, None):
        with Simulation() as s:
            if before is not None:
                s.load_world(before)
                weave(s)  # an episode in the first world, then the pool moves
            s.load_world(grid)
            runs.append(weave(s))
    (a, hit_a), (b, hit_b) = runs
    assert hit_a >= 0 and hit_a == hit_b
    np.testing.assert_array_equal(a, b)


def test_side_wall_collides(sim: Simulation) -> None:
    sim.load_world(EMPTY)
    sim.reset((-0.6, 2.0, 0.0), seed=0)  # heading +x towards the side wall at x = -0.075
    drive(sim, 1.0, 0.0, 2.0, stop_on_collision=True)
    assert sim.in_collision()
    assert sim.pose()[0] == pytest.approx(-0.075 - 0.075 - 0.229, abs=0.05)


def run_episode(sim: Simulation, seed: int) -> tuple[np.ndarray, np.ndarray]:
    sim.reset(seed=seed, perturb=True)
    poses, scans = [], []
    for k in range(30):
        sim.command(1.0, 0.8 * math.sin(0.3 * k))
        sim.step(0.1)
        poses.append(sim.pose())
        scans.append(sim.scan())
    return np.array(poses), np.array(scans)


def test_same_seed_same_episode_across_resets_and_instances(barn_dir, sim: Simulation) -> None:
    grid = read_world(barn_dir, 120).grid
    sim.load_world(grid)
    a = run_episode(sim, 5)
    b = run_episode(sim, 5)
    with Simulation() as other:
        other.load_world(grid)
        c = run_episode(other, 5)
    for x, y in [(a, b), (a, c)]:
        np.testing.assert_array_equal(x[0], y[0])
        np.testing.assert_array_equal(x[1], y[1])
    d = run_episode(sim, 6)
    assert not np.array_equal(a[0][0], d[0][0])  # the start perturbation differs
    assert not np.array_equal(a[1], d[1])


def test_perturbation_magnitude_and_default_start(sim: Simulation) -> None:
    sim.load_world(EMPTY)
    assert sim.reset(seed=1) == pytest.approx(geometry.START)
    assert sim.pose() == pytest.approx(geometry.START, abs=1e-3)
    for seed in range(20):
        x, y, yaw = sim.reset(seed=seed, perturb=True)
        sx, sy, syaw = geometry.START
        assert abs(x - sx) <= 0.05 and abs(y - sy) <= 0.05 and abs(yaw - syaw) <= 0.05


def test_scan_conventions(barn_dir, sim: Simulation) -> None:
    sim.load_world(read_world(barn_dir, 10).grid)
    sim.reset(seed=3)
    r = sim.scan()
    assert r.shape == (laser.N_BEAMS,) and r.dtype == np.float64
    x, y, h = sim.laser_origin()
    exact = laser.cast_reference(
        sim.centres, geometry.CYLINDER_RADIUS, x, y, laser.ANGLES + h, laser.RANGE_MAX
    )
    hit = np.isfinite(exact)
    assert hit.sum() > 100 and (~hit).sum() > 10  # the corridor walls and the open field ahead
    assert (r[~hit] == laser.RANGE_MAX).all()
    noise = r[hit] - exact[hit]
    assert 0.0005 < noise.std() < 0.002 and abs(noise.mean()) < 0.0005
    # the laser sits 0.065 m behind the base centre
    bx, by, byaw = sim.pose()
    assert math.hypot(x - bx, y - by) == pytest.approx(0.065)
    assert (x - bx, y - by) == pytest.approx((-0.065 * math.cos(byaw), -0.065 * math.sin(byaw)))


def test_scan_closer_than_range_min_reads_range_min() -> None:
    lz = laser.Laser(np.array([[0.05, 0.0]]), 0.01)
    r = lz.scan(0.0, 0.0, 0.0, np.random.default_rng(0))
    assert r[360] == laser.RANGE_MIN
    assert r[0] == laser.RANGE_MAX


def test_step_counts_whole_physics_steps_and_timers(sim: Simulation) -> None:
    sim.load_world(EMPTY)
    sim.reset(seed=0)
    before = sim.timers()
    dt = sim.dt
    assert sim.step(10 * dt) == 10
    assert sim.step(0.4 * dt) == 1  # rounds to the nearest whole step, at least one
    assert sim.step(1.6 * dt) == 2
    sim.scan()
    after = sim.timers()
    assert after["physics_steps"] - before["physics_steps"] == 13
    assert after["physics_ns"] > before["physics_ns"] and after["laser_ns"] > before["laser_ns"]
    assert sim.sim_time == pytest.approx(13 * dt)


def test_bad_inputs(sim: Simulation) -> None:
    with pytest.raises(ConfigError, match="physics_hz"):
        Simulation(physics_hz=0.0)
    with pytest.raises(ConfigError, match="solver_iterations"):
        Simulation(solver_iterations=0)
    with pytest.raises(ValueError, match="step seconds"):
        sim.step(-1.0)
    with pytest.raises(ValueError, match="step seconds"):
        sim.step(math.nan)
    with pytest.raises(ValueError, match="finite"):
        sim.command(math.inf, 0.0)
    with pytest.raises(ValueError, match="reset pose"):
        sim.reset((math.nan, 0.0, 0.0))
    with pytest.raises(WorldError, match="shape"):
        sim.load_world(np.zeros((3, 3), dtype=np.int64))


def test_scan_before_world_and_use_after_close() -> None:
    s = Simulation()
    with pytest.raises(RuntimeError, match="load_world"):
        s.scan()
    s.close()
    s.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        s.step(0.1)


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def test_open_close_many_times_leaks_neither_clients_nor_memory() -> None:
    grid, _ = one_cylinder_grid()
    ids = []
    for k in range(30):
        s = Simulation()
        s.load_world(grid)
        s.reset(seed=k)
        s.command(1.0, 0.0)
        s.step(0.05)
        s.scan()
        ids.append(s.client)
        s.close()
        if k == 4:
            base = rss_mb()  # after warm-up allocations
    assert all(p.getConnectionInfo(physicsClientId=i)["isConnected"] == 0 for i in ids)
    assert rss_mb() - base < 40.0
