"""The compiled closed loop for N runs at once, the run index innermost (issue 23).

The same loop as :mod:`heli2dof.sim.loop`, in both modes, for ``n`` runs of one scenario
structure (:func:`heli2dof.sim.ensemble.batch_key`): every per-run array of the one-run loop
becomes ``(fields, N)`` in C order with run ``r`` in column ``r`` (the state ``y[:, r]``, the
record ``rec[k, :, r]``, the accumulator ``acc[:, r]``, each model vector ``model[M_*][:, r]``),
and the law is the batched one of :mod:`heli2dof.controllers.lanes`.

What is computed is the one-run loop's arithmetic, in the same order, for every run:

* the heavy parts (the reference and constraint, the plant, the law, the RK4 sums) run for all
  runs of the batch in loops over ``r`` that call the one-run loop's own functions
  (:func:`~heli2dof.sim.observation.observe_context`, :func:`~heli2dof.sim.observation.observed_row`,
  :func:`~heli2dof.sim.loop.plant_rhs`, ...) on row ``r`` of the transposed arrays, which LLVM
  vectorises across runs. Two things decide whether it can: each loop writes few arrays (the
  observation writes ``ctx`` with the margins behind it, one array), and the scratch arrays are
  separate allocations (:func:`continuous_lanes_buffers`), since LLVM's run-time overlap check
  treats the views of one allocation as one range and would send every loop to its scalar
  fallback;
* the bookkeeping (which run stopped, when, why; the constraint's accumulator; what is recorded)
  runs per run, in the order of :func:`~heli2dof.sim.loop.integrate_continuous` /
  :func:`~heli2dof.sim.loop.integrate_sampled`, so that each run stops at the same step, with the
  same event and amount, as it does alone.

A run that stops is masked: its state is no longer advanced and nothing more of it is recorded
or accumulated, while the others go on. Its columns are still computed (the arithmetic of a
stopped run may give inf or NaN; nothing reads it). ``out[:, r]`` holds ``(event, step,
amount)`` once run r has stopped, ``event = -1`` while it runs (``OUT_*``).

Long: module - both lane loops with the passes and the masking they share (the observation, the
stage and finite checks, ``OUT_*``/``IW_*``/``CM_*``); the sampled loop in a module of its own
would also spare a continuous batch its compile (112 of 266 CPU seconds cold).
"""

from __future__ import annotations

import math

from numba import njit, types
from numba.core.types import FunctionType

from .._jit import OPTIONS, fixed_width, inlined_kernel
from ..controllers.base import EV_DIVERGED, EV_OK, EV_RANGE_PITCH
from ..controllers.lanes import LANES_LAW_SIGNATURE
from ..layout import (
    CON_ORDER, C_PSI, C_PSI_DOT, C_RECORD, C_THETA, C_THETA_DOT, H_OWN, H_U1, H_U2, M_AP, M_CON, M_ENV, M_PLANT, M_REF,
    MEAS_Y1, MEAS_Y1_DOT, MEAS_Y2, MEAS_Y2_DOT, N_CTX, N_LOOP, N_MEAS, N_MODEL, N_PLANT_STATE, O_MARGIN1, O_MARGIN2,
    O_Y1, O_Y1_DOT, O_Y2, O_Y2_DOT, S_AMOUNT, S_OWN, S_U1, S_U2, XP_THETA,
)
from ..components.sensor import sense
from ..model.time_shift import SYSTEM_ORDER
from .loop import _out_of_range, _track_violation, plant_rhs, rk4_stage_offset
from .observation import context_from_terms, observe_context, observed_row, time_terms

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
#: Both lane loops keep ``ctx`` and those rows in one array, ``ctx`` first: the observation pass
#: then writes one array at constant row offsets (``CM_MARGIN*``); each further array it writes
#: adds run-time overlap checks, and LLVM leaves a loop scalar beyond eight of them.
CM_MARGIN1, CM_MARGIN2 = N_CTX + WS_MARGIN1, N_CTX + WS_MARGIN2


#: The scratch arrays of :func:`integrate_continuous_lanes`, in the tuple ``bufs``
#: (:func:`continuous_lanes_buffers`): the row, a scratch row for the intermediate stages, ``ctx``
#: with the margins and the stage amount behind it (``CM_*``), ``sig``, the four RK4 stages, the
#: stage state.
B_ROW, B_SCRATCH, B_CM, B_SIG, B_K1, B_K2, B_K3, B_K4, B_YT = range(9)
N_CONTINUOUS_BUFFERS = 9


def continuous_lanes_buffers(n_state: int, row_width: int, n_sig: int, lanes: int) -> tuple:
    """Zeroed scratch arrays of :func:`integrate_continuous_lanes` (``B_*``), each ``(rows, lanes)``.

    Separate allocations, not views of one buffer: LLVM checks at run time that a vectorised
    loop's arrays do not overlap, and it checks views of one allocation as one range, which
    overlaps itself, so that every loop writing one view and reading another ran its scalar
    fallback (measured: the intermediate stages' observation 90 -> 37 ns a run, the plant
    65 -> 23 ns, the whole batch 766x -> 1131x real time, in a cycle-count profile of the loop).
    """
    import numpy as np

    rows = [0] * N_CONTINUOUS_BUFFERS
    rows[B_ROW] = rows[B_SCRATCH] = row_width
    rows[B_CM] = N_CTX + N_WS_ROWS
    rows[B_SIG] = S_OWN + n_sig
    for b in (B_K1, B_K2, B_K3, B_K4, B_YT):
        rows[b] = n_state
    return tuple(np.zeros((k, lanes)) for k in rows)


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
            # a select and a store every time, not a conditional store: LLVM vectorises it (the
            # branch kept it scalar). abs(x) < inf is isfinite: false for +-inf and NaN.
            flag[r] = flag[r] if abs(a[j, r]) < math.inf else 0


@inlined_kernel
def _rk4_sum(y, k1, k2, k3, k4, dt, yt, flag, n):
    """``yt = y + dt/6 (k1 + 2 k2 + 2 k3 + k4)`` for every run, and ``flag`` as
    :func:`_finite_columns` of ``yt``, in one pass (the sum is the one-run loop's, term for term)."""
    for r in range(n):
        flag[r] = 1
    for j in range(y.shape[0]):
        for r in range(n):
            v = y[j, r] + dt / 6.0 * (k1[j, r] + 2.0 * k2[j, r] + 2.0 * k3[j, r] + k4[j, r])
            yt[j, r] = v
            flag[r] = flag[r] if abs(v) < math.inf else 0


@inlined_kernel
def _all_of_order(con, n, order):
    """Whether every run's constraint has the order ``order`` (``con`` transposed, ``(N, fields)``)."""
    for r in range(n):
        if con[r][CON_ORDER] != order:
            return False
    return True


#: The run whose time terms a batch computes when its runs share them (:func:`_shared_time_terms`;
#: any run would do: their reference and constraint vectors are equal).
SHARED_RUN = 0


@inlined_kernel
def _same_columns(a, n):
    """Whether the first ``n`` columns of ``a`` are equal, entry by entry (a NaN makes them unequal)."""
    for j in range(a.shape[0]):
        for r in range(1, n):
            if a[j, r] != a[j, 0]:
                return False
    return True


@inlined_kernel
def _shared_time_terms(model, n):
    """Whether every run has the same reference and constraint vectors (a sweep over the plant,
    the initial state or the disturbance): the observation's time terms are then computed once."""
    return _same_columns(model[M_REF], n) and _same_columns(model[M_CON], n)


@inlined_kernel
def _put_margins(c, margins):
    """The pair of margins the observation returned, into a run's column ``c`` of ``cm`` (``CM_*``)."""
    m1, m2 = margins
    c[CM_MARGIN1] = m1
    c[CM_MARGIN2] = m2


@inlined_kernel
def _observe_lanes(t, xp, model, cm, n, shared):
    """:func:`heli2dof.sim.observation.observe_context` for every run into ``cm`` (``ctx`` with the margins
    behind it, ``CM_*``): one array written, so that LLVM vectorises the pass across runs. When
    ``shared`` (:func:`_shared_time_terms`) the reference, time shift and bounds are computed once,
    for run :data:`SHARED_RUN`, and each run's ``ctx`` is written from them: the values each run
    computes alone, to the bit (the same function of the same numbers; 32 -> 7.5 ns a run a call on
    16 runs of the benchmark's work unit). Otherwise each run computes its own, with the usual order m = 2 passed
    as a constant when every run has it (a vectorised loop computes every branch, ``pow`` for a
    general order)."""
    ref, con, env = fixed_width(model[M_REF]).T, fixed_width(model[M_CON]).T, fixed_width(model[M_ENV]).T
    xpt, cmt = fixed_width(xp).T, fixed_width(cm).T
    if shared:
        terms = time_terms(t, ref[SHARED_RUN], con[SHARED_RUN], con[SHARED_RUN][CON_ORDER])
        for r in range(n):
            _put_margins(cmt[r], context_from_terms(t, xpt[r], env[r], terms, cmt[r]))
    elif _all_of_order(con, n, SYSTEM_ORDER):
        for r in range(n):
            _put_margins(cmt[r], observe_context(t, xpt[r], ref[r], con[r], env[r], cmt[r], SYSTEM_ORDER))
    else:
        for r in range(n):
            _put_margins(cmt[r], observe_context(t, xpt[r], ref[r], con[r], env[r], cmt[r], con[r][CON_ORDER]))


@inlined_kernel
def _observed_rows(xp, cm, row, n):
    """:func:`heli2dof.sim.observation.observed_row` for every run, from the ``cm`` of :func:`_observe_lanes`."""
    xpt, cmt, rt = fixed_width(xp).T, fixed_width(cm).T, fixed_width(row).T
    for r in range(n):
        c = cmt[r]
        observed_row(xpt[r], c, c[CM_MARGIN1], c[CM_MARGIN2], rt[r])


@inlined_kernel
def _rhs_lanes(t, y, law, model, p, cm, sig, work, dy, row, law_ev, n, full_row, shared):
    """:func:`heli2dof.sim.loop.continuous_rhs` for every run (the law and the plant are evaluated
    for every run; the bookkeeping decides which of it counts). ``cm`` is ``ctx`` with the margins
    behind it (``CM_MARGIN*``). The row's observed and law parts are written only when
    ``full_row`` (the step's first stage): an intermediate stage's row is read for its margins
    alone, and only when that stage stopped the run (:func:`_stage_events` puts them there).
    ``shared`` is :func:`_shared_time_terms`."""
    plant, env, ap = fixed_width(model[M_PLANT]).T, fixed_width(model[M_ENV]).T, fixed_width(model[M_AP]).T
    yt, rt, dyt = fixed_width(y).T, fixed_width(row).T, fixed_width(dy).T
    _observe_lanes(t, y, model, cm, n, shared)
    law(cm[:N_CTX], p, y[N_PLANT_STATE:], dy[N_PLANT_STATE:], sig, work, law_ev, n)
    for r in range(n):
        plant_rhs(t, yt[r], sig[S_U1, r], sig[S_U2, r], plant[r], env[r], ap[r], dyt[r], rt[r])
    if full_row:
        _observed_rows(y, cm, row, n)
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
    st, at, ct = fixed_width(scratch).T, fixed_width(acc).T, fixed_width(con).T
    for r in range(n):
        if out[OUT_EVENT, r] >= 0.0 or iws[IW_STAGE, r] != EV_OK:
            continue
        if not (math.isfinite(margins[WS_MARGIN1, r]) and math.isfinite(margins[WS_MARGIN2, r])):
            iws[IW_STAGE, r] = EV_DIVERGED
        elif law_ev[r] != EV_OK:
            iws[IW_STAGE, r] = law_ev[r]
            margins[WS_STAGE_AMOUNT, r] = sig[S_AMOUNT, r]
            st[r][O_MARGIN1] = margins[WS_MARGIN1, r]  # the only part of this stage's row that is read
            st[r][O_MARGIN2] = margins[WS_MARGIN2, r]
            _track_violation(t_end, st[r], at[r], ct[r])


@njit(_I(_LANES_LAW, _A2, _I, _I, _I, types.float64, _I, _A3, _I, _A2, _MODEL, _A2, _A2, _I,
         types.UniTuple(_A2, N_CONTINUOUS_BUFFERS), _I2, _A2, _I), **OPTIONS)
def integrate_continuous_lanes(law, y, i_start, i_stop, n_total, dt, record_every, rec, row0, acc, model, p, work,
                               n_sig, bufs, iws, out, n):
    """Advance the ``n`` runs of ``y`` (``(n_state, N)``) by RK4 from step ``i_start`` to ``i_stop``:
    :func:`heli2dof.sim.loop.integrate_continuous` for each run (see there for ``rec``, ``row0``,
    ``record_every``), run ``r`` recorded into ``rec[:, :, r]``. A run that stops gets
    ``out[:, r] = (event, step, amount)`` and is left alone from then on; ``bufs`` is the scratch
    of :func:`continuous_lanes_buffers`, ``iws`` of ``N_IWS`` rows. Returns how many runs are
    still going.
    """
    con = model[M_CON]
    y, iws, out, acc = fixed_width(y), fixed_width(iws), fixed_width(out), fixed_width(acc)
    nst = y.shape[0]
    nr = rec.shape[1]
    row, scratch = fixed_width(bufs[B_ROW]), fixed_width(bufs[B_SCRATCH])
    cm, sig = fixed_width(bufs[B_CM]), fixed_width(bufs[B_SIG])
    k1, k2, k3, k4 = fixed_width(bufs[B_K1]), fixed_width(bufs[B_K2]), fixed_width(bufs[B_K3]), fixed_width(bufs[B_K4])
    yt = fixed_width(bufs[B_YT])
    ctx = cm[:N_CTX]
    margins = cm[N_CTX:]
    law_ev = iws[IW_LAW]
    y_t, rowt, acct, cont, envt, ytt = fixed_width(y).T, fixed_width(row).T, fixed_width(acc).T, fixed_width(con).T, fixed_width(model[M_ENV]).T, fixed_width(yt).T
    shared = _shared_time_terms(model, n)
    running = 0
    for r in range(n):
        if out[OUT_EVENT, r] < 0.0:
            running += 1
    last = i_stop + 1 if i_stop == n_total else i_stop
    ks = (k1, k2, k3, k4)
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
        finished = False
        # The four stages go through one call of the right-hand side (one inlined copy of the
        # observation, the plant and the bookkeeping, not four): the compile time of this kernel
        # is mostly LLVM's work on those copies.
        for s in range(4):
            if s == 0:
                ts, ys, rs = t, y, row
            else:
                a = rk4_stage_offset(s, dt)
                _stage(y, ks[s - 1], a, yt, n)
                ts, ys, rs = t + a, yt, scratch
            _rhs_lanes(ts, ys, law, model, p, cm, sig, work, ks[s], rs, law_ev, n, s == 0, shared)
            if s > 0:
                _stage_events(t + dt, margins, law_ev, sig, scratch, acc, con, out, iws, n)
                continue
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
                dst = fixed_width(rec[i // record_every - row0])
                for j in range(nr):
                    for r in range(n):
                        dst[j, r] = row[j, r]
            if i == n_total or running == 0:
                finished = True
                break
            for r in range(n):
                ctx[C_RECORD, r] = 0.0
                iws[IW_STAGE, r] = EV_OK
        if finished:
            break
        _rk4_sum(y, k1, k2, k3, k4, dt, yt, iws[IW_FINITE], n)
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
            for r in range(n):  # a select, not a conditional store, so that it vectorises
                y[j, r] = yt[j, r] if iws[IW_FINITE, r] != 0 else y[j, r]
    return running


# ---------------------------------------------------------------- the sampled loop


#: The scratch arrays of :func:`integrate_sampled_lanes`, in the tuple ``bufs``
#: (:func:`sampled_lanes_buffers`; separate allocations, as :func:`continuous_lanes_buffers`
#: says why): ``ctx`` at the sampling instant and a scratch ``ctx`` for the plant's substeps, each
#: with the margins behind it (``CM_*``), the row, the measurement, ``dxc``, the plant's ``dxp``,
#: its four RK4 stages and the stage state.
SB_CM, SB_SCRATCH_CM, SB_ROW, SB_MEAS, SB_DXC, SB_DXP, SB_K1, SB_K2, SB_K3, SB_K4, SB_XT = range(11)
N_SAMPLED_BUFFERS = 11


def sampled_lanes_buffers(row_width: int, n_controller_state: int, lanes: int) -> tuple:
    """Zeroed scratch arrays of :func:`integrate_sampled_lanes` (``SB_*``), each ``(rows, lanes)``."""
    import numpy as np

    rows = [N_PLANT_STATE] * N_SAMPLED_BUFFERS
    rows[SB_CM] = rows[SB_SCRATCH_CM] = N_CTX + N_WS_ROWS
    rows[SB_ROW] = row_width
    rows[SB_MEAS] = N_MEAS
    rows[SB_DXC] = n_controller_state
    return tuple(np.zeros((k, lanes)) for k in rows)


@inlined_kernel
def _out_of_range_lanes(step, xp, env, out, n):
    """Each running run whose angle is out of the rig's range stops at ``step`` (checked before
    the observation, as in the one-run loop). Returns how many stopped."""
    stopped = 0
    xpt, envt = fixed_width(xp).T, fixed_width(env).T
    for r in range(n):
        if out[OUT_EVENT, r] < 0.0:
            ev = _out_of_range(xpt[r], envt[r])
            if ev != EV_OK:
                _stop(out, r, float(ev), float(step), xpt[r][XP_THETA + (ev - EV_RANGE_PITCH)])
                stopped += 1
    return stopped


@inlined_kernel
def _diverged_margins(step, cm, out, n):
    """Each running run with a non-finite margin in ``cm`` stops at ``step`` (diverged)."""
    stopped = 0
    for r in range(n):
        if out[OUT_EVENT, r] < 0.0 and not (math.isfinite(cm[CM_MARGIN1, r]) and math.isfinite(cm[CM_MARGIN2, r])):
            _stop(out, r, float(EV_DIVERGED), float(step), 0.0)
            stopped += 1
    return stopped


@inlined_kernel
def _diverged_columns(step, a, out, iws, n):
    """Each running run with a non-finite entry in its column of ``a`` stops at ``step``."""
    _finite_columns(a, iws[IW_FINITE], n)
    stopped = 0
    for r in range(n):
        if out[OUT_EVENT, r] < 0.0 and iws[IW_FINITE, r] == 0:
            _stop(out, r, float(EV_DIVERGED), float(step), 0.0)
            stopped += 1
    return stopped


@inlined_kernel
def _record_lanes(t, xp, i, record_every, rec, row0, row, hold, n_sig, model, dxp, acc, out, n):
    """:func:`heli2dof.sim.loop._record` for every running run."""
    plant, env, ap, con = fixed_width(model[M_PLANT]).T, fixed_width(model[M_ENV]).T, fixed_width(model[M_AP]).T, fixed_width(model[M_CON]).T
    xpt, rt, dxt, at = fixed_width(xp).T, fixed_width(row).T, fixed_width(dxp).T, fixed_width(acc).T
    for r in range(n):
        if out[OUT_EVENT, r] < 0.0:
            _track_violation(t, rt[r], at[r], con[r])
    if i % record_every != 0:
        return
    for r in range(n):
        plant_rhs(t, xpt[r], hold[H_U1, r], hold[H_U2, r], plant[r], env[r], ap[r], dxt[r], rt[r])
    for j in range(n_sig):
        for r in range(n):
            row[N_LOOP + j, r] = hold[H_OWN + j, r]
    m = H_OWN + n_sig  # the measurement the held command came from
    for r in range(n):
        row[O_Y1, r] = hold[m + MEAS_Y1, r]
        row[O_Y2, r] = hold[m + MEAS_Y2, r]
        row[O_Y1_DOT, r] = hold[m + MEAS_Y1_DOT, r]
        row[O_Y2_DOT, r] = hold[m + MEAS_Y2_DOT, r]
    dst = fixed_width(rec[i // record_every - row0])
    for j in range(row.shape[0]):
        for r in range(n):
            dst[j, r] = row[j, r]


@inlined_kernel
def _observe_and_record(t, i, xp, n_sig, record_every, rec, row0, acc, hold, model, row, cm, dxp, out, iws, n, shared):
    """One plant step's observation as in :func:`heli2dof.sim.loop._hold_period` /
    :func:`~heli2dof.sim.loop._record_final`: range, observe, margins, record, finite row.
    Returns how many runs stopped."""
    stopped = _out_of_range_lanes(i, xp, model[M_ENV], out, n)
    _observe_lanes(t, xp, model, cm, n, shared)
    stopped += _diverged_margins(i, cm, out, n)
    _observed_rows(xp, cm, row, n)
    _record_lanes(t, xp, i, record_every, rec, row0, row, hold, n_sig, model, dxp, acc, out, n)
    return stopped + _diverged_columns(i, row, out, iws, n)


@inlined_kernel
def _plant_rk4_lanes(ts, h, xp, hold, plant, env, ap, ks, xt, row, n):
    """:func:`heli2dof.sim.loop._plant_rk4` for every run (the held command in ``hold``, the stages
    ``ks``; ``plant``, ``env``, ``ap`` transposed), the same arithmetic in the same order. The
    stages are a loop around one pass of the plant over the runs, not four inlined copies of it:
    LLVM's work on those copies was most of the sampled lane kernel's compile time."""
    xpt, xtt, rt = fixed_width(xp).T, fixed_width(xt).T, fixed_width(row).T
    for s in range(4):
        if s == 0:
            ts_s, src = ts, xpt
        else:
            a = rk4_stage_offset(s, h)
            _stage(xp, fixed_width(ks[s - 1]), a, xt, n)
            ts_s, src = ts + a, xtt
        kt = fixed_width(ks[s]).T
        for r in range(n):
            plant_rhs(ts_s, src[r], hold[H_U1, r], hold[H_U2, r], plant[r], env[r], ap[r], kt[r], rt[r])
    k1, k2, k3, k4 = fixed_width(ks[0]), fixed_width(ks[1]), fixed_width(ks[2]), fixed_width(ks[3])
    for j in range(N_PLANT_STATE):
        for r in range(n):
            xt[j, r] = xp[j, r] + h / 6.0 * (k1[j, r] + 2.0 * k2[j, r] + 2.0 * k3[j, r] + k4[j, r])


@inlined_kernel
def _hold_period_lanes(k, substeps, dt, xp, n_sig, record_every, rec, row0, acc, hold, model, bufs, out, iws, n,
                       shared, end):
    """:func:`heli2dof.sim.loop._hold_period` for every running run: the plant over control period
    ``k`` with the held commands (``bufs``: :func:`sampled_lanes_buffers`). With ``end`` (``k`` is
    the number of periods) only the state at the end of the run is observed and recorded
    (:func:`heli2dof.sim.loop._record_final`), by the same call as each substep's observation.
    Returns how many runs stopped."""
    plant, env, ap = fixed_width(model[M_PLANT]).T, fixed_width(model[M_ENV]).T, fixed_width(model[M_AP]).T
    row, scratch_cm, dxp = fixed_width(bufs[SB_ROW]), fixed_width(bufs[SB_SCRATCH_CM]), fixed_width(bufs[SB_DXP])
    k1, k2, k3, k4 = fixed_width(bufs[SB_K1]), fixed_width(bufs[SB_K2]), fixed_width(bufs[SB_K3]), fixed_width(bufs[SB_K4])
    xt = fixed_width(bufs[SB_XT])
    stopped = 0
    for s in range(1 if end else substeps):
        i = k * substeps + s
        ts = i * dt
        stopped += _observe_and_record(ts, i, xp, n_sig, record_every, rec, row0, acc, hold, model, row, scratch_cm,
                                       dxp, out, iws, n, shared)
        if end:
            break
        _plant_rk4_lanes(ts, dt, xp, hold, plant, env, ap, (k1, k2, k3, k4), xt, row, n)
        stopped += _diverged_columns(i + 1, xt, out, iws, n)
        for j in range(N_PLANT_STATE):  # a stopped run's state is not read again
            for r in range(n):
                xp[j, r] = xt[j, r]
    return stopped


@inlined_kernel
def _sample_lanes(k, substeps, dt, xp, model, sp, ss, noise, ctx, meas, out, n, shared):
    """:func:`heli2dof.sim.loop._sample` for every running run: the measurement at ``t_k`` into
    ``ctx`` (with the margins behind it, ``CM_*``). Returns how many stopped."""
    step = k * substeps
    stopped = _out_of_range_lanes(step, xp, model[M_ENV], out, n)
    _observe_lanes(step * dt, xp, model, ctx, n, shared)
    stopped += _diverged_margins(step, ctx, out, n)
    xpt, spt, sst, nt, mt = fixed_width(xp).T, fixed_width(sp).T, fixed_width(ss).T, fixed_width(noise).T, fixed_width(meas).T
    for r in range(n):
        sense(xpt[r], spt[r], sst[r], nt[r], mt[r])
    for r in range(n):
        ctx[C_THETA, r] = meas[MEAS_Y1, r]
        ctx[C_PSI, r] = meas[MEAS_Y2, r]
        ctx[C_THETA_DOT, r] = meas[MEAS_Y1_DOT, r]
        ctx[C_PSI_DOT, r] = meas[MEAS_Y2_DOT, r]
        ctx[C_RECORD, r] = 1.0
    return stopped


@inlined_kernel
def _control_lanes(step, dt, h, law, xc, dxc, p, work, ctx, sig, hold, row, acc, con, n_sig, out, iws, n):
    """The law at ``t_k`` for every run and its events (as :func:`heli2dof.sim.loop.integrate_sampled`),
    then ``xc += h dxc`` and the held command; ``ctx`` has the margins at ``t_k`` behind it
    (``CM_*``). Returns how many stopped."""
    law_ev = iws[IW_LAW]
    law(ctx[:N_CTX], p, xc, dxc, sig, work, law_ev, n)
    _finite_columns(sig, iws[IW_FINITE], n)
    rt, at, ct = fixed_width(row).T, fixed_width(acc).T, fixed_width(con).T
    stopped = 0
    for r in range(n):
        if out[OUT_EVENT, r] >= 0.0:
            continue
        if law_ev[r] != EV_OK:
            rt[r][O_MARGIN1] = ctx[CM_MARGIN1, r]  # the part of the row at t_k that is read
            rt[r][O_MARGIN2] = ctx[CM_MARGIN2, r]
            _track_violation(step * dt, rt[r], at[r], ct[r])
            _stop(out, r, float(law_ev[r]), float(step), sig[S_AMOUNT, r])
            stopped += 1
        elif iws[IW_FINITE, r] == 0:
            _stop(out, r, float(EV_DIVERGED), float(step), 0.0)
            stopped += 1
    for j in range(xc.shape[0]):
        for r in range(n):
            xc[j, r] += h * dxc[j, r]
    for r in range(n):
        hold[H_U1, r] = sig[S_U1, r]
        hold[H_U2, r] = sig[S_U2, r]
    for j in range(n_sig):
        for r in range(n):
            hold[H_OWN + j, r] = sig[S_OWN + j, r]
    m = H_OWN + n_sig
    for r in range(n):
        hold[m + MEAS_Y1, r] = ctx[C_THETA, r]
        hold[m + MEAS_Y2, r] = ctx[C_PSI, r]
        hold[m + MEAS_Y1_DOT, r] = ctx[C_THETA_DOT, r]
        hold[m + MEAS_Y2_DOT, r] = ctx[C_PSI_DOT, r]
    return stopped


@njit(_I(_LANES_LAW, _A2, _A2, _I, _I, _I, _I, types.float64, _I, _A3, _I, _A2, _MODEL, _A2, _A2, _A2, _A2, _A3, _A2,
         _A2, types.UniTuple(_A2, N_SAMPLED_BUFFERS), _I2, _A2, _I), **OPTIONS)
def integrate_sampled_lanes(law, xp, xc, k_start, k_stop, n_periods, substeps, dt, record_every, rec, row0, acc, model,
                            p, work, sp, ss, noise, hold, sig, bufs, iws, out, n):
    """Advance the ``n`` runs of the sampled loop over control periods ``k_start`` to ``k_stop``:
    :func:`heli2dof.sim.loop.integrate_sampled` for each run, ``(fields, N)`` arrays (``noise``
    ``(periods, 2, N)``), ``bufs`` the scratch of :func:`sampled_lanes_buffers`. A run that stops
    gets ``out[:, r] = (event, step, amount)``. Returns how many runs are still going."""
    con = model[M_CON]
    xp, xc, iws, out, acc = fixed_width(xp), fixed_width(xc), fixed_width(iws), fixed_width(out), fixed_width(acc)
    hold, sig = fixed_width(hold), fixed_width(sig)
    ctx, row = fixed_width(bufs[SB_CM]), fixed_width(bufs[SB_ROW])
    meas, dxc = fixed_width(bufs[SB_MEAS]), fixed_width(bufs[SB_DXC])
    n_sig = sig.shape[0] - S_OWN
    h = substeps * dt
    shared = _shared_time_terms(model, n)
    running = 0
    for r in range(n):
        if out[OUT_EVENT, r] < 0.0:
            running += 1
    # The state at the end of the run is observed in one more pass (k = n_periods) through the
    # same call as every substep's: one inlined copy of the observation and the record, not two
    # (LLVM's work on such copies is most of this kernel's compile time).
    last = k_stop + 1 if k_stop == n_periods else k_stop
    for k in range(k_start, last):
        if running == 0:
            return 0
        end = k == n_periods
        if not end:
            step = k * substeps
            running -= _sample_lanes(k, substeps, dt, xp, model, sp, ss, noise[k - k_start], ctx, meas, out, n,
                                     shared)
            running -= _control_lanes(step, dt, h, law, xc, dxc, p, work, ctx, sig, hold, row, acc, con, n_sig, out,
                                      iws, n)
        running -= _hold_period_lanes(k, substeps, dt, xp, n_sig, record_every, rec, row0, acc, hold, model, bufs, out,
                                      iws, n, shared, end)
    return running
