"""Desired trajectory x_d of Section IV with analytic first and second derivatives.

For both axes, with ``s(t) = A (tanh(k (t - T_x)) + tanh(k (t - T_y)))``::

    Theta_d = s(t) sin t + b cos t
    Psi_d   = s(t) cos t + b sin t

The paper prints ``A = 0.5``, ``b = 0.3`` and steepness ``k = 5``; all three are
parameters (NOTES 2: keep the 5 as ``steepness``). The reference's ``T_x``, ``T_y``
are those of the constraint in every case of the paper, but kept separate here so a
variant can move the reference transition without moving the constraint window.
"""

from __future__ import annotations

import numpy as np

from .. import vmath
from .._jit import kernel

# Layout of the reference parameter vector (heli2dof.layout; re-exported).
from ..layout import N_REF_PARAMS, REF_AMPLITUDE, REF_OFFSET, REF_STEEPNESS, REF_TX, REF_TY  # noqa: F401


@kernel
def _switch(t, t_x, t_y, k, a):
    """``s = a (tanh(k(t-T_x)) + tanh(k(t-T_y)))`` and its first two derivatives."""
    t1 = vmath.tanh(k * (t - t_x))
    t2 = vmath.tanh(k * (t - t_y))
    q1 = 1.0 - t1 * t1
    q2 = 1.0 - t2 * t2
    s = a * (t1 + t2)
    ds = a * k * (q1 + q2)
    dds = -2.0 * a * k * k * (t1 * q1 + t2 * q2)
    return s, ds, dds


@kernel
def reference(t, p):
    """x_d, its derivative and second derivative at time ``t``.

    Returns ``(th, ps, th_d, ps_d, th_dd, ps_dd)``: pitch and yaw reference, their
    velocities and accelerations (Section IV, Assumption 1).
    """
    s, ds, dds = _switch(t, p[REF_TX], p[REF_TY], p[REF_STEEPNESS], p[REF_AMPLITUDE])
    b = p[REF_OFFSET]
    sn, cs = vmath.sincos(t)
    th = s * sn + b * cs
    ps = s * cs + b * sn
    th_d = ds * sn + s * cs - b * sn
    ps_d = ds * cs - s * sn + b * cs
    th_dd = dds * sn + 2.0 * ds * cs - s * sn - b * cs
    ps_dd = dds * cs - 2.0 * ds * sn - s * cs - b * sn
    return th, ps, th_d, ps_d, th_dd, ps_dd


def reference_array(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Vectorised :func:`reference`: an array of shape ``(len(t), 6)``."""
    return np.array([reference(float(ti), p) for ti in np.asarray(t, dtype=float)]).reshape(-1, 6)
