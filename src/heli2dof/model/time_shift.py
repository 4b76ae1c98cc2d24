"""Time-shift function omega (16) and the time-varying error bounds Q_f, Q_g.

Reading adopted (NOTES 1.1) of the garbled first branch of (16)::

    omega(t) = exp(-tan(pi (T_x - t) / (2 T_x))^(2m) / (2 mu_1^(2m)))   0 <= t < T_x
    omega(t) = 1                                                        T_x <= t < T_y
    omega(t) = exp(-(t - T_y)^(2m) / (2 mu_2^(2m)))                     t >= T_y

with ``m = 2`` (the order of the system). It gives omega(0) = 0, omega(T_x^-) = 1,
monotone growth on the first branch and decay on the last, and a continuous first
derivative (zero at both ``T_x`` and ``T_y``). With ``T_x = T_y = 0`` only the last
branch applies: omega(0) = 1, decaying within about ``2 mu_2``.
"""

from __future__ import annotations

import math

from .. import vmath
from .._jit import inlined_kernel, kernel

# Layout of the constraint parameter vector (time shift and bounds; heli2dof.layout, re-exported).
from ..layout import (  # noqa: F401
    CON_FREQ, CON_MU1, CON_MU2, CON_ORDER, CON_QF_A1, CON_QF_A2, CON_QF_B1, CON_QF_B2, CON_QG_A1, CON_QG_A2,
    CON_QG_B1, CON_QG_B2, CON_TX, CON_TY, N_CON_PARAMS,
)

#: The order of the helicopter's model (second order per axis): the m of (16), whose exponent is
#: 2m; the default of ``constraint.order``.
SYSTEM_ORDER = 2.0


@kernel
def _powers(r, n):
    """``(r^n, r^(n-1))``, by multiplication for the usual ``n = 4`` (m = 2): pow is slow."""
    if n == 4.0:
        r3 = r * r * r
        return r3 * r, r3
    return vmath.pow(r, n), vmath.pow(r, n - 1.0)


# inlined at numba's level: at LLVM's threshold (3000, heli2dof._jit) this function stayed a call
# inside the lane loops' observation, and a loop with a call is not vectorised. Written with selects
# after the flat part's early return, so that a vectorised loop (where every branch is computed for
# every lane) computes one tan and one exp, not one per branch; with the order m = 2 a constant
# (no pow) the batched observation pass measured 84-120 -> 30-37 ns a run, alone on 16 runs at
# t = 2, 10, 40 s (docs/science/speed.md). Each branch's arithmetic is what it was (tested bit for bit).
@inlined_kernel
def time_shift(t, t_x, t_y, mu_1, mu_2, m):
    """Time-shift function omega(t) of (16) and its time derivative.

    Parameters
    ----------
    t : float
        Time, s (``t >= 0``).
    t_x, t_y : float
        Start and end of the constrained period, ``0 <= t_x <= t_y``.
    mu_1, mu_2 : float
        Rise (before ``t_x``) and decay (after ``t_y``) time scales, ``> 0``.
    m : float
        Order of the system (2 for the helicopter); the exponent is ``2 m``.

    Returns
    -------
    (omega, omega_dot) : tuple of float
    """
    if t_x <= t < t_y:
        return 1.0, 0.0
    n = 2.0 * m
    rising = t < t_x
    # rising: r = tan(a) / mu_1 with a = pi (t_x - t) / (2 t_x); decaying: r = (t - t_y) / mu_2
    tn = vmath.tan(math.pi * (t_x - t) / (2.0 * t_x)) if rising else 0.0
    r = tn / mu_1 if rising else (t - t_y) / mu_2
    rn, rn1 = _powers(r, n)
    w = vmath.exp(-0.5 * rn)
    # d omega/dt = -omega (n/2) r^(n-1) dr/dt; rising: dr/dt = dtan/dt / mu_1 with
    # d/dt tan(a) = -sec^2(a) pi / (2 t_x); decaying: dr/dt = 1 / mu_2
    dw = -w * 0.5 * n * rn1 / (mu_1 if rising else mu_2)
    dw = dw * (-(1.0 + tn * tn) * math.pi / (2.0 * t_x)) if rising else dw
    # at t = 0 tan(pi/2) is finite in floating point; omega is 0 there
    zero = (rising and tn > 1e15) or w == 0.0
    return (0.0, 0.0) if zero else (w, dw)


@kernel
def sinusoidal_bound(t, a, b, freq):
    """A bound ``Q(t) = a + b sin(freq t)`` of Section IV and its derivative."""
    sn, cs = vmath.sincos(freq * t)
    return a + b * sn, b * freq * cs


@kernel
def constraint_bounds(t, con):
    """All four bounds of a constraint vector at ``t``, sharing one sin and one cos:
    ``(Qf1, Qf1', Qf2, Qf2', Qg1, Qg1', Qg2, Qg2')``; the same values as
    :func:`sinusoidal_bound` for each."""
    f = con[CON_FREQ]
    sn, cs = vmath.sincos(f * t)
    cs = cs * f
    return (con[CON_QF_A1] + con[CON_QF_B1] * sn, con[CON_QF_B1] * cs,
            con[CON_QF_A2] + con[CON_QF_B2] * sn, con[CON_QF_B2] * cs,
            con[CON_QG_A1] + con[CON_QG_B1] * sn, con[CON_QG_B1] * cs,
            con[CON_QG_A2] + con[CON_QG_B2] * sn, con[CON_QG_B2] * cs)
