"""The compiled laws batched: N runs of one law advanced together, the run index innermost.

Every array is ``(fields, N)`` in C order, run ``r`` in column ``r``: ``ctx[C_*, r]``,
``p[P_*, r]``, ``xc``, ``dxc``, ``sig``, ``work``. A batched law has the signature
:data:`LANES_LAW_SIGNATURE`::

    law_lanes(ctx, p, xc, dxc, sig, work, ev, n)

and writes, for each run ``r < n``, what the one-run law (:mod:`heli2dof.controllers.base`)
writes, and its event code into ``ev[r]``.

How the arithmetic is shared with the one-run law: a loop over ``r`` calls the one-run law's
own code on row ``r`` of the transposed arrays (``ctx.T[r]`` is run r's ``ctx``, a strided
view), which numba inlines and LLVM vectorises across runs; a loop over a column slice
``ctx[:, r]`` is not vectorised (measured, /tmp/ens in the issue 23 work: 8.5 ns against 2.1
ns per run for the barrier partials). Loops over the network's nodes are written here with the
node outer and the run inner, as the same operations in the same order as
:mod:`heli2dof.controllers.approximators`, so that a batched run computes the same numbers as a
run alone (tested bit for bit in tests/test_ensemble.py). The runs of a batch share the law's
structure (:func:`heli2dof.sim.ensemble.batch_key`), so the branches on ``p[P_BASIS]``,
``p[P_BARRIER]``, ... go the same way in every column and are read from column 0.
"""

from __future__ import annotations

import math

from numba import njit, types

from .._jit import OPTIONS, fixed_width, inlined_kernel
from ..layout import (
    BW_DIRECT, BW_DMIN, BW_G1, BW_G2, BW_H, BW_HQ, BW_RQ, BW_SUM, BW_WH1, BW_WH2, BW_X, C_RECORD, G_E21, G_E22, G_WNORM,
    LANE_STRUCTURE, N_AXES, NET_DIM, P_BASIS, P_CENTRES, P_DV, P_GAIN_W, P_MD1, P_MD2, P_NODES, P_RATIO, P_SIGMA_W,
    P_BARRIER, P_USE_NETWORK, P_V0, P_VARIANCE, W_PITCH, W_YAW, XC_W,
)
from ..codes import BARRIER_CODES
from ..vmath import exp  # the exp of controllers.approximators: the same bits as a run alone
from .backstepping import domain_event, law_back, law_front_with
from .linear import lqr_law, pid_law, smc_law

_A2 = types.float64[:, ::1]
#: numba signature of every batched law (see the module docstring).
LANES_LAW_SIGNATURE = types.void(_A2, _A2, _A2, _A2, _A2, _A2, types.int64[::1], types.int64)

#: The diagonal basis falls back to the direct form beyond these exponents (as
#: :func:`heli2dof.controllers.approximators.rbf_basis_diagonal`).
_EXPONENT_LIMIT = 600.0

#: The barriers' codes as floats (``p[P_BARRIER]``), the compile-time constants of the batched law.
BARRIER_TIME_SHIFT = float(BARRIER_CODES["time_shift"])
BARRIER_ATVBLF = float(BARRIER_CODES["atvblf"])
BARRIER_NONE = float(BARRIER_CODES["none"])


@inlined_kernel
def _diagonal_start(p, work, nodes, n):
    """Per run: ``h_0 = exp(E_0)`` and ``r_0`` of the diagonal basis into ``BW_HQ`` / ``BW_RQ``, and
    whether the run needs the direct form (``BW_DIRECT``)."""
    dim = NET_DIM
    for r in range(n):
        a = 0.0
        s = 0.0
        for i in range(NET_DIM):
            x = work[BW_X + i, r]
            a += x * x
            s += x
        v0 = p[P_V0, r]
        dv = p[P_DV, r]
        variance = p[P_VARIANCE, r]
        v_end = v0 + (nodes - 1) * dv
        e0 = -(a - 2.0 * v0 * s + dim * v0 * v0) / variance
        e_end = -(a - 2.0 * v_end * s + dim * v_end * v_end) / variance
        lr = (2.0 * dv * s - dim * dv * (2.0 * v0 + dv)) / variance
        direct = e0 < -_EXPONENT_LIMIT or e_end < -_EXPONENT_LIMIT or abs(lr) > _EXPONENT_LIMIT
        work[BW_DIRECT, r] = 1.0 if direct else 0.0
        work[BW_HQ, r] = exp(e0)
        work[BW_RQ, r] = exp(lr)


@inlined_kernel
def _direct_rbf(p, work, nodes, r):
    """The direct form of (12) for run ``r`` alone (:func:`~heli2dof.controllers.approximators.rbf_basis`)."""
    variance = p[P_VARIANCE, r]
    for q in range(nodes):
        acc = 0.0
        for i in range(NET_DIM):
            d = work[BW_X + i, r] - p[P_CENTRES + q * NET_DIM + i, r]
            acc += d * d
        work[BW_H + q, r] = exp(-acc / variance)


@inlined_kernel
def _node_terms(p, xc, dxc, work, q, r, h):
    """Node ``q``'s terms for run ``r`` given its ``h = h_q``: its share of W^T H added into
    ``BW_WH*`` (:func:`~heli2dof.controllers.approximators.network_output`) and its row of the
    adaptive law (46) into ``dxc`` (:func:`~heli2dof.controllers.approximators.weight_update`,
    with ``e2_i / M_Di`` from ``BW_G*``)."""
    w1 = xc[XC_W + N_AXES * q + W_PITCH, r]
    w2 = xc[XC_W + N_AXES * q + W_YAW, r]
    work[BW_WH1, r] += w1 * h
    work[BW_WH2, r] += w2 * h
    gain = p[P_GAIN_W, r]
    sigma = p[P_SIGMA_W, r]
    dxc[XC_W + N_AXES * q + W_PITCH, r] = gain * (h * work[BW_G1, r] - sigma * w1)
    dxc[XC_W + N_AXES * q + W_YAW, r] = gain * (h * work[BW_G2, r] - sigma * w2)


@inlined_kernel
def rbf_diagonal_network_lanes(p, xc, dxc, work, nodes, n):
    """H(X) of (12) with the paper's diagonal centres, W^T H and the adaptive law (46) for every run,
    in one pass over the nodes (:func:`~heli2dof.controllers.approximators.rbf_basis_diagonal`'s
    recurrence, then :func:`~heli2dof.controllers.approximators.network_output` and
    :func:`~heli2dof.controllers.approximators.weight_update`, each term in the same order as alone).

    h_q is used where it is made and not stored: every row this loop touches in ``work`` is a
    constant, so that LLVM can prove the runs' columns independent and vectorise it (with the row
    ``BW_H + q`` stored, it could not: measured, the network took 82 ns a run). A run whose basis
    needs the direct form (``BW_DIRECT``, rare) is computed again alone afterwards."""
    _diagonal_start(p, work, nodes, n)
    for q in range(nodes):
        for r in range(n):
            hq = work[BW_HQ, r]
            rq = work[BW_RQ, r]
            work[BW_HQ, r] = hq * rq
            work[BW_RQ, r] = rq * p[P_RATIO, r]
            _node_terms(p, xc, dxc, work, q, r, hq)
    for r in range(n):
        if work[BW_DIRECT, r] != 0.0:  # rare: a run far outside the centres
            _direct_rbf(p, work, nodes, r)
            work[BW_WH1, r] = 0.0
            work[BW_WH2, r] = 0.0
            _output_and_update(p, xc, dxc, work, nodes, r, r + 1)


@inlined_kernel
def _output_and_update(p, xc, dxc, work, nodes, r0, r1):
    """W^T H into ``BW_WH*`` (added to what is there) and the adaptive law (46) into ``dxc`` for the
    runs ``r0 <= r < r1``, from H(X) in ``work[BW_H:]``."""
    for q in range(nodes):
        for r in range(r0, r1):
            _node_terms(p, xc, dxc, work, q, r, work[BW_H + q, r])


@inlined_kernel
def _weight_norms(xc, sig, nodes, n):
    """:func:`~heli2dof.controllers.approximators.weight_norm` of every run into ``sig[G_WNORM]``,
    the squares summed in its order, the weight outer and the run inner (a loop over runs calling
    it on a slice of the run's column stays scalar: 43 ns a run on a recorded step)."""
    for r in range(n):
        sig[G_WNORM, r] = 0.0
    for i in range(N_AXES * nodes):
        for r in range(n):
            sig[G_WNORM, r] += xc[XC_W + i, r] * xc[XC_W + i, r]
    for r in range(n):
        sig[G_WNORM, r] = math.sqrt(sig[G_WNORM, r])


@inlined_kernel
def fls_lanes(p, work, nodes, n):
    """The Wang FLS basis for every run (:func:`~heli2dof.controllers.approximators.fls_basis`, the
    same operations in the same order)."""
    for r in range(n):
        work[BW_DMIN, r] = math.inf
        work[BW_SUM, r] = 0.0
    for q in range(nodes):
        for r in range(n):
            acc = 0.0
            for i in range(NET_DIM):
                d = work[BW_X + i, r] - p[P_CENTRES + q * NET_DIM + i, r]
                acc += d * d
            work[BW_H + q, r] = acc
            if acc < work[BW_DMIN, r]:
                work[BW_DMIN, r] = acc
    for q in range(nodes):
        for r in range(n):
            hq = exp(-(work[BW_H + q, r] - work[BW_DMIN, r]) / p[P_VARIANCE, r])
            work[BW_H + q, r] = hq
            work[BW_SUM, r] += hq
    for q in range(nodes):
        for r in range(n):
            work[BW_H + q, r] /= work[BW_SUM, r]


@inlined_kernel
def network_lanes(p, xc, dxc, sig, work, n):
    """:func:`heli2dof.controllers.backstepping.law_network` for every run: the basis, W^T H and
    the adaptive law (46)."""
    nodes = int(p[P_NODES, LANE_STRUCTURE])
    if p[P_USE_NETWORK, LANE_STRUCTURE] == 0.0:
        for r in range(n):
            work[BW_WH1, r] = 0.0
            work[BW_WH2, r] = 0.0
        for j in range(N_AXES * nodes):
            for r in range(n):
                dxc[XC_W + j, r] = 0.0
        return
    for r in range(n):
        work[BW_WH1, r] = 0.0
        work[BW_WH2, r] = 0.0
        work[BW_G1, r] = sig[G_E21, r] / p[P_MD1, r]  # once per run, as weight_update does
        work[BW_G2, r] = sig[G_E22, r] / p[P_MD2, r]
    if p[P_BASIS, LANE_STRUCTURE] == 0.0:
        rbf_diagonal_network_lanes(p, xc, dxc, work, nodes, n)
    else:
        fls_lanes(p, work, nodes, n)
        _output_and_update(p, xc, dxc, work, nodes, 0, n)


@njit(LANES_LAW_SIGNATURE, **OPTIONS)
def backstepping_lanes(ctx, p, xc, dxc, sig, work, ev, n):
    """:func:`heli2dof.controllers.backstepping.backstepping_law` for ``n`` runs. A run outside its
    barrier's domain gets its event (and amount) as alone; the rest of its column is computed but
    not used (the loop stops that run)."""
    ct, pt, xt, dxt, st, wt = fixed_width(ctx).T, fixed_width(p).T, fixed_width(xc).T, fixed_width(dxc).T, fixed_width(sig).T, fixed_width(work).T
    for r in range(n):
        ev[r] = domain_event(ct[r], pt[r], st[r])
    bar = p[P_BARRIER, LANE_STRUCTURE]
    if bar == BARRIER_TIME_SHIFT:  # each barrier with its code a constant (law_front_with)
        for r in range(n):
            law_front_with(ct[r], pt[r], xt[r], st[r], wt[r], BARRIER_TIME_SHIFT)
    elif bar == BARRIER_ATVBLF:
        for r in range(n):
            law_front_with(ct[r], pt[r], xt[r], st[r], wt[r], BARRIER_ATVBLF)
    else:
        for r in range(n):
            law_front_with(ct[r], pt[r], xt[r], st[r], wt[r], BARRIER_NONE)
    network_lanes(fixed_width(p), fixed_width(xc), fixed_width(dxc), fixed_width(sig), fixed_width(work), n)
    for r in range(n):
        law_back(ct[r], pt[r], xt[r], dxt[r], st[r], wt[r])
    if ctx[C_RECORD, LANE_STRUCTURE] != 0.0:
        _weight_norms(fixed_width(xc), fixed_width(sig), int(p[P_NODES, LANE_STRUCTURE]), n)


_pid_one = inlined_kernel(pid_law.py_func)
_lqr_one = inlined_kernel(lqr_law.py_func)
_smc_one = inlined_kernel(smc_law.py_func)


@njit(LANES_LAW_SIGNATURE, **OPTIONS)
def pid_lanes(ctx, p, xc, dxc, sig, work, ev, n):
    """:func:`heli2dof.controllers.linear.pid_law` for ``n`` runs."""
    ct, pt, xt, dxt, st, wt = fixed_width(ctx).T, fixed_width(p).T, fixed_width(xc).T, fixed_width(dxc).T, fixed_width(sig).T, fixed_width(work).T
    for r in range(n):
        ev[r] = _pid_one(ct[r], pt[r], xt[r], dxt[r], st[r], wt[r])


@njit(LANES_LAW_SIGNATURE, **OPTIONS)
def lqr_lanes(ctx, p, xc, dxc, sig, work, ev, n):
    """:func:`heli2dof.controllers.linear.lqr_law` for ``n`` runs."""
    ct, pt, xt, dxt, st, wt = fixed_width(ctx).T, fixed_width(p).T, fixed_width(xc).T, fixed_width(dxc).T, fixed_width(sig).T, fixed_width(work).T
    for r in range(n):
        ev[r] = _lqr_one(ct[r], pt[r], xt[r], dxt[r], st[r], wt[r])


@njit(LANES_LAW_SIGNATURE, **OPTIONS)
def smc_lanes(ctx, p, xc, dxc, sig, work, ev, n):
    """:func:`heli2dof.controllers.linear.smc_law` for ``n`` runs."""
    ct, pt, xt, dxt, st, wt = fixed_width(ctx).T, fixed_width(p).T, fixed_width(xc).T, fixed_width(dxc).T, fixed_width(sig).T, fixed_width(work).T
    for r in range(n):
        ev[r] = _smc_one(ct[r], pt[r], xt[r], dxt[r], st[r], wt[r])


#: ``controller.law`` -> its batched law; the laws that are not compiled (the MPC, the RL
#: policy) have none and run one by one.
LANE_LAWS = {"backstepping": backstepping_lanes, "pid": pid_lanes, "lqr": lqr_lanes, "smc": smc_lanes}
