"""Function approximators: the RBF network of Lemma 1, (11)-(14), and its adaptive law (46).

The network approximates ``M_D P(x, u) = W*^T H(X) + eta(X)`` (19) with input
``X = [x1, x2, x_d, x_d']`` (8 inputs, NOTES 1.8) and weight matrix ``W`` of shape
``(nodes, 2)``. Basis (12)::

    h_q(X) = exp(-||X - c_q||^2 / iota^2)

Reading adopted (NOTES 1.7): "variance 16" is ``iota^2 = 16``; "2^5 nodes with centres
from [-1, 1]^8" is 32 centres ``c_q = v_q (1, ..., 1)`` with ``v_q = linspace(-1, 1, 32)``.
Both are configurable (``nodes``, ``variance``, ``centre_min``, ``centre_max``).
:func:`fls_basis` is the FLS of the comparison (Section IV-B): a standard Wang fuzzy
logic system, see its docstring and :func:`grid_centres`.
"""

from __future__ import annotations

import math

import numpy as np

from .. import vmath
from .._jit import kernel
from ..codes import INPUT_DIM, diagonal_centres  # noqa: F401 - re-exported: the network's input and centres


@kernel
def rbf_basis(x, centres, variance, h):
    """Gaussian basis vector H(X) of (12), written into ``h`` (length ``nodes``)."""
    nodes, dim = centres.shape
    for q in range(nodes):
        acc = 0.0
        for i in range(dim):
            d = x[i] - centres[q, i]
            acc += d * d
        h[q] = vmath.exp(-acc / variance)


@kernel
def rbf_basis_diagonal(x, centres, v0, dv, ratio, variance, h):
    """H(X) of (12) for the paper's layout, collinear equally spaced centres
    ``c_q = (v0 + q dv) (1, ..., 1)`` (NOTES 1.7), with two exponentials instead of ``nodes``.

    With ``A = ||X||^2``, ``S = sum_i X_i`` and ``D = dim``, the exponent of ``h_q`` is
    ``E_q = -(A - 2 v_q S + D v_q^2) / iota^2``, quadratic in ``q``, so the ratios
    ``r_q = h_(q+1) / h_q`` form a geometric sequence::

        h_0 = exp(E_0),  r_0 = exp((2 dv S - D dv (2 v0 + dv)) / iota^2),
        h_(q+1) = h_q r_q,  r_(q+1) = r_q * ratio,  ratio = exp(-2 D dv^2 / iota^2).

    ``E_q`` is concave in ``q``, so it is smallest at the two ends; where an end or
    ``log r_0`` is beyond -600 or +600 (underflow or overflow would lose the product) the
    direct form :func:`rbf_basis` is used. Tested against it in tests/test_components.py.
    """
    nodes, dim = centres.shape
    a = 0.0
    s = 0.0
    for i in range(dim):
        a += x[i] * x[i]
        s += x[i]
    v_end = v0 + (nodes - 1) * dv
    e0 = -(a - 2.0 * v0 * s + dim * v0 * v0) / variance
    e_end = -(a - 2.0 * v_end * s + dim * v_end * v_end) / variance
    lr = (2.0 * dv * s - dim * dv * (2.0 * v0 + dv)) / variance
    if e0 < -600.0 or e_end < -600.0 or abs(lr) > 600.0:
        rbf_basis(x, centres, variance, h)
        return
    hq = vmath.exp(e0)
    r = vmath.exp(lr)
    for q in range(nodes):
        h[q] = hq
        hq *= r
        r *= ratio


def grid_centres(per_input: int, low: float = -1.0, high: float = 1.0, dim: int = INPUT_DIM) -> np.ndarray:
    """Rule centres of a grid fuzzy logic system: every combination of ``per_input`` membership
    centres ``linspace(low, high, per_input)`` on each of ``dim`` inputs; shape ``(per_input**dim, dim)``.

    Rule ``q`` uses, on input ``i``, the membership whose index is digit ``i`` of ``q`` in base
    ``per_input`` (input 0 the least significant).
    """
    if per_input < 2:
        raise ValueError(f"a grid FLS needs >= 2 membership functions per input, got {per_input}")
    v = np.linspace(low, high, per_input)
    q = np.arange(per_input ** dim)
    idx = (q[:, None] // per_input ** np.arange(dim)[None, :]) % per_input
    return np.ascontiguousarray(v[idx])


def fls_width(per_input: int, low: float = -1.0, high: float = 1.0) -> float:
    """Standard deviation of each FLS membership function: half the spacing of its centres."""
    return (high - low) / (2.0 * (per_input - 1))


@kernel
def fls_basis(x, centres, variance, h):
    """Normalised firing strengths of a Wang fuzzy logic system, written into ``h``.

    Rule q has the Gaussian membership ``mu_qi(x_i) = exp(-(x_i - c_qi)^2 / variance)`` on every
    input i (``variance = 2 s^2``, s from :func:`fls_width`); its firing strength is the product
    ``prod_i mu_qi(x_i)`` and the basis is the firing strength divided by the sum over all rules,
    so the centre-average defuzzifier is ``W^T h`` (Wang, "Adaptive Fuzzy Systems and Control",
    1994). The product is formed as ``exp(-sum_i (x_i - c_qi)^2 / variance)``, shifted by the
    smallest exponent before normalising, which leaves the ratio unchanged and keeps the sum
    >= 1 however far x is from every centre.
    """
    nodes, dim = centres.shape
    dmin = math.inf
    for q in range(nodes):
        acc = 0.0
        for i in range(dim):
            d = x[i] - centres[q, i]
            acc += d * d
        h[q] = acc
        if acc < dmin:
            dmin = acc
    s = 0.0
    for q in range(nodes):
        h[q] = vmath.exp(-(h[q] - dmin) / variance)
        s += h[q]
    for q in range(nodes):
        h[q] /= s


@kernel
def network_output(w, h):
    """``W^T H`` for a weight matrix stored row-major as ``w[2 q + l]``; returns two values."""
    o1 = 0.0
    o2 = 0.0
    for q in range(h.shape[0]):
        o1 += w[2 * q] * h[q]
        o2 += w[2 * q + 1] * h[q]
    return o1, o2


@kernel
def weight_update(h, w, e2_1, e2_2, md_1, md_2, gain, sigma, dw):
    """Adaptive law (46), ``W' = Lambda_W (H e2^T M_D^-1 - sigma_W W)``, into ``dw``.

    ``Lambda_W = gain * I`` and ``M_D = diag(md_1, md_2)`` as in Section IV.
    """
    g1 = e2_1 / md_1
    g2 = e2_2 / md_2
    for q in range(h.shape[0]):
        dw[2 * q] = gain * (h[q] * g1 - sigma * w[2 * q])
        dw[2 * q + 1] = gain * (h[q] * g2 - sigma * w[2 * q + 1])


@kernel
def weight_norm(w):
    """Frobenius norm ||W|| of the flattened weight matrix."""
    acc = 0.0
    for i in range(w.shape[0]):
        acc += w[i] * w[i]
    return math.sqrt(acc)
