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
ns per run for the barrier partials). Loops over the network's nodes are written here, as the
same operations in the same order as :mod:`heli2dof.controllers.approximators`, so that a batched
run computes the same numbers as a run alone (tested bit for bit in tests/test_ensemble.py): with
the node outer and the run inner where each node's values go to memory anyway (the FLS basis),
and with the runs in blocks of four in one register each (:mod:`heli2dof._simd`) where values run
on from node to node (the diagonal recurrence, W^T H, the weight norm). The runs of a batch
share the law's structure (:func:`heli2dof.sim.ensemble.batch_key`), so the branches on
``p[P_BASIS]``, ``p[P_BARRIER]``, ... go the same way in every column and are read from column 0.
"""

from __future__ import annotations

import math

from numba import njit, types

from .._jit import LANE_WIDTH, OPTIONS, fixed_width, inlined_kernel
from .._simd import WIDTH, add4, load4, mul4, sqrt4, store4, sub4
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


#: Runs whose network terms one pass keeps in one register (:mod:`heli2dof._simd`). The lane
#: arrays' width is a multiple of it, so a block that starts below ``n`` ends inside the array;
#: its columns at or beyond ``n`` are computed and never read.
NODE_BLOCK = WIDTH
assert LANE_WIDTH % NODE_BLOCK == 0


@inlined_kernel
def _weight_rate(gain, h, g, sigma, w):
    """Entries of the adaptive law (46), ``gain (h_q e2_i / M_Di - sigma_W w_qi)``, with ``g =
    e2_i / M_Di``: :func:`~heli2dof.controllers.approximators.weight_update`'s expression, for
    four runs at once (:data:`~heli2dof._simd.double4`)."""
    return mul4(gain, sub4(mul4(h, g), mul4(sigma, w)))


@inlined_kernel
def _block_node_terms(xc, dxc, q, b, h, wh1, wh2, g1, g2, gain, sigma):
    """Node ``q``'s terms for the runs ``b .. b + 3`` given their ``h = h_q``: its row of the
    adaptive law (46) into ``dxc``, and ``(wh1, wh2)`` with its share of W^T H added
    (:func:`~heli2dof.controllers.approximators.network_output`)."""
    r1 = XC_W + N_AXES * q + W_PITCH
    r2 = XC_W + N_AXES * q + W_YAW
    w1 = load4(xc, r1, b)
    w2 = load4(xc, r2, b)
    store4(dxc, r1, b, _weight_rate(gain, h, g1, sigma, w1))
    store4(dxc, r2, b, _weight_rate(gain, h, g2, sigma, w2))
    return add4(wh1, mul4(w1, h)), add4(wh2, mul4(w2, h))


@inlined_kernel
def _block_start(p, work, b):
    """The diagonal recurrence's start for the runs ``b .. b + 3``: ``(h_0, r_0, ratio)``."""
    return load4(work, BW_HQ, b), load4(work, BW_RQ, b), load4(p, P_RATIO, b)


@inlined_kernel
def _block_constants(p, work, b):
    """``(e2_1/M_D1, e2_2/M_D2, Lambda_W, sigma_W)`` of the runs ``b .. b + 3``."""
    return load4(work, BW_G1, b), load4(work, BW_G2, b), load4(p, P_GAIN_W, b), load4(p, P_SIGMA_W, b)


@inlined_kernel
def _next_node(h, rq, ratio):
    """The diagonal recurrence's step for four runs: ``(h_{q+1}, r_{q+1}) = (h_q r_q, r_q ratio)``."""
    return mul4(h, rq), mul4(rq, ratio)


@inlined_kernel
def _block_sums(work, b):
    """The running sums ``(W_1^T H, W_2^T H)`` of the runs ``b .. b + 3`` (``BW_WH*``)."""
    return load4(work, BW_WH1, b), load4(work, BW_WH2, b)


@inlined_kernel
def _put_block_sums(work, b, wh1, wh2):
    """Store the sums of :func:`_block_sums` back."""
    store4(work, BW_WH1, b, wh1)
    store4(work, BW_WH2, b, wh2)


@inlined_kernel
def rbf_diagonal_network_lanes(p, xc, dxc, work, nodes, n):
    """H(X) of (12) with the paper's diagonal centres, W^T H and the adaptive law (46) for every run,
    in one pass over the nodes (:func:`~heli2dof.controllers.approximators.rbf_basis_diagonal`'s
    recurrence ``h_{q+1} = h_q r_q``, ``r_{q+1} = r_q ratio``, then
    :func:`~heli2dof.controllers.approximators.network_output` and
    :func:`~heli2dof.controllers.approximators.weight_update`, each term in the same order as alone).

    The runs go in blocks of :data:`NODE_BLOCK`, and a block's h_q, r_q and sums of W^T H stay in
    registers across the nodes: kept in ``work`` between nodes, they made the pass bound by its
    stores (36 ns a run against 15, measured). A block with a run whose basis needs the direct
    form (``BW_DIRECT``, rare) is computed again from H(X) in rows afterwards
    (:func:`_redo_block_with_direct_runs`)."""
    _diagonal_start(p, work, nodes, n)
    for b in range(0, n, NODE_BLOCK):
        g1, g2, gain, sigma = _block_constants(p, work, b)
        h, rq, ratio = _block_start(p, work, b)
        wh1, wh2 = _block_sums(work, b)
        for q in range(nodes):
            wh1, wh2 = _block_node_terms(xc, dxc, q, b, h, wh1, wh2, g1, g2, gain, sigma)
            h, rq = _next_node(h, rq, ratio)
        _put_block_sums(work, b, wh1, wh2)
    for b in range(0, n, NODE_BLOCK):
        direct = False
        for r in range(b, min(b + NODE_BLOCK, n)):
            direct |= work[BW_DIRECT, r] != 0.0
        if direct:  # rare: a run far outside the centres
            _redo_block_with_direct_runs(p, xc, dxc, work, nodes, b, n)


@inlined_kernel
def _redo_block_with_direct_runs(p, xc, dxc, work, nodes, b, n):
    """The runs ``b .. b + 3`` again from H(X) in ``work[BW_H:]``: the diagonal recurrence's
    values (the same products as in the pass) and, for a run that needs it, the direct form."""
    h, rq, ratio = _block_start(p, work, b)
    for q in range(nodes):
        store4(work, BW_H + q, b, h)
        h, rq = _next_node(h, rq, ratio)
    for r in range(b, min(b + NODE_BLOCK, n)):
        if work[BW_DIRECT, r] != 0.0:
            _direct_rbf(p, work, nodes, r)
    for r in range(b, b + NODE_BLOCK):
        work[BW_WH1, r] = 0.0
        work[BW_WH2, r] = 0.0
    _output_and_update_block(p, xc, dxc, work, nodes, b)


@inlined_kernel
def _output_and_update_block(p, xc, dxc, work, nodes, b):
    """W^T H added into ``BW_WH*`` and the adaptive law (46) into ``dxc`` for the runs ``b .. b +
    3``, from H(X) in ``work[BW_H:]``."""
    g1, g2, gain, sigma = _block_constants(p, work, b)
    wh1, wh2 = _block_sums(work, b)
    for q in range(nodes):
        wh1, wh2 = _block_node_terms(xc, dxc, q, b, load4(work, BW_H + q, b), wh1, wh2, g1, g2, gain, sigma)
    _put_block_sums(work, b, wh1, wh2)


@inlined_kernel
def _weight_norms(xc, sig, nodes, n):
    """:func:`~heli2dof.controllers.approximators.weight_norm` of every run into ``sig[G_WNORM]``,
    the squares summed in its order, four runs to a register (a loop over runs calling it on a
    slice of the run's column stays scalar: 43 ns a run on a recorded step)."""
    for b in range(0, n, NODE_BLOCK):
        for r in range(b, b + NODE_BLOCK):
            sig[G_WNORM, r] = 0.0
        acc = load4(sig, G_WNORM, b)
        for i in range(N_AXES * nodes):
            w = load4(xc, XC_W + i, b)
            acc = add4(acc, mul4(w, w))
        store4(sig, G_WNORM, b, sqrt4(acc))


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
        for b in range(0, n, NODE_BLOCK):
            _output_and_update_block(p, xc, dxc, work, nodes, b)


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
