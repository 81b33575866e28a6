"""The Simulation facade: one pybullet DIRECT client holding a BARN world, the Jackal and its laser.

Construct once per process and reuse across episodes: `load_world(grid)` moves the pooled
cylinder bodies into the new world (about 1 ms once the pool exists), `reset(pose, seed)` puts
the robot back.  Physics runs at `physics_hz` (default 60 Hz, three steps per 20 Hz planner
cycle, with 10 solver iterations; tracking is the same at 50-240 Hz, see tests/test_sim_drive.py
and README "Simulation"); `step(seconds)` advances a whole number of physics steps.  Wall time is split into `physics_ns` (drive, stepSimulation, contact checks) and
`laser_ns` (scans) so benchmarks can attribute it.
"""

from __future__ import annotations

import math
import time

import numpy as np

from adp.errors import ConfigError
from adp.sim import contacts, jackal, world
from adp.sim.bullet import pybullet as p
from adp.sim.drive import DiffDrive
from adp.sim.laser import Laser
from adp.worlds import geometry

START_PERTURB_XY = 0.05
"""Half-width (m) of the uniform perturbation of the start position when `perturb` is set."""
START_PERTURB_YAW = 0.05
"""Half-width (rad) of the uniform perturbation of the start heading when `perturb` is set."""


class Simulation:
    """pybullet world + Jackal + laser behind a small API; see the module docstring."""

    def __init__(self, physics_hz: float = 60.0, solver_iterations: int = 10) -> None:
        if not (math.isfinite(physics_hz) and 10.0 <= physics_hz <= 2000.0):
            raise ConfigError(f"physics_hz must be in [10, 2000], got {physics_hz!r}")
        if not (isinstance(solver_iterations, int) and 1 <= solver_iterations <= 1000):
            raise ConfigError(
                f"solver_iterations must be an int in [1, 1000], got {solver_iterations!r}"
            )
        self.physics_hz = float(physics_hz)
        self.dt = 1.0 / self.physics_hz
        self.client = int(p.connect(p.DIRECT))
        if self.client < 0:
            raise RuntimeError("pybullet could not open a DIRECT client")
        self._closed = False
        c = self.client
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.dt,
            numSolverIterations=solver_iterations,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        self.ground = world.create_ground(c)
        self.robot = jackal.load(c)
        self.drive = DiffDrive()
        self.pool = world.CylinderPool(c)
        self.centres = np.empty((0, 2))
        self.laser: Laser | None = None
        self.rng = np.random.default_rng(0)
        self.collided = False
        self.sim_time = 0.0
        self.physics_ns = 0
        self.laser_ns = 0
        self.physics_steps = 0
        self._pose: tuple[float, float, float] | None = None
        """pose() until the robot next moves (step, reset): it is read several times a cycle."""
        self._wheel_targets: tuple[float, float] | None = None
        """The wheel speeds last sent to the motors of this robot body (None: nothing yet)."""

    # --- world and episode -------------------------------------------------------------------
    def load_world(self, grid: np.ndarray) -> None:
        """Replace the obstacles by those of a 30x30 grid (plus the containment walls)."""
        self._check_open()
        centres = world.world_circles(grid)
        self.pool.place(centres)
        self.centres = centres
        self.laser = Laser(centres)

    def reset(
        self,
        pose: tuple[float, float, float] | None = None,
        seed: int | None = None,
        perturb: bool = False,
    ) -> tuple[float, float, float]:
        """Put the robot at rest at `pose` (default the BARN start); reseed noise; return the pose used.

        With `perturb`, x and y move by U(-0.05, 0.05) m and yaw by U(-0.05, 0.05) rad, drawn
        from the same seeded generator as the laser noise.
        """
        self._check_open()
        x, y, yaw = geometry.START if pose is None else pose
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ValueError(f"reset pose must be finite, got {pose!r}")
        self.rng = np.random.default_rng(seed)
        if perturb:
            dx, dy = self.rng.uniform(-START_PERTURB_XY, START_PERTURB_XY, 2)
            x, y = x + dx, y + dy
            yaw = yaw + self.rng.uniform(-START_PERTURB_YAW, START_PERTURB_YAW)
        c = self.client
        # A fresh robot body rather than a moved one: Bullet keeps contact manifolds (and their
        # warm-start impulses) per body pair, so a moved robot would carry the last episode's
        # contacts into the next and the same seed would not give the same episode.
        p.removeBody(self.robot, physicsClientId=c)
        self.robot = r = jackal.load(c)
        p.resetBasePositionAndOrientation(
            r, [x, y, jackal.BASE_Z], p.getQuaternionFromEuler([0.0, 0.0, yaw]), physicsClientId=c
        )
        self._pose = None
        self._wheel_targets = None
        self.drive.reset()
        self.collided = False
        self.sim_time = 0.0
        return (float(x), float(y), float(yaw))

    # --- acting and sensing ------------------------------------------------------------------
    def command(self, v: float, w: float) -> None:
        """Command linear v (m/s) and angular w (rad/s); held for 0.25 s of simulated time."""
        self.drive.command(v, w)

    def step(self, seconds: float) -> int:
        """Advance round(seconds * physics_hz) physics steps (at least one); return that count."""
        self._check_open()
        if not (math.isfinite(seconds) and seconds > 0.0):
            raise ValueError(f"step seconds must be finite and > 0, got {seconds!r}")
        n = max(1, int(round(seconds * self.physics_hz)))
        c, r, g = self.client, self.robot, self.ground
        self._pose = None  # until the steps are done
        # obstacles far from the base: no contact list to read (see adp.sim.contacts)
        clear = self.laser.index.clear if self.laser is not None else None
        t0 = time.perf_counter_ns()
        pos, orn = p.getBasePositionAndOrientation(r, physicsClientId=c)
        for _ in range(n):
            wheels = self.drive.update(self.dt)
            if wheels != self._wheel_targets:  # the motors keep their targets
                jackal.set_wheel_targets(c, r, *wheels)
                self._wheel_targets = wheels
            jackal.impose_twist(c, r, p.getEulerFromQuaternion(orn)[2])
            # Bullet finds a step's contacts before it moves the bodies: screen the pose the
            # step started from
            x, y = pos[0], pos[1]
            p.stepSimulation(physicsClientId=c)
            pos, orn = p.getBasePositionAndOrientation(r, physicsClientId=c)
            if (
                not self.collided
                and (clear is None or not clear(x, y, contacts.SCREEN_RADIUS))
                and contacts.touching(c, r, g)
            ):
                self.collided = True
        self._pose = (pos[0], pos[1], p.getEulerFromQuaternion(orn)[2])
        self.physics_ns += time.perf_counter_ns() - t0
        self.physics_steps += n
        self.sim_time += n * self.dt
        return n

    def pose(self) -> tuple[float, float, float]:
        """(x, y, yaw) of the base centre in the world frame."""
        self._check_open()
        if self._pose is None:
            pos, orn = p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
            self._pose = (pos[0], pos[1], p.getEulerFromQuaternion(orn)[2])
        return self._pose

    def velocity(self) -> tuple[float, float]:
        """Measured (v, w): base velocity along the heading (m/s) and yaw rate (rad/s)."""
        self._check_open()
        lin, ang = p.getBaseVelocity(self.robot, physicsClientId=self.client)
        yaw = self.pose()[2]
        return (lin[0] * math.cos(yaw) + lin[1] * math.sin(yaw), ang[2])

    def laser_origin(self) -> tuple[float, float, float]:
        """(x, y, heading) of the laser in the world frame."""
        x, y, yaw = self.pose()
        return (
            x + jackal.LASER_OFFSET_X * math.cos(yaw),
            y + jackal.LASER_OFFSET_X * math.sin(yaw),
            yaw,
        )

    def scan(self) -> np.ndarray:
        """A noisy 720-beam scan, float64 (720,), see adp.sim.laser for its conventions."""
        self._check_open()
        if self.laser is None:
            raise RuntimeError("scan() before load_world()")
        t0 = time.perf_counter_ns()
        x, y, h = self.laser_origin()
        out = self.laser.scan(x, y, h, self.rng)
        self.laser_ns += time.perf_counter_ns() - t0
        return out

    def in_collision(self) -> bool:
        """True if the robot has touched anything but the ground in any physics step since reset()."""
        return self.collided

    def timers(self) -> dict[str, int]:
        """Cumulative wall-time counters (ns) and the physics step count."""
        return {
            "physics_ns": self.physics_ns,
            "laser_ns": self.laser_ns,
            "physics_steps": self.physics_steps,
        }

    # --- lifetime ----------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect the pybullet client; idempotent."""
        if not self._closed:
            self._closed = True
            p.disconnect(physicsClientId=self.client)

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may be gone already
            pass

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("Simulation is closed")
