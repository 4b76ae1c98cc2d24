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
fls_scaled     the FLS with sigma_W / c, Lambda_W c       named_controllers.fls_scale
               (c: the basis-norm ratio)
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
mpc_rti        the same MPC by real-time iteration        mpc_rti.py
               (one SQP step per sample, DAQP)
rl             the safe RL baseline: a PPO-Lagrangian     controllers/rl.py,
               policy, numpy forward pass, shipped        analysis/train_rl.py
               weights controllers/data/rl_<name>.npz
=============  =========================================  ===================================

``pid``, ``lqr`` and ``smc`` compute their gains from the scenario's k1, k2 when configured
(:mod:`heli2dof.analysis.tuning`), so the shipped numbers cannot drift from the procedure.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from .rules import ATVBLF_WIDE

if TYPE_CHECKING:
    from ..scenario.config import Scenario


def _matched_pid(sc: Scenario) -> Scenario:
    from .tuning import matched_pid

    return replace(sc, controller=replace(sc.controller, law="pid"), pid=matched_pid(sc))


def _matched_lqr(sc: Scenario) -> Scenario:
    from .tuning import matched_lqr

    return replace(sc, controller=replace(sc.controller, law="lqr"), lqr=matched_lqr(sc))


#: Sample spacing of the reference along which :func:`fls_scale` averages the basis norms, s.
FLS_SCALE_DT = 0.01


def fls_scale(sc: Scenario) -> float:
    """The basis-norm ratio ``c = mean |H(X)|^2 / mean |xi(X)|^2`` of the scenario's RBF network
    (12) and the FLS (``fls``: 2 memberships per input, 256 rules), along the reference
    (X = [x_d, x_d', x_d, x_d'], every :data:`FLS_SCALE_DT` s over the run).

    Why: where W follows the adaptive law (46) quasi-statically, W ~ phi(X) e2 / (sigma_W M_D),
    and the network term M_D^-1 W^T phi(X) of (45) adds about |phi(X)|^2 / (sigma_W M_D^2) to the
    gain on e2, while W relaxes at the rate Lambda_W sigma_W. The FLS at ``sigma_W / c`` and
    ``Lambda_W c`` (:data:`CONTROLLERS` ``fls_scaled``) therefore has the RBF network's added gain
    and its adaptation rate: each approximator at the strength the other has at the scenario's
    ``sigma_W``, ``Lambda_W``. Computed from the scenario alone; nothing is simulated.
    """
    from ..model.reference import reference_array

    t = np.arange(0.0, sc.duration + 1e-12, FLS_SCALE_DT)
    ref = reference_array(t, sc.reference.vector())
    X = np.column_stack([ref[:, :4], ref[:, :4]])  # [x1, x2, x_d, x_d'] with x on the reference
    h2, xi2 = basis_norms_along(sc.network, X)
    return float(h2.sum() / xi2.sum())


def basis_norms_along(network, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(|H(X)|^2, |xi(X)|^2)`` at each row of ``X`` (8 inputs): the RBF network of ``network``
    (12) and the 256-rule FLS on its centre range."""
    from ..controllers.approximators import fls_basis, fls_width, grid_centres, rbf_basis

    c_rbf, c_fls = network.centres(), grid_centres(2, network.centre_min, network.centre_max)
    var_fls = 2.0 * fls_width(2, network.centre_min, network.centre_max) ** 2
    h, xi = np.empty(c_rbf.shape[0]), np.empty(c_fls.shape[0])
    a, b = np.empty(len(X)), np.empty(len(X))
    for i, x in enumerate(np.ascontiguousarray(X, dtype=float)):
        rbf_basis(x, c_rbf, network.variance, h)
        fls_basis(x, c_fls, var_fls, xi)
        a[i] = h @ h
        b[i] = xi @ xi
    return a, b


def _fls_scaled(sc: Scenario) -> Scenario:
    from ..scenario.files import override

    c = fls_scale(sc)
    return override(sc, {**CONTROLLERS["fls"][0], "network.sigma": sc.network.sigma / c,
                         "network.gain": sc.network.gain * c})


def _matched_smc(sc: Scenario) -> Scenario:
    from .tuning import matched_smc

    return replace(sc, controller=replace(sc.controller, law="smc"), smc=matched_smc(sc))


def _rl(sc: Scenario) -> Scenario:
    from ..controllers.rl import load_policy, shipped_policy_path
    from ..scenario.files import override

    # trained per scenario: without a policy, or with a damaged weights file, one clear line
    # naming the scenario or the file, before any run
    load_policy(shipped_policy_path(sc))
    return override(sc, {"controller.law": "rl"})


#: name -> (overrides, or a function of the scenario; description)
CONTROLLERS: dict[str, tuple] = {
    "proposed": ({}, "the paper's controller, as configured in the scenario"),
    "fls": ({"controller.basis": "fls", "network.nodes": 256},
            "FLS (Wang): 2 Gaussian memberships per input at the ends of [-1, 1], 256 rules, normalised"),
    "fls_scaled": (_fls_scaled, "the FLS with sigma_W / c and Lambda_W c, c = fls_scale(scenario): the basis-norm "
                                "ratio, so that it adds the RBF network's gain at the RBF network's adaptation rate"),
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
    "mpc": ({"controller.law": "mpc", "mpc.method": "ipopt"},
            "nonlinear MPC (CasADi, IPOPT) on the nominal model with the observer's disturbance estimate, soft "
            "constraint, hard saturation; [mpc] table"),
    "mpc_rti": ({"controller.law": "mpc", "mpc.method": "rti"},
                "the same MPC by real-time iteration: one Gauss-Newton SQP step per sample on a condensed QP "
                "(DAQP), an L-infinity slack per axis; [mpc] table"),
    "rl": (_rl,
           "safe RL baseline: PPO-Lagrangian policy trained by 'heli2dof train-rl' (skrl JAX), run by a numpy "
           "forward pass of the shipped weights on the sensed outputs and the reference, 100 Hz, same input box"),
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


def simulate(scenario, *, controller=None, **kwargs):
    """:func:`heli2dof.simulate`: :func:`heli2dof.sim.simulate.simulate`, where ``controller`` may
    also be any name ``heli2dof compare`` accepts.

    Parameters
    ----------
    scenario : Scenario or str
        As for :func:`heli2dof.sim.simulate.simulate`.
    controller : str, callable or object, optional
        A key of :data:`CONTROLLERS` (``"pid"``: the scenario configured as ``compare`` runs it),
        ``"PATH.py:NAME"`` or ``"package.module:NAME"`` (a Python controller, loaded as
        ``--controller`` loads it), or a Python controller class, factory or object.
    **kwargs
        ``progress``, ``chunk_seconds``, ``on_rows`` of :func:`heli2dof.sim.simulate.simulate`.

    Returns
    -------
    SimulationResult
    """
    from ..sim.simulate import simulate as _simulate

    if not isinstance(controller, str):
        return _simulate(scenario, controller=controller, **kwargs)
    from ..errors import RequestError
    from ..sim.limits import check_simulation_request

    sc = check_simulation_request(scenario, **kwargs)
    if ":" in controller:
        from ..controllers.user import load_controller
        from ..sim.simulate import simulate_python

        factory, label = load_controller(controller)
        return simulate_python(sc, factory, name=label, **kwargs)
    if controller not in CONTROLLERS:
        raise RequestError(f"simulate(controller={controller!r}): expected one of {', '.join(CONTROLLERS)}, "
                           "PATH.py:NAME, or a Python controller")
    return _simulate(configure(sc, controller), **kwargs)
