"""A BARN world in pybullet and in the ray caster: which cylinders exist, and the bodies that hold them.

Every obstacle cell of the 30x30 grid and every containment-wall position is a static cylinder
(adp.worlds.geometry).  A cylinder whose eight grid neighbours are all filled is skipped: the
neighbours' discs touch one another (centres 0.15 m = 2 r apart along the ring), so they form a
closed chain around it and any ray or body from outside meets a neighbour first; it can never be
seen nor touched.  The remaining cylinders become static pybullet bodies with exact cylinder
shapes (contact truth; see CylinderPool for why they are reused rather than rebuilt), and the
same centres feed the C ray caster (adp.sim.laser).
"""

from __future__ import annotations

import numpy as np

from adp.sim.bullet import pybullet as p
from adp.worlds import geometry
from adp.worlds.layout import check_grid


def enclosed_cells(grid: np.ndarray) -> np.ndarray:
    """Boolean mask of filled cells whose 8 neighbours are all filled (cells off the grid count empty)."""
    f = np.pad(np.asarray(grid) == 1, 1, constant_values=False)
    inner = f[1:-1, 1:-1].copy()
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                inner &= f[1 + di : f.shape[0] - 1 + di, 1 + dj : f.shape[1] - 1 + dj]
    return inner


def world_circles(grid: np.ndarray, skip_enclosed: bool = True) -> np.ndarray:
    """Centres (n, 2) of every cylinder of the world that can be seen or touched, walls last.

    The grid is checked as a world file's would be (adp.worlds.layout.check_grid: WorldError).
    """
    g = check_grid(np.asarray(grid), "grid")
    if skip_enclosed:
        g = np.where(enclosed_cells(g), 0, g)
    return np.concatenate([geometry.obstacle_centres(g), geometry.wall_centres()])


def create_ground(client: int) -> int:
    """A static ground plane at z = 0; returns its body id."""
    shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
    return int(p.createMultiBody(0, shape, physicsClientId=client))


SLEEP = p.ACTIVATION_STATE_SLEEP | p.ACTIVATION_STATE_DISABLE_WAKEUP
"""Activation state of the static cylinders: Bullet revisits every awake body each step (its
bounding box and broadphase entry, pybullet's change notifications) although a static one never
moves; asleep they are skipped (contacts do not wake a static body), and contacts with them are
computed as before (the robot is awake).  Moving one (place) updates its bounding box all the
same: tests collide with moved cylinders and cast pybullet's rays at them."""


class CylinderPool:
    """Static exact-cylinder bodies (r 0.075, h 1, standing on the ground), reused across worlds.

    pybullet offers no cheap way to hold hundreds of exact cylinders in one body (a compound
    shape keeps at most 16 children, a multibody at most 127 links: measured with pybullet 3.2.7), and creating a body costs
    ~0.2 ms.  So bodies are created once, with batchPositions, when a world needs more than the
    pool holds, and `place` moves them: cylinder i of the world gets body i, and the bodies it
    does not need are parked 10 m below the ground, where no ray and no robot ever goes.
    """

    PARK = (0.0, 0.0, -10.0)

    def __init__(self, client: int) -> None:
        self.client = client
        self.bodies: list[int] = []
        self._shape = p.createCollisionShape(
            p.GEOM_CYLINDER,
            radius=geometry.CYLINDER_RADIUS,
            height=geometry.CYLINDER_HEIGHT,
            physicsClientId=client,
        )
        self.n_active = 0

    def place(self, centres: np.ndarray) -> None:
        """Stand one cylinder on each centre (n, 2); park the rest of the pool."""
        c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
        n, z = len(c), 0.5 * geometry.CYLINDER_HEIGHT
        cl, have = self.client, len(self.bodies)
        for i in range(min(n, have)):
            p.resetBasePositionAndOrientation(
                self.bodies[i], [c[i, 0], c[i, 1], z], [0, 0, 0, 1], physicsClientId=cl
            )
        if n > have:
            extra = [[x, y, z] for x, y in c[have:]]
            # maximal coordinates make each one a static btRigidBody: a fixed-base multibody
            # still costs the dynamics world a visit per step (measured: stepSimulation with
            # the Jackal and 365 cylinders, 115 us as multibodies, 39 us as rigid bodies)
            ids = p.createMultiBody(
                0,
                self._shape,
                basePosition=extra[0],
                batchPositions=extra,
                useMaximalCoordinates=True,
                physicsClientId=cl,
            )
            self.bodies.extend(int(b) for b in ids)
        for b in self.bodies[n : self.n_active]:
            p.resetBasePositionAndOrientation(b, self.PARK, [0, 0, 0, 1], physicsClientId=cl)
        self.n_active = n
        # moved static bodies keep stale broadphase boxes until the next collision pass, and
        # ray tests (and contact queries) read those boxes
        p.performCollisionDetection(physicsClientId=cl)
        for b in self.bodies:
            p.changeDynamics(b, -1, activationState=SLEEP, physicsClientId=cl)
