"""gymnasium environments: ``heli2dof/Heli2DOF-v0``, registered when this package is imported.

>>> import gymnasium, heli2dof.envs
>>> env = gymnasium.make("heli2dof/Heli2DOF-v0", scenario="case1_fair")

``gymnasium.make("heli2dof.envs:heli2dof/Heli2DOF-v0")`` imports it on the way;
``import gymnasium, heli2dof`` (gymnasium first) registers it too.
"""

ENV_ID = "heli2dof/Heli2DOF-v0"


def register() -> None:
    """Register :data:`ENV_ID` with gymnasium (idempotent); the environment is imported when made."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="heli2dof.envs.helicopter:Heli2DOFEnv")


def __getattr__(name: str):
    if name == "Heli2DOFEnv":
        from .helicopter import Heli2DOFEnv

        return Heli2DOFEnv
    raise AttributeError(f"module 'heli2dof.envs' has no attribute {name!r}")


__all__ = ["Heli2DOFEnv", "ENV_ID", "register"]

register()
