"""The differential-drive controller on its own, and how well the simulated Jackal tracks (v, w)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adp.sim import Simulation, drive, jackal
from adp.sim.drive import DiffDrive


def test_limits_ramps_and_timeout() -> None:
    d = DiffDrive()
    d.command(5.0, -9.0)  # clipped to the speed limits
    assert (d.state.target_v, d.state.target_w) == (drive.MAX_V, -drive.MAX_W)
    dt = 0.01
    d.update(dt)
    assert d.state.v == pytest.approx(drive.MAX_ACC_V * dt)
    assert d.state.w == pytest.approx(-drive.MAX_ACC_W * dt)
    for _ in range(15):
        d.update(dt)
    assert d.state.v == pytest.approx(drive.MAX_V)  # 2 m/s after 0.1 s at 20 m/s^2
    assert d.state.w == pytest.approx(-drive.MAX_W)  # 4 rad/s after 0.16 s at 25 rad/s^2
    # no new command: 0.25 s after the last one the target becomes a stop
    for _ in range(9):  # updates at command ages 0.16 .. 0.24 s still follow it
        d.update(dt)
    assert d.state.v == pytest.approx(drive.MAX_V)
    d.update(dt)
    assert d.state.v == pytest.approx(drive.MAX_V - drive.MAX_ACC_V * dt)
    with pytest.raises(ValueError, match="finite"):
        d.command(math.nan, 0.0)


def test_no_command_means_stand_still() -> None:
    d = DiffDrive()
    assert d.update(0.01) == (0.0, 0.0)


def test_wheel_speeds_invert_the_body_twist() -> None:
    for v, w in [(1.0, 0.0), (0.0, 2.0), (1.2, -0.7)]:
        left, right = drive.wheel_speeds(v, w)
        assert jackal.body_twist(left, right) == pytest.approx((v, w))
    left, right = drive.wheel_speeds(0.0, 1.0)
    # the 1.5 multiplier widens the track the wheel speeds are computed for
    assert (right - left) * drive.WHEEL_RADIUS == pytest.approx(1.5 * drive.TRACK)


def open_world() -> np.ndarray:
    g = np.zeros((30, 30), dtype=np.int64)
    g[0] = g[-1] = 1  # the field's side walls only
    return g


def step_response(sim: Simulation, v: float, w: float, seconds: float) -> np.ndarray:
    sim.reset((-2.25, -30.0, 0.3), seed=0)  # open ground, far from the walls
    out = []
    for _ in range(int(round(seconds * sim.physics_hz))):
        sim.command(v, w)
        sim.step(sim.dt)
        out.append(sim.velocity())
    return np.array(out)


def rise_time(x: np.ndarray, target: float, dt: float) -> float:
    return float(np.argmax(np.abs(x) >= 0.9 * abs(target)) + 1) * dt


@pytest.fixture(scope="module")
def sim():
    s = Simulation()
    s.load_world(open_world())
    yield s
    s.close()


@pytest.mark.parametrize(
    ("v", "w"), [(1.0, 0.0), (2.0, 0.0), (0.0, 2.0), (0.0, -4.0), (1.0, 1.0), (1.5, -0.5)]
)
def test_step_response_tracks_command(sim: Simulation, v: float, w: float) -> None:
    r = step_response(sim, v, w, 1.0)
    dt = sim.dt
    steady = r[-20:].mean(axis=0)
    # steady state within 2 % (+ 0.01) of the command, and a calm one
    assert steady[0] == pytest.approx(v, abs=0.02 * abs(v) + 0.01)
    assert steady[1] == pytest.approx(w, abs=0.02 * abs(w) + 0.01)
    assert r[-20:].std(axis=0).max() < 0.02
    # rise to 90 %: the acceleration limit takes 0.9 v / 20 and 0.9 w / 25 seconds; allow the
    # controller's one-step lag and a few steps more, but never faster than the limit
    for k, (target, acc) in enumerate([(v, drive.MAX_ACC_V), (w, drive.MAX_ACC_W)]):
        if target:
            t = rise_time(r[:, k], target, dt)
            assert 0.9 * abs(target) / acc - dt <= t <= 0.9 * abs(target) / acc + 4 * dt


def test_pose_follows_the_arc(sim: Simulation) -> None:
    sim.reset((0.0, -30.0, 0.0), seed=0)
    for _ in range(int(round(sim.physics_hz))):
        sim.command(1.0, 0.5)
        sim.step(sim.dt)
    x, y, yaw = sim.pose()
    # on a circle of radius 2 around (0, -28), the heading ~0.5 rad after 1 s (minus ramp lag)
    assert math.hypot(x, y + 28.0) == pytest.approx(2.0, abs=0.03)
    assert yaw == pytest.approx(0.5, abs=0.05)


@pytest.mark.parametrize("hz", [100.0, 240.0])
def test_other_physics_rates_track_too(hz: float) -> None:
    with Simulation(physics_hz=hz) as s:
        s.load_world(open_world())
        r = step_response(s, 1.0, 1.0, 0.6)
        assert r[-10:].mean(axis=0) == pytest.approx((1.0, 1.0), abs=0.02)


def test_command_timeout_stops_the_robot(sim: Simulation) -> None:
    sim.reset((0.0, -30.0, 0.0), seed=0)
    sim.command(1.0, 0.0)
    sim.step(0.2)
    assert sim.velocity()[0] == pytest.approx(1.0, abs=0.02)
    sim.step(0.5)  # the command expired after 0.25 s
    assert abs(sim.velocity()[0]) < 0.01
