"""The plant (6)-(7) as CasADi symbols, one classical RK4 step of it, and IPOPT's solve with fallback.

The one symbolic model of the package: the optimal-control bound
(:func:`heli2dof.analysis.feasibility.best_achievable`), the window optimum
(:func:`heli2dof.analysis.convexity.window_optimum`) and both MPCs
(:mod:`heli2dof.controllers.mpc`, :mod:`heli2dof.controllers.mpc_rti`) build their dynamics
here. The dynamics are :func:`heli2dof.model.plant.plant_terms_numpy`: the simulator's formulas
(:func:`heli2dof.model.plant.plant_terms_of`) with numpy's sine and cosine, evaluated on CasADi
symbols (CasADi's numpy mode lets ``numpy`` functions act on them), so there is no second copy
of (6)-(7) to keep in step. CasADi is imported on use.
"""

from __future__ import annotations

import numpy as np

from .plant import plant_terms_numpy


def casadi():
    """The ``casadi`` module with its numpy mode on (numpy functions on CasADi symbols, silently)."""
    import casadi as ca

    try:
        ca.GlobalOptions.setNumpyMode(-1)
    except AttributeError:  # pragma: no cover - older casadi
        pass
    return ca


def dynamics(p: np.ndarray, x, u, d, input_gain: float | None = None):
    """``x' = f(x, u, d)`` of (6)-(7) on CasADi symbols: ``[Theta', Psi', Theta'', Psi'']``.

    Parameters
    ----------
    p : numpy.ndarray
        Plant parameters (``PlantParams.vector()``): the true plant for the bounds, the
        nominal one for the MPCs.
    x, u, d : casadi.SX
        State (4: Theta, Psi, Theta', Psi'), input (2, V), additive disturbance (2, rad/s^2).
    input_gain : float or None
        ``None``: ``B + N u + d`` (the bounds' true plant). A number ``g``: ``B + g (N u) + d``
        (the MPCs' prediction model, ``g = 1 - gain_margin``). The two forms are kept apart
        because they round differently and each result file depends on its own.
    """
    ca = casadi()
    b1, b2, n11, n12, n21, n22 = plant_terms_numpy(p, x[0], x[1], x[2], x[3])
    if input_gain is None:
        return ca.vertcat(x[2], x[3], b1 + n11 * u[0] + n12 * u[1] + d[0], b2 + n21 * u[0] + n22 * u[1] + d[1])
    return ca.vertcat(x[2], x[3], b1 + input_gain * (n11 * u[0] + n12 * u[1]) + d[0],
                      b2 + input_gain * (n21 * u[0] + n22 * u[1]) + d[1])


def rk4(p: np.ndarray, h: float, input_gain: float | None = None, staged: bool = True):
    """One classical RK4 step of length ``h`` of :func:`dynamics` as a CasADi Function ``(x, u, d) -> x+``.

    Parameters
    ----------
    p, input_gain
        As :func:`dynamics`.
    h : float
        Step, s.
    staged : bool
        ``True``: ``d`` has six entries, the disturbance at ``t0``, ``t0 + h/2`` and ``t0 + h``
        (:func:`heli2dof.model.plant.disturbance_stages`: the known ``d(t)`` of the bounds).
        ``False``: ``d`` has two, held over the step (the MPCs' estimate ``D_hat``).

    Returns
    -------
    casadi.Function
        SX function named ``rk4`` of ``x`` (4), ``u`` (2) and ``d`` (6 or 2).
    """
    ca = casadi()
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    if staged:
        d = ca.SX.sym("d", 6)
        d0, dm, d1 = d[0:2], d[2:4], d[4:6]
    else:
        d = ca.SX.sym("d", 2)
        d0 = dm = d1 = d
    k1 = dynamics(p, x, u, d0, input_gain)
    k2 = dynamics(p, x + h / 2 * k1, u, dm, input_gain)
    k3 = dynamics(p, x + h / 2 * k2, u, dm, input_gain)
    k4 = dynamics(p, x + h * k3, u, d1, input_gain)
    return ca.Function("rk4", [x, u, d], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


#: IPOPT's options of the optimal-control bounds (quiet, tight tolerance).
IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 3000,
                 "ipopt.tol": 1e-9}


def solve_opti(opti):
    """``(solution, status)`` of a CasADi Opti problem: ``"solved"``, or IPOPT's return status with its
    last iterate when it did not converge (the fallback: the last iterate is still an admissible
    input's trajectory to report, with its status beside it)."""
    try:
        return opti.solve(), "solved"
    except RuntimeError:
        return opti.debug, str(opti.stats().get("return_status", "failed"))
