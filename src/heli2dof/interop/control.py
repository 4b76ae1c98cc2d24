"""The helicopter as a python-control ``NonlinearIOSystem``: :func:`plant_nlsys`.

Defined in :mod:`heli2dof.model.control_system` (the LQR law, a layer below this one, linearises
it); this is its public name.
"""

from ..model.control_system import INPUTS, STATES, equilibrium_input, plant_nlsys

__all__ = ["INPUTS", "STATES", "equilibrium_input", "plant_nlsys"]
