"""adp: Adaptive Dynamics Planning for mobile-robot navigation.

The library: the C planner core (``adp._core``) and its Python wrappers (``adp.planning``),
BARN worlds (``adp.worlds``), the pybullet Jackal simulation (``adp.sim``), the gymnasium
environment (``adp.envs``), and the pieces shared by actors, learner and cluster tooling.
"""

__version__ = "0.1.0"
