"""adp: Adaptive Dynamics Planning for mobile-robot navigation.

The library: the C planner core (``adp._core``) and its Python wrappers (``adp.planning``),
BARN worlds (``adp.worlds``), the pybullet Jackal simulation (``adp.sim``), the gymnasium
environment (``adp.envs``), and the pieces shared by actors, learner and cluster tooling.
"""

__version__ = "0.1.0"


def _register_envs() -> None:
    import gymnasium

    if "ADPNav-v0" not in gymnasium.registry:
        gymnasium.register(id="ADPNav-v0", entry_point="adp.envs.nav_env:ADPNavEnv")


_register_envs()
