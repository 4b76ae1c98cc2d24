"""A scenario's reference and constraint bounds evaluated on a time grid.

Pure numpy over the model's functions; the feasibility checks, the convexity certificates and
the figures all draw and compare against these same arrays.
"""

from __future__ import annotations

import numpy as np

from ..model.reference import reference
from ..model.time_shift import constraint_bounds, time_shift
from .config import Scenario


def reference_arrays(sc: Scenario, t: np.ndarray) -> np.ndarray:
    """The reference x_d(t) of both axes on the grid ``t``, shape ``(n, 2)`` (eq. (34) of the cases)."""
    ref = sc.reference.vector()
    return np.array([reference(float(ti), ref) for ti in t])


def constraint_arrays(sc: Scenario, t: np.ndarray):
    """``omega(t)`` (n,), ``Q_f(t)`` (n, 2) and ``Q_g(t)`` (n, 2) on the grid: the time-shift
    function (19) and the constraint bounds of (20)."""
    c = sc.constraint
    con = c.vector()
    om = np.array([time_shift(float(ti), c.T_x, c.T_y, c.mu_1, c.mu_2, c.order)[0] for ti in t])
    q = np.array([constraint_bounds(float(ti), con) for ti in t]).reshape(-1, 8)
    return om, q[:, [0, 2]], q[:, [4, 6]]


def constrained_period(scenario: Scenario) -> tuple[float, float] | None:
    """``(T_x, end)``: the constrained period ``[T_x, T_y)`` within the run (``end = min(T_y,
    duration)``; the final state at ``t = duration`` counts when ``duration = T_x``), or None
    when the run has none (``T_y <= T_x``, or ``T_x`` after the run)."""
    c = scenario.constraint
    if not (c.T_x < c.T_y and c.T_x <= scenario.duration):
        return None
    return c.T_x, min(c.T_y, scenario.duration)
