"""Interval bounds on the true plant's accelerations over boxes of states, inputs and disturbances.

:func:`acceleration_bounds` encloses the pitch and yaw accelerations of (4) with (6)-(7) over an
interval of pitch angles and rates, the saturation box and every disturbance bounded by
:data:`heli2dof.model.plant.DISTURBANCE_BOUND`; the reachability certificate
(:mod:`heli2dof.analysis.feasibility`) and the window certificate
(:mod:`heli2dof.analysis.convexity`) both build on it. The arithmetic is floating point without
outward rounding (a numerical certificate, not a proof, as those modules say).
"""

from __future__ import annotations

import math

import numpy as np

from ..model.plant import DISTURBANCE_BOUND
from ..scenario.config import Scenario


def _cos_range(a: float, b: float) -> tuple[float, float]:
    """Exact range of cos on [a, b]."""
    if b - a >= 2 * math.pi:
        return -1.0, 1.0
    lo, hi = min(math.cos(a), math.cos(b)), max(math.cos(a), math.cos(b))
    if math.floor(b / (2 * math.pi)) * 2 * math.pi >= a:
        hi = 1.0
    if math.floor((b - math.pi) / (2 * math.pi)) * 2 * math.pi + math.pi >= a:
        lo = -1.0
    return lo, hi


def _mul(x, y):
    c = (x[0] * y[0], x[0] * y[1], x[1] * y[0], x[1] * y[1])
    return min(c), max(c)


def _add(*xs):
    return sum(x[0] for x in xs), sum(x[1] for x in xs)


def _scale(k, x):
    return (k * x[0], k * x[1]) if k >= 0 else (k * x[1], k * x[0])


def _sq(x):
    if x[0] <= 0 <= x[1]:
        return 0.0, max(x[0] ** 2, x[1] ** 2)
    return min(x[0] ** 2, x[1] ** 2), max(x[0] ** 2, x[1] ** 2)


def acceleration_bounds(sc: Scenario, theta, theta_dot, psi_dot) -> tuple[tuple, tuple]:
    """Interval bounds on the true plant's (pitch, yaw) accelerations, (4) with (6)-(7).

    Over pitch angle ``theta`` and rates in the given intervals, every input in the
    saturation box and every disturbance with ``|d_l| <= max_t |d_l(t)|``.
    """
    p = sc.plant.true
    lo, hi = sc.plant.u_min, sc.plant.u_max
    s1, s2 = (lo[0], hi[0]), (lo[1], hi[1])
    ml2 = p.m_v * p.l_a ** 2
    cos = _cos_range(*theta)
    sincos = _scale(0.5, _cos_range(2 * theta[0] - math.pi / 2, 2 * theta[1] - math.pi / 2))  # sin 2x / 2
    dmax = abs(sc.disturbance.scale) * np.array(DISTURBANCE_BOUND)  # |d1| <= 0.2, |d2| <= 0.2 + 0.1
    jp = p.T_pp + ml2
    num1 = _add(_scale(-p.m_v * p.g_v * p.l_a, cos), _scale(-p.D_pp, theta_dot),
                _scale(-ml2, _mul(_sq(psi_dot), sincos)), _scale(p.L_ff, s1), _scale(p.L_fd, s2))
    a1 = (num1[0] / jp - dmax[0], num1[1] / jp + dmax[0])
    cos2 = _sq(cos)
    jy = (p.T_yy + ml2 * cos2[0], p.T_yy + ml2 * cos2[1])
    num2 = _add(_scale(-p.D_yy, psi_dot), _scale(2 * ml2, _mul(_mul(theta_dot, psi_dot), sincos)),
                _scale(p.L_df, s1), _scale(p.L_dd, s2))
    q = (num2[0] / jy[0], num2[0] / jy[1], num2[1] / jy[0], num2[1] / jy[1])
    a2 = (min(q) - dmax[1], max(q) + dmax[1])
    return a1, a2
