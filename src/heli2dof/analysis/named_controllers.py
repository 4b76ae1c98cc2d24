"""The named controller configurations that ``heli2dof compare``, the sweeps and the studies run.

Every controller takes the same scenario (plant, saturation, reference, disturbance,
constraint) and differs only in the keys below. The equations live in the modules of
:mod:`heli2dof.controllers`:

=============  =========================================  ===================================
name           what changes                               equations
=============  =========================================  ===================================
proposed       nothing (the scenario's controller)        backstepping.py, (38)-(46)
fls            Wang FLS, 2 memberships per input, 256     approximators.fls_basis
               rules, instead of the RBF network
atvblf         Tee-Ren-Ge log barrier (p = 1), bounds     atvblf.py
               Q active for t >= 0
atvblf_p2      the same with p = 2                        atvblf.py
atvblf_wide    bounds Q + wide (1 - omega(t)), p = 1      atvblf.atvblf_bound
atvblf_wide_p2 the same with p = 2                        atvblf.atvblf_bound
no_observer    D_hat left out of the law (45)             backstepping.py
no_network     W^T H left out of (45), no adaptation      backstepping.py
no_barrier     plain backstepping on z1                   backstepping.py
commanded      observer (26) sees the commanded u         observer.py
applied        observer (26) sees S(u)                    observer.py
pid            per-axis PID at the proposed bandwidth     linear.py, analysis.tuning.matched_pid
lqr            LQR (control.lqr) at the same bandwidth    linear.py, analysis.tuning.matched_lqr
pid_trained    PID with the scenario's [pid] gains        linear.py, analysis.tuning
lqr_trained    LQR with the scenario's [lqr] weights      linear.py, analysis.tuning
smc            sliding mode on the nominal model, double  linear.py, analysis.tuning.matched_smc
               pole at the proposed bandwidth
smc_trained    sliding mode with the scenario's [smc]     linear.py, analysis.tuning
mpc            nonlinear MPC (CasADi, IPOPT), [mpc] table mpc.py
=============  =========================================  ===================================

``pid``, ``lqr`` and ``smc`` compute their gains from the scenario's k1, k2 when configured
(:mod:`heli2dof.analysis.tuning`), so the shipped numbers cannot drift from the procedure.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from .rules import ATVBLF_WIDE

if TYPE_CHECKING:
    from ..scenario.config import Scenario


def _matched_pid(sc: Scenario) -> Scenario:
    from .tuning import matched_pid

    return replace(sc, controller=replace(sc.controller, law="pid"), pid=matched_pid(sc))


def _matched_lqr(sc: Scenario) -> Scenario:
    from .tuning import matched_lqr

    return replace(sc, controller=replace(sc.controller, law="lqr"), lqr=matched_lqr(sc))


def _matched_smc(sc: Scenario) -> Scenario:
    from .tuning import matched_smc

    return replace(sc, controller=replace(sc.controller, law="smc"), smc=matched_smc(sc))


#: name -> (overrides, or a function of the scenario; description)
CONTROLLERS: dict[str, tuple] = {
    "proposed": ({}, "the paper's controller, as configured in the scenario"),
    "fls": ({"controller.basis": "fls", "network.nodes": 256},
            "FLS (Wang): 2 Gaussian memberships per input at the ends of [-1, 1], 256 rules, normalised"),
    "atvblf": ({"controller.barrier": "atvblf"}, "ATVBLF (Tee, Ren, Ge 2011), p = 1, bounds Q active for all t"),
    "atvblf_p2": ({"controller.barrier": "atvblf", "controller.atvblf_p": 2.0}, "ATVBLF with p = 2"),
    "atvblf_wide": ({"controller.barrier": "atvblf", "controller.atvblf_wide": ATVBLF_WIDE},
                    f"ATVBLF, p = 1, bounds Q + {ATVBLF_WIDE:g} (1 - omega(t)): wide outside [T_x, T_y]"),
    "atvblf_wide_p2": ({"controller.barrier": "atvblf", "controller.atvblf_wide": ATVBLF_WIDE,
                        "controller.atvblf_p": 2.0}, "wide-bound ATVBLF with p = 2"),
    "no_observer": ({"controller.observer": False}, "ablation: without the disturbance observer"),
    "no_network": ({"controller.network": False}, "ablation: without the RBF network"),
    "no_barrier": ({"controller.barrier": "none"}, "ablation: without the barrier (backstepping on z1)"),
    "commanded": ({"controller.do_input": "commanded"}, "observer sees the commanded u (the paper as printed)"),
    "applied": ({"controller.do_input": "applied"}, "observer sees the applied S(u)"),
    "pid": (_matched_pid, "per-axis PID, triple pole at the proposed controller's bandwidth max(k1, k2)"),
    "lqr": (_matched_lqr, "LQR with integral action, weights scaled to the same bandwidth"),
    "pid_trained": ({"controller.law": "pid"}, "per-axis PID with the trained gains of the scenario's [pid]"),
    "lqr_trained": ({"controller.law": "lqr"}, "LQR with the trained weights of the scenario's [lqr]"),
    "smc": (_matched_smc, "sliding mode on the nominal model (s = e' + lam e, boundary layer, computed torque), "
                          "double pole at the proposed controller's bandwidth"),
    "smc_trained": ({"controller.law": "smc"}, "sliding mode with the trained gains of the scenario's [smc]"),
    "mpc": ({"controller.law": "mpc"}, "nonlinear MPC (CasADi, IPOPT) on the nominal model with the observer's "
                                        "disturbance estimate, soft constraint, hard saturation; [mpc] table"),
}


def configure(scenario: Scenario, name: str) -> Scenario:
    """The scenario with controller ``name`` (a key of :data:`CONTROLLERS`)."""
    from ..errors import ScenarioError
    from ..scenario.files import override

    if name not in CONTROLLERS:
        raise ScenarioError(f"unknown controller {name!r}; expected one of {', '.join(CONTROLLERS)}")
    how = CONTROLLERS[name][0]
    if callable(how):
        return how(scenario)
    return override(scenario, how) if how else scenario
