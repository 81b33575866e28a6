"""Simulation layer: the pybullet BARN world, the Jackal and its drive, the laser, contacts."""

from adp.sim.simulation import Simulation

__all__ = ["Simulation"]
