"""The compiled closed loop for N runs at once, the run index innermost (issue 23).

The same loop as :mod:`heli2dof.sim.loop`, in both modes, for ``n`` runs of one scenario
structure (:func:`heli2dof.sim.ensemble.batch_key`): every per-run array of the one-run loop
becomes ``(fields, N)`` in C order with run ``r`` in column ``r`` (the state ``y[:, r]``, the
record ``rec[k, :, r]``, the accumulator ``acc[:, r]``, each model vector ``model[M_*][:, r]``),
and the law is the batched one of :mod:`heli2dof.controllers.lanes`.

What is computed is the one-run loop's arithmetic, in the same order, for every run:

* the heavy parts (the reference and constraint, the plant, the law, the RK4 sums) run for all
  runs of the batch in loops over ``r`` that call the one-run loop's own functions
  (:func:`~heli2dof.sim.loop.observe`, :func:`~heli2dof.sim.loop.plant_rhs`, ...) on row ``r``
  of the transposed arrays, which LLVM vectorises across runs;
* the bookkeeping (which run stopped, when, why; the constraint's accumulator; what is recorded)
  runs per run, in the order of :func:`~heli2dof.sim.loop.integrate_continuous` /
  :func:`~heli2dof.sim.loop.integrate_sampled`, so that each run stops at the same step, with the
  same event and amount, as it does alone.

A run that stops is masked: its state is no longer advanced and nothing more of it is recorded
or accumulated, while the others go on. Its columns are still computed (the arithmetic of a
stopped run may give inf or NaN; nothing reads it). ``out[:, r]`` holds ``(event, step,
amount)`` once run r has stopped, ``event = -1`` while it runs (``OUT_*``).
"""

from __future__ import annotations

import math

from numba import njit, types
from numba.core.types import FunctionType

from .._jit import OPTIONS, inlined_kernel
from ..controllers.base import EV_DIVERGED, EV_OK, EV_RANGE_PITCH
from ..controllers.lanes import LANES_LAW_SIGNATURE
from ..layout import (
    C_RECORD, M_AP, M_CON, M_ENV, M_PLANT, M_REF, N_CTX, N_LOOP, N_MODEL, N_PLANT_STATE, S_AMOUNT, S_OWN, S_U1,
    S_U2, XP_THETA,
)
from .loop import _out_of_range, _track_violation, observe, plant_rhs

_LANES_LAW = FunctionType(LANES_LAW_SIGNATURE)
_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_A3 = types.float64[:, :, ::1]
_I2 = types.int64[:, ::1]
_I = types.int64
_MODEL = types.UniTuple(_A2, N_MODEL)

#: Rows of ``out``: the event code (-1 while the run goes on), the step, the amount.
OUT_EVENT, OUT_STEP, OUT_AMOUNT = range(3)
N_OUT = 3
#: Rows of the integer scratch ``iws``: the law's event per run, the first failing RK4 stage's
#: event in this step (0: none), whether a run's column is finite.
IW_LAW, IW_STAGE, IW_FINITE = range(3)
N_IWS = 3
#: Float rows of the continuous loop's scratch after the vectors of the state's size: the two
#: margins, and the amount of a failing stage.
WS_MARGIN1, WS_MARGIN2, WS_STAGE_AMOUNT = range(3)
N_WS_ROWS = 3


def continuous_lanes_workspace_rows(n_state: int, row_width: int, n_sig: int) -> int:
    """Rows of the ``ws`` buffer of :func:`integrate_continuous_lanes`: the row and a scratch row,
    ``ctx``, ``sig``, the RK4 stages and the stage state, the margins and the stage amount."""
    return 2 * row_width + N_CTX + S_OWN + n_sig + 5 * n_state + N_WS_ROWS


@inlined_kernel
def _stop(out, r, event, step, amount):
    out[OUT_EVENT, r] = event
    out[OUT_STEP, r] = step
    out[OUT_AMOUNT, r] = amount


@inlined_kernel
def _finite_columns(a, flag, n):
    """``flag[r] = 1`` where column ``r`` of ``a`` is all finite, else 0 (a pass over rows, so that it
    vectorises across runs)."""
    for r in range(n):
        flag[r] = 1
    for j in range(a.shape[0]):
        for r in range(n):
            if not math.isfinite(a[j, r]):
                flag[r] = 0


@inlined_kernel
def _rhs_lanes(t, y, law, model, p, ctx, sig, work, dy, row, margins, law_ev, n):
    """:func:`heli2dof.sim.loop.continuous_rhs` for every run (the law and the plant are evaluated
    for every run; the bookkeeping decides which of it counts)."""
    plant, env, ap, ref, con = model[M_PLANT].T, model[M_ENV].T, model[M_AP].T, model[M_REF].T, model[M_CON].T
    yt, ct, rt, dyt = y.T, ctx.T, row.T, dy.T
    for r in range(n):
        m1, m2 = observe(t, yt[r], ref[r], con[r], env[r], rt[r], ct[r])
        margins[WS_MARGIN1, r] = m1
        margins[WS_MARGIN2, r] = m2
    law(ctx, p, y[N_PLANT_STATE:], dy[N_PLANT_STATE:], sig, work, law_ev, n)
    for r in range(n):
        plant_rhs(t, yt[r], sig[S_U1, r], sig[S_U2, r], plant[r], env[r], ap[r], dyt[r], rt[r])
    for j in range(sig.shape[0] - S_OWN):
        for r in range(n):
            row[N_LOOP + j, r] = sig[S_OWN + j, r]


@inlined_kernel
def _stage(y, k, a, yt, n):
    """``yt = y + a k`` for every run (the RK4 stage states)."""
    for j in range(y.shape[0]):
        for r in range(n):
            yt[j, r] = y[j, r] + a * k[j, r]


@inlined_kernel
def _stage_events(t_end, margins, law_ev, sig, scratch, acc, con, out, iws, n):
    """After an intermediate RK4 stage: the first failing stage of each running run (a non-finite
    margin: diverged; the law's barrier domain left: tracked at ``t_end`` as alone)."""
    st, at, ct = scratch.T, acc.T, con.T
    for r in range(n):
        if out[OUT_EVENT, r] >= 0.0 or iws[IW_STAGE, r] != EV_OK:
            continue
        if not (math.isfinite(margins[WS_MARGIN1, r]) and math.isfinite(margins[WS_MARGIN2, r])):
            iws[IW_STAGE, r] = EV_DIVERGED
        elif law_ev[r] != EV_OK:
            iws[IW_STAGE, r] = law_ev[r]
            margins[WS_STAGE_AMOUNT, r] = sig[S_AMOUNT, r]
            _track_violation(t_end, st[r], at[r], ct[r])


@njit(_I(_LANES_LAW, _A2, _I, _I, _I, types.float64, _I, _A3, _I, _A2, _MODEL, _A2, _A2, _I, _A2, _I2, _A2, _I),
      **OPTIONS)
def integrate_continuous_lanes(law, y, i_start, i_stop, n_total, dt, record_every, rec, row0, acc, model, p, work,
                               n_sig, ws, iws, out, n):
    """Advance the ``n`` runs of ``y`` (``(n_state, N)``) by RK4 from step ``i_start`` to ``i_stop``:
    :func:`heli2dof.sim.loop.integrate_continuous` for each run (see there for ``rec``, ``row0``,
    ``record_every``), run ``r`` recorded into ``rec[:, :, r]``. A run that stops gets
    ``out[:, r] = (event, step, amount)`` and is left alone from then on; ``ws`` is scratch of
    :func:`continuous_lanes_workspace_rows` rows, ``iws`` of ``N_IWS`` rows. Returns how many
    runs are still going.
    """
    con = model[M_CON]
    nst = y.shape[0]
    nr = rec.shape[1]
    b = 0
    row = ws[b:b + nr]
    b += nr
    scratch = ws[b:b + nr]
    b += nr
    ctx = ws[b:b + N_CTX]
    b += N_CTX
    sig = ws[b:b + S_OWN + n_sig]
    b += S_OWN + n_sig
    k1 = ws[b:b + nst]
    k2 = ws[b + nst:b + 2 * nst]
    k3 = ws[b + 2 * nst:b + 3 * nst]
    k4 = ws[b + 3 * nst:b + 4 * nst]
    yt = ws[b + 4 * nst:b + 5 * nst]
    b += 5 * nst
    margins = ws[b:b + N_WS_ROWS]
    law_ev = iws[IW_LAW]
    y_t, rowt, acct, cont, envt, ytt = y.T, row.T, acc.T, con.T, model[M_ENV].T, yt.T
    running = 0
    for r in range(n):
        if out[OUT_EVENT, r] < 0.0:
            running += 1
    last = i_stop + 1 if i_stop == n_total else i_stop
    for i in range(i_start, last):
        if running == 0:
            break
        t = i * dt
        recording = i % record_every == 0
        for r in range(n):
            ctx[C_RECORD, r] = 1.0 if recording else 0.0
        for r in range(n):
            if out[OUT_EVENT, r] < 0.0:
                ev = _out_of_range(y_t[r], envt[r])
                if ev != EV_OK:
                    _stop(out, r, float(ev), float(i), y_t[r][XP_THETA + (ev - EV_RANGE_PITCH)])
                    running -= 1
        _rhs_lanes(t, y, law, model, p, ctx, sig, work, k1, row, margins, law_ev, n)
        _finite_columns(row, iws[IW_FINITE], n)
        for r in range(n):
            if out[OUT_EVENT, r] >= 0.0:
                continue
            if not (math.isfinite(margins[WS_MARGIN1, r]) and math.isfinite(margins[WS_MARGIN2, r])):
                _stop(out, r, float(EV_DIVERGED), float(i), 0.0)
                running -= 1
                continue
            _track_violation(t, rowt[r], acct[r], cont[r])
            if law_ev[r] != EV_OK:
                _stop(out, r, float(law_ev[r]), float(i), sig[S_AMOUNT, r])
                running -= 1
            elif iws[IW_FINITE, r] == 0:
                _stop(out, r, float(EV_DIVERGED), float(i), 0.0)
                running -= 1
        if recording:
            dst = rec[i // record_every - row0]
            for j in range(nr):
                for r in range(n):
                    dst[j, r] = row[j, r]
        if i == n_total or running == 0:
            break
        for r in range(n):
            ctx[C_RECORD, r] = 0.0
            iws[IW_STAGE, r] = EV_OK
        _stage(y, k1, 0.5 * dt, yt, n)
        _rhs_lanes(t + 0.5 * dt, yt, law, model, p, ctx, sig, work, k2, scratch, margins, law_ev, n)
        _stage_events(t + dt, margins, law_ev, sig, scratch, acc, con, out, iws, n)
        _stage(y, k2, 0.5 * dt, yt, n)
        _rhs_lanes(t + 0.5 * dt, yt, law, model, p, ctx, sig, work, k3, scratch, margins, law_ev, n)
        _stage_events(t + dt, margins, law_ev, sig, scratch, acc, con, out, iws, n)
        _stage(y, k3, dt, yt, n)
        _rhs_lanes(t + dt, yt, law, model, p, ctx, sig, work, k4, scratch, margins, law_ev, n)
        _stage_events(t + dt, margins, law_ev, sig, scratch, acc, con, out, iws, n)
        for j in range(nst):
            for r in range(n):
                yt[j, r] = y[j, r] + dt / 6.0 * (k1[j, r] + 2.0 * k2[j, r] + 2.0 * k3[j, r] + k4[j, r])
        _finite_columns(yt, iws[IW_FINITE], n)
        for r in range(n):
            if out[OUT_EVENT, r] >= 0.0:
                iws[IW_FINITE, r] = 0  # a stopped run is not advanced
                continue
            ev = iws[IW_STAGE, r]
            if ev == EV_DIVERGED or (ev == EV_OK and iws[IW_FINITE, r] == 0):
                _stop(out, r, float(EV_DIVERGED), float(i + 1), 0.0)
                running -= 1
                iws[IW_FINITE, r] = 0
            elif ev != EV_OK:
                _stop(out, r, float(ev), float(i + 1), margins[WS_STAGE_AMOUNT, r])
                running -= 1
                iws[IW_FINITE, r] = 0
        for j in range(nst):
            for r in range(n):
                if iws[IW_FINITE, r] != 0:
                    y[j, r] = yt[j, r]
    return running
