"""ATVBLF comparison controller: the asymmetric time-varying log-barrier of Tee, Ren and Ge.

K. P. Tee, B. Ren, S. S. Ge, "Control of nonlinear systems with time-varying output
constraints", Automatica 47(11):2511-2516, 2011. On the tracking error ``z`` with bounds
``-k_a(t) < z < k_b(t)`` active for all t >= 0 (here ``k_b = Q_f``, ``k_a = Q_g``)::

    V1 = q/(2p) log(k_b^2p / (k_b^2p - z^2p)) + (1-q)/(2p) log(k_a^2p / (k_a^2p - z^2p)),
    q = 1 for z > 0, else 0

    alpha = x_d' - (k1 + kbar1(t)) z,   kbar1 = sqrt((k_a'/k_a)^2 + (k_b'/k_b)^2 + beta)

Derived here (and tested in tests/test_controllers.py): with ``c = dV1/dz = z^(2p-1) / (k^2p - z^2p)``
(``k = k_b`` or ``k_a`` by the sign of z),::

    V1' = c (z' - z k'/k)  and  V1' <= -k1 z c + c e2   when  x2 = alpha + e2,

because ``kbar1 >= |k'/k|``. The second step is the proposed one's (same network, observer
and DSC filter), with the cross term ``beta e1`` of (45) replaced by ``c``, which cancels
``c e2``.

The order p matters near z = 0: c ~ z^(2p-1) / k^(2p), so for p = 1 the law feeds back
z / k^2 (with k = 0.08 about 150 z), for p = 2 only z^3 / k^4, which is far smaller for
|z| << k: the p = 1 barrier adds a strong linear gain on small errors, the p = 2 barrier acts
only near the bounds.

:func:`atvblf_bound` gives the wide-bound variant, ``k = Q + wide (1 - omega)``.
"""

from __future__ import annotations

import math

from .. import vmath
from .._jit import kernel


@kernel
def atvblf_value(z, k_a, k_b, p):
    """V1 of the asymmetric log barrier (finite only for -k_a < z < k_b).

    Computed as ``-log1p(-(z/k)^2p) / 2p``, equal to ``log(k^2p / (k^2p - z^2p)) / 2p`` but
    without the cancellation that loses most digits for small ``z / k``.
    """
    n = 2.0 * p
    k = k_b if z > 0.0 else k_a
    return -vmath.log1p(-vmath.pow(z / k, n)) / n


@kernel
def atvblf_cross(z, k_a, k_b, p):
    """``c = dV1/dz``: the coefficient of e2 in V1', cancelled by the control law."""
    n = 2.0 * p
    k = k_b if z > 0.0 else k_a
    return vmath.pow(z, n - 1.0) / (vmath.pow(k, n) - vmath.pow(z, n))


@kernel
def atvblf_virtual_control(z, k_a, k_b, ka_dot, kb_dot, k1, beta, xd_dot):
    """alpha = x_d' - (k1 + kbar1) z with kbar1 = sqrt((k_a'/k_a)^2 + (k_b'/k_b)^2 + beta)."""
    kbar = math.sqrt((ka_dot / k_a) ** 2 + (kb_dot / k_b) ** 2 + beta)
    return xd_dot - (k1 + kbar) * z


@kernel
def atvblf_bound(q, q_dot, omega, omega_dot, wide):
    """A bound of the wide-bound ATVBLF variant and its derivative::

        k(t) = Q(t) + wide (1 - omega(t)),   k'(t) = Q'(t) - wide omega'(t)

    Tee, Ren and Ge allow any smooth time-varying bounds; with the time shift omega of (16)
    this instance equals Q on [T_x, T_y] (omega = 1) and is wider by up to ``wide`` outside,
    so that a start with a large error is admissible. ``wide = 0`` is the ATVBLF with the
    bounds Q active from t = 0.
    """
    return q + wide * (1.0 - omega), q_dot - wide * omega_dot
