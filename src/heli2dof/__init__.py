"""heli2dof: DO-based RBF-network control of a 2-DOF helicopter (Zhao et al., IEEE TSMC 2025).

The closed loop of the paper (Sections II-III) with the readings documented in the
README, compiled with numba. Start with :func:`simulate` on a :class:`Scenario`.
"""

from .scenario.config import (
    ConfigError, Constraint, Controller, Disturbance, Initial, Network, Observer, Plant,
    PlantUncertainty, Reference, Scenario,
)
from .model.plant import DEFAULT_UNCERTAINTY, PAPER, PlantParameters
from .errors import ScenarioError
from .sim.results import write_run
from .scenario.files import load as load_scenario
from .scenario.files import override, save as save_scenario
from .sim.simulate import InfeasibleInitialCondition, SimulationResult, simulate

__version__ = "0.1.0"

try:  # the gymnasium environment heli2dof/Heli2DOF-v0 (gymnasium is a dependency; be tolerant if absent)
    from .envs import register as _register_env
except ImportError:  # pragma: no cover - depends on the environment
    pass
else:
    _register_env()

__all__ = [
    "Scenario", "Initial", "Plant", "PlantParameters", "PlantUncertainty", "Disturbance", "Reference",
    "Constraint", "Controller", "Observer", "Network", "ConfigError", "simulate", "SimulationResult",
    "InfeasibleInitialCondition", "PAPER", "DEFAULT_UNCERTAINTY", "ScenarioError", "load_scenario",
    "override", "save_scenario", "write_run",
]
