"""Simulation layer: the pybullet BARN world, the Jackal and its drive, the laser, contacts,
and the robot-side navigation loop that runs in it."""

from adp.sim.simulation import Simulation

__all__ = ["Simulation"]
