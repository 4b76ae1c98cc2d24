"""The registry: the control laws the loop can run.

:data:`LAWS` maps ``controller.law`` to the controller component (its spec,
:class:`heli2dof.controllers.base.ControllerSpec`). Adding a law is one module with its
compiled law and spec, and one line here. The named configurations that ``heli2dof compare``,
the sweeps and the studies run (``proposed``, ``fls``, ``pid``, ...) are analysis choices and
live in :mod:`heli2dof.analysis.named_controllers`.
"""

from __future__ import annotations

from .backstepping import SPEC as BACKSTEPPING
from .base import ControllerSpec
from .linear import LQR_SPEC, PID_SPEC, SMC_SPEC
from .mpc import spec as _mpc_spec

#: ``controller.law`` -> controller component.
LAWS: dict[str, ControllerSpec] = {
    "backstepping": BACKSTEPPING,
    "pid": PID_SPEC,
    "lqr": LQR_SPEC,
    "smc": SMC_SPEC,
    "mpc": _mpc_spec(),
}
