"""The registry: the control laws the loop can run, and the named configurations that
``heli2dof compare`` runs.

:data:`LAWS` maps ``controller.law`` to the controller component (its spec,
:class:`heli2dof.controllers.base.ControllerSpec`). Adding a law is one module with its
compiled law and spec, and one line here.

Every controller takes the same scenario (plant, saturation, reference, disturbance,
constraint) and differs only in the keys below. The equations live in their modules:

============  =========================================  ===================================
name          what changes                               equations
============  =========================================  ===================================
proposed      nothing (the scenario's controller)        backstepping.py, (38)-(46)
fls           fuzzy basis instead of the RBF basis       approximators.fuzzy_basis
atvblf        Tee-Ren-Ge log barrier, active for t >= 0  atvblf.py
no_observer   D_hat left out of the law (45)             backstepping.py
no_network    W^T H left out of (45), no adaptation      backstepping.py
no_barrier    plain backstepping on z1                   backstepping.py
commanded     observer (26) sees the commanded u         observer.py
applied       observer (26) sees S(u)                    observer.py
pid           per-axis PID, gravity feed-forward         linear.py (tuned: tuning.py)
lqr           LQR with integral action (control.lqr)     linear.py (tuned: tuning.py)
============  =========================================  ===================================
"""

from __future__ import annotations

from .backstepping import SPEC as BACKSTEPPING
from .base import ControllerSpec
from .linear import LQR_SPEC, PID_SPEC

#: ``controller.law`` -> controller component.
LAWS: dict[str, ControllerSpec] = {
    "backstepping": BACKSTEPPING,
    "pid": PID_SPEC,
    "lqr": LQR_SPEC,
}

CONTROLLERS: dict[str, tuple[dict, str]] = {
    "proposed": ({}, "the paper's controller, as configured in the scenario"),
    "fls": ({"controller.basis": "fuzzy"}, "FLS: normalised fuzzy basis, same rules and centres"),
    "atvblf": ({"controller.barrier": "atvblf"}, "ATVBLF (Tee, Ren, Ge 2011), bounds active for all t"),
    "no_observer": ({"controller.observer": False}, "ablation: without the disturbance observer"),
    "no_network": ({"controller.network": False}, "ablation: without the RBF network"),
    "no_barrier": ({"controller.barrier": "none"}, "ablation: without the barrier (backstepping on z1)"),
    "commanded": ({"controller.do_input": "commanded"}, "observer sees the commanded u (the paper as printed)"),
    "applied": ({"controller.do_input": "applied"}, "observer sees the applied S(u)"),
    "pid": ({"controller.law": "pid"}, "per-axis PID with gravity feed-forward and anti-windup"),
    "lqr": ({"controller.law": "lqr"}, "LQR with integral action on the linearised model"),
}


def configure(scenario, name: str):
    """The scenario with controller ``name`` (a key of :data:`CONTROLLERS`)."""
    from ..errors import ScenarioError
    from ..scenario.files import override

    if name not in CONTROLLERS:
        raise ScenarioError(f"unknown controller {name!r}; expected one of {', '.join(CONTROLLERS)}")
    return override(scenario, CONTROLLERS[name][0]) if CONTROLLERS[name][0] else scenario
