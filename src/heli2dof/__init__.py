"""heli2dof: DO-based RBF-network control of a 2-DOF helicopter (Zhao et al., IEEE TSMC 2025).

The closed loop of the paper (Sections II-III) with the readings documented in the
README, compiled with numba. Start with :func:`simulate` on a :class:`Scenario`.

The names below are imported on first use (PEP 562): ``import heli2dof`` itself loads
neither numpy nor numba, so the command line can turn a Ctrl-C during those imports into
its one-line message and exit status 130, and ``heli2dof --version`` answers at once.
"""

from __future__ import annotations

import importlib
import sys

from .version import __version__

# public name -> (module, attribute)
_PUBLIC = {
    **{name: (".scenario.config", name) for name in (
        "ConfigError", "Constraint", "Controller", "Disturbance", "Initial", "Network", "Observer", "Plant",
        "PlantUncertainty", "Reference", "Scenario")},
    "DEFAULT_UNCERTAINTY": (".model.plant", "DEFAULT_UNCERTAINTY"),
    "PAPER": (".model.plant", "PAPER"),
    "PlantParameters": (".model.plant", "PlantParameters"),
    "ScenarioError": (".errors", "ScenarioError"),
    "InfeasibleInitialCondition": (".errors", "InfeasibleInitialCondition"),
    "write_run": (".sim.results", "write_run"),
    "load_scenario": (".scenario.files", "load"),
    "override": (".scenario.files", "override"),
    "save_scenario": (".scenario.files", "save"),
    "SimulationResult": (".sim.simulate", "SimulationResult"),
    "simulate": (".analysis.named_controllers", "simulate"),  # also takes the names compare accepts
}


def __getattr__(name: str):
    try:
        module, attr = _PUBLIC[name]
    except KeyError:
        raise AttributeError(f"module 'heli2dof' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module, __name__), attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *_PUBLIC])


# The gymnasium environment heli2dof/Heli2DOF-v0 is registered by ``import heli2dof.envs``; here
# only when gymnasium is loaded already (``import gymnasium, heli2dof``), where registering costs
# nothing: ``import heli2dof`` alone loads neither gymnasium nor numpy nor numba.
if "gymnasium" in sys.modules:
    from .envs import register as _register_env

    _register_env()

__all__ = [
    "Scenario", "Initial", "Plant", "PlantParameters", "PlantUncertainty", "Disturbance", "Reference",
    "Constraint", "Controller", "Observer", "Network", "ConfigError", "simulate", "SimulationResult",
    "InfeasibleInitialCondition", "PAPER", "DEFAULT_UNCERTAINTY", "ScenarioError", "load_scenario",
    "override", "save_scenario", "write_run",
]
