"""The registry: the control laws the loop can run.

:data:`LAWS` maps ``controller.law`` to the controller component (its spec,
:class:`heli2dof.controllers.base.ControllerSpec`). Adding a law is one module with its
compiled law and spec, and one line here. The named configurations that ``heli2dof compare``,
the sweeps and the studies run (``proposed``, ``fls``, ``pid``, ...) are analysis choices and
live in :mod:`heli2dof.analysis.named_controllers`.
"""

from __future__ import annotations

import numpy as np

from ..codes import LAW_NAMES
from .backstepping import SPEC as BACKSTEPPING
from .base import ControllerSpec
from .linear import LQR_SPEC, PID_SPEC, SMC_SPEC, pid_law
from .mpc import MPCController
from .rl import spec as _rl_spec


def mpc_controller(scenario):
    """The MPC of ``mpc.method``: :class:`heli2dof.controllers.mpc.MPCController` (IPOPT) or the
    real-time iteration (:class:`heli2dof.controllers.mpc_rti.RTIController`)."""
    if scenario.mpc.method == "rti":
        from .mpc_rti import RTIController  # imported on use: it needs DAQP (the ``mpc`` extra)

        return RTIController(scenario)
    return MPCController(scenario)


def _no_parameters(sc):
    return np.zeros(1)


#: ``controller.law = "mpc"``: a Python controller (the MPC solves in Python), behind a placeholder
#: compiled law that is never stepped.
MPC_SPEC = ControllerSpec(name="mpc", law=pid_law, signals=(), parameters=_no_parameters, n_states=lambda sc: 0,
                          initial_state=lambda sc, ctx0, p: np.zeros(0), work_size=lambda sc: 1,
                          barrier=lambda sc: False, python=mpc_controller)

#: ``controller.law`` -> controller component.
LAWS: dict[str, ControllerSpec] = {
    "backstepping": BACKSTEPPING,
    "pid": PID_SPEC,
    "lqr": LQR_SPEC,
    "smc": SMC_SPEC,
    "mpc": MPC_SPEC,
    "rl": _rl_spec(),
}

if tuple(LAWS) != LAW_NAMES:  # pragma: no cover - a law added in one place only
    raise ImportError(f"heli2dof.codes.LAW_NAMES {LAW_NAMES} must list the registry's laws {tuple(LAWS)}")
