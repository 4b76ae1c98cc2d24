"""The compiled closed loop: plant (with actuator), sensor and controller components.

One loop, two modes (``loop.mode``):

* **continuous** (:func:`integrate_continuous`, the paper's idealisation): the plant and
  the controller's state form one ODE integrated by fixed-step RK4 at ``dt``; the
  controller reads the true state at every RK4 stage.
* **sampled** (:func:`integrate_sampled`, how a rig runs): at each sampling instant
  ``t_k = k h`` the sensor (:mod:`heli2dof.components.sensor`) measures the plant, the
  controller computes its command once and advances its own state by one period (forward
  Euler, :mod:`heli2dof.controllers.base`), the command is held (zero-order hold) and the
  plant is integrated by RK4 at ``dt`` over the ``h / dt`` substeps.

State of the plant component ``xp`` (``N_PLANT_STATE`` entries, slots ``XP_*`` of
:mod:`heli2dof.layout`, where every array's layout is named)::

    XP_X1   x1 = [Theta, Psi]        plant (3)
    XP_X2   x2 = [Theta', Psi']      plant (4)
    XP_LAG  v, actuator lag states   (unused, rate 0, without a lag)

In the continuous mode the integrated vector is ``y = [xp, xc]`` with the controller's
state ``xc`` behind it. The controller is a first-class function (its law) with the
fixed signature of :mod:`heli2dof.controllers.base`; the plant is called directly.

Every evaluation writes a row of recorded signals: the loop's (:data:`LOOP_SIGNALS`)
then the controller's own. Margins are those of the scenario's constraint,
``-Q_g < omega z1 < Q_f``, whatever the controller; ``acc`` (:data:`N_ACC` entries, layout
``ACC_*``) collects at every plant step, per axis, the worst amount by which ``omega z1``
left that tube over the whole run, and over ``[T_x, T_y)`` (where omega = 1, so the tube is
the output constraint itself) the worst violation and the first time of one. A plant angle
outside the rig's range (``plant.pitch_range``, ``plant.yaw_range``) stops the loop at that
step with ``EV_RANGE_PITCH`` / ``EV_RANGE_YAW``, whatever the controller. ``NUMBA_DISABLE_JIT=1`` runs all of it as plain Python.
"""

from __future__ import annotations

import math

from numba import njit, types
from numba.core.types import FunctionType

from .._jit import OPTIONS, inlined_kernel, kernel
from ..components.actuator import dac, lag_input
from ..components.sensor import sense
from ..controllers.base import EV_DIVERGED, EV_OK, EV_RANGE_PITCH, EV_RANGE_YAW, LAW_SIGNATURE
from ..layout import (  # noqa: F401 (ENV_*, ACC_*, O_*, W_* re-exported: their old home)
    A_DAC1, A_DAC2, ACC_FIRST, ACC_FIRSTS, ACC_TUBE, ACC_TUBE1, ACC_TUBE2, ACC_WINDOW, ACC_WINDOW_NONE,
    ACC_WINDOWS, C_OMEGA, C_OMEGA_DOT, C_PSI, C_PSI_DOT, C_QF1, C_QF1_DOT, C_QF2, C_QF2_DOT, C_QG1, C_QG1_DOT,
    C_QG2, C_QG2_DOT, C_RECORD, C_T, C_THETA, C_THETA_DOT, C_UMAX1, C_UMAX2, C_UMIN1, C_UMIN2, C_XD1, C_XD2,
    C_XD_DDOT1, C_XD_DDOT2, C_XD_DOT1, C_XD_DOT2, CON_MU1, CON_MU2, CON_ORDER, CON_TX, CON_TY, ENV_DIST_PHASE,
    ENV_DIST_SCALE, ENV_DZ1, ENV_DZ2, ENV_PITCH_MAX, ENV_PITCH_MIN, ENV_THRUST, ENV_THRUST_GAIN, ENV_UMAX1,
    ENV_UMAX2, ENV_UMIN1, ENV_UMIN2, ENV_YAW_MAX, ENV_YAW_MIN, H_OWN, H_U1, H_U2, LOOP_SIGNALS, M_AP, M_CON, M_ENV,
    M_PLANT, M_REF, MEAS_Y1,
    MEAS_Y1_DOT, MEAS_Y2, MEAS_Y2_DOT, N_ACC, N_AXES, N_CTX, N_ENV_PARAMS, N_HOLD_FIXED, N_LOOP, N_MEAS, N_MODEL,
    N_PLANT_STATE, O_D1, O_D2, O_E11, O_E12, O_MARGIN1, O_MARGIN2, O_OMEGA, O_OMEGA_DOT, O_PSI, O_PSI_D,
    O_PSI_D_DDOT, O_PSI_D_DOT, O_PSI_DOT, O_QF1, O_QF2, O_QG1, O_QG2, O_SU1, O_SU2, O_THETA, O_THETA_D,
    O_THETA_D_DDOT, O_THETA_D_DOT, O_THETA_DOT, O_U1, O_U2, O_V1, O_V2, O_Y1, O_Y1_DOT, O_Y2, O_Y2_DOT, S_AMOUNT,
    S_OWN, S_U1, S_U2, W_CTX, W_DXP, W_FIXED, W_K1, W_MEAS, W_ROW, XP_PSI, XP_PSI_DOT,
    XP_THETA, XP_THETA_DOT,
)
from ..model.plant import disturbance, plant_terms, saturation
from ..model.thrust import thrust
from .observation import observe


def new_accumulator():
    """A fresh ``acc`` for one run (see ``ACC_*`` in :mod:`heli2dof.layout`)."""
    import numpy as np

    acc = np.zeros(N_ACC)
    acc[ACC_WINDOWS] = ACC_WINDOW_NONE
    acc[ACC_FIRSTS] = -1.0
    return acc

_LAW = FunctionType(LAW_SIGNATURE)
_A = types.float64[::1]
_A2 = types.float64[:, ::1]
_I = types.int64
_RESULT = types.UniTuple(types.float64, 3)
#: The tuple ``model`` (``M_*`` of heli2dof.layout): one argument for a run's five fixed vectors.
_MODEL = types.UniTuple(_A, N_MODEL)


@inlined_kernel
def plant_rhs(t, xp, u1, u2, plant_true, env, ap, dxp, row):
    """True plant (3)-(4) with actuator: saturation (8), DAC, lag, thrust map, disturbance; writes
    ``dxp`` and the input signals of ``row`` (``v1``, ``v2``: the rotor voltages, before the
    thrust map)."""
    su1 = saturation(u1, env[ENV_UMIN1], env[ENV_UMAX1])  # (8)
    su2 = saturation(u2, env[ENV_UMIN2], env[ENV_UMAX2])
    v1, v2 = lag_input(xp, dac(su1, ap[A_DAC1]), dac(su2, ap[A_DAC2]), ap, dxp)
    mode, gain = env[ENV_THRUST], env[ENV_THRUST_GAIN]
    f1 = thrust(v1, mode, gain, env[ENV_DZ1])  # the identity in the linear mode without dead zone
    f2 = thrust(v2, mode, gain, env[ENV_DZ2])
    tb1, tb2, tn11, tn12, tn21, tn22 = plant_terms(plant_true, xp[XP_THETA], xp[XP_PSI], xp[XP_THETA_DOT],
                                                   xp[XP_PSI_DOT])
    d1, d2 = disturbance(t, env[ENV_DIST_SCALE], env[ENV_DIST_PHASE])
    dxp[XP_THETA] = xp[XP_THETA_DOT]
    dxp[XP_PSI] = xp[XP_PSI_DOT]
    dxp[XP_THETA_DOT] = tb1 + tn11 * f1 + tn12 * f2 + d1
    dxp[XP_PSI_DOT] = tb2 + tn21 * f1 + tn22 * f2 + d2
    row[O_U1] = u1
    row[O_U2] = u2
    row[O_SU1] = su1
    row[O_SU2] = su2
    row[O_V1] = v1
    row[O_V2] = v2
    row[O_D1] = d1
    row[O_D2] = d2


@inlined_kernel
def continuous_rhs(t, y, law, plant_true, env, ap, ref, con, p, ctx, sig, work, dy, row):
    """``dy = f(t, y)`` of the continuous loop and the row of signals; returns an event code
    (a violation's amount in ``sig[S_AMOUNT]``). On an event ``dy`` is not written."""
    m1, m2 = observe(t, y, ref, con, env, row, ctx)
    if not (math.isfinite(m1) and math.isfinite(m2)):
        return EV_DIVERGED  # a non-finite state is a blow-up, not a constraint violation
    ev = law(ctx, p, y[N_PLANT_STATE:], dy[N_PLANT_STATE:], sig, work)
    if ev != EV_OK:
        return ev
    plant_rhs(t, y, sig[S_U1], sig[S_U2], plant_true, env, ap, dy, row)
    for j in range(sig.shape[0] - S_OWN):
        row[N_LOOP + j] = sig[S_OWN + j]
    return EV_OK


@kernel
def _all_finite(v):
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@inlined_kernel
def _copy(src, dst):
    """``dst[:] = src`` as a loop: a slice assignment may allocate (it guards against overlap),
    which the kernels, compiled without numba's runtime, cannot."""
    for j in range(src.shape[0]):
        dst[j] = src[j]


@inlined_kernel
def _rk4_views(ws, b, n):
    """``(k1, k2, k3, k4, xt)``: the four RK4 stages and the stage state, views of ``ws`` of length
    ``n`` each, one after the other from ``ws[b]``."""
    k1 = ws[b:b + n]
    b += n
    k2 = ws[b:b + n]
    b += n
    k3 = ws[b:b + n]
    b += n
    k4 = ws[b:b + n]
    b += n
    return k1, k2, k3, k4, ws[b:b + n]


@inlined_kernel
def rk4_stage_offset(s, h):
    """Time of RK4 stage ``s`` (1, 2 or 3) after the start of a step of ``h``: ``h / 2``, ``h / 2``, ``h``
    (stage 0 is the start itself)."""
    return h if s == 3 else 0.5 * h


@inlined_kernel
def _stage_state(y, k, a, yt, n):
    """``yt = y + a k`` over the first ``n`` entries: an RK4 stage state."""
    for j in range(n):
        yt[j] = y[j] + a * k[j]


@inlined_kernel
def _rk4_sum(y, k1, k2, k3, k4, h, out, n):
    """``out = y + h / 6 (k1 + 2 k2 + 2 k3 + k4)`` over the first ``n`` entries: the RK4 step."""
    for j in range(n):
        out[j] = y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@inlined_kernel
def _track_violation(t, row, acc, con):
    if -row[O_MARGIN1] > acc[ACC_TUBE1]:
        acc[ACC_TUBE1] = -row[O_MARGIN1]
    if -row[O_MARGIN2] > acc[ACC_TUBE2]:
        acc[ACC_TUBE2] = -row[O_MARGIN2]
    if con[CON_TX] <= t < con[CON_TY]:  # omega = 1 here: the margins are the output constraint's
        for a in range(N_AXES):
            v = -row[O_MARGIN1 + a]
            if v > acc[ACC_WINDOW + a]:
                acc[ACC_WINDOW + a] = v
            if v >= 0.0 and acc[ACC_FIRST + a] < 0.0:
                acc[ACC_FIRST + a] = t


@inlined_kernel
def _out_of_range(xp, env):
    """``EV_RANGE_PITCH`` / ``EV_RANGE_YAW`` when a (finite) angle of ``xp`` is outside the rig's
    range, else ``EV_OK`` (a non-finite angle is a divergence, reported as such elsewhere)."""
    th = xp[XP_THETA]
    if math.isfinite(th) and not (env[ENV_PITCH_MIN] <= th <= env[ENV_PITCH_MAX]):
        return EV_RANGE_PITCH
    ps = xp[XP_PSI]
    if math.isfinite(ps) and not (env[ENV_YAW_MIN] <= ps <= env[ENV_YAW_MAX]):
        return EV_RANGE_YAW
    return EV_OK


#: Vectors of the state's length in the continuous loop's workspace: the four RK4 stages and the
#: stage state.
N_RK4_VECTORS = 5


def continuous_workspace_size(n_state: int, row_width: int, n_sig: int) -> int:
    """Length of the ``ws`` buffer of :func:`integrate_continuous` (zeros on the first call): the
    row and a scratch row, ``ctx``, ``sig``, the RK4 stages and stage state, in that order."""
    return 2 * row_width + N_CTX + S_OWN + n_sig + N_RK4_VECTORS * n_state


@njit(_RESULT(_LAW, _A, _I, _I, _I, types.float64, _I, _A2, _I, _A, _MODEL, _A, _A, _I, _A), **OPTIONS)
def integrate_continuous(law, y, i_start, i_stop, n_total, dt, record_every, rec, row0, acc, model, p, work, n_sig, ws):
    """Advance ``y = [xp, xc]`` in place by RK4 from step ``i_start`` to ``i_stop`` (``t_i = i dt``).

    The row at step ``i`` goes to ``rec[i // record_every - row0]`` when ``i % record_every == 0``
    (``row0 = 0`` with the whole run in ``rec``; a chunk's first row when ``rec`` holds one chunk);
    when ``i_stop == n_total`` the final state is evaluated (and recorded if aligned) too.
    Stops at the first event.

    ``ws`` is scratch of :func:`continuous_workspace_size`, zero on the first call of a run;
    ``model`` the run's fixed vectors (``M_*``).

    Returns
    -------
    (event, step, amount) : floats
        ``event`` an ``EV_*`` code; ``step`` the index at which it happened (rows before
        it are valid) or ``i_stop``; ``amount`` by how much the law's barrier domain was
        left (rad, ``> 0``) for a violation, the angle (rad) for a range event, else 0.
    """
    plant_true, env, ap, ref, con = model[M_PLANT], model[M_ENV], model[M_AP], model[M_REF], model[M_CON]
    n = y.shape[0]
    nr = rec.shape[1]
    # Views into the caller's workspace: no allocation, so no reference counting in the hot loop.
    # (in the order of continuous_workspace_size)
    b = W_ROW
    row = ws[b:b + nr]
    b += nr
    scratch = ws[b:b + nr]
    b += nr
    ctx = ws[b:b + N_CTX]
    b += N_CTX
    sig = ws[b:b + S_OWN + n_sig]
    b += S_OWN + n_sig
    k1, k2, k3, k4, yt = _rk4_views(ws, b, n)
    ks = (k1, k2, k3, k4)
    last = i_stop + 1 if i_stop == n_total else i_stop
    for i in range(i_start, last):
        t = i * dt
        recording = i % record_every == 0
        ctx[C_RECORD] = 1.0 if recording else 0.0
        ev = _out_of_range(y, env)
        if ev != EV_OK:
            return float(ev), float(i), y[XP_THETA + (ev - EV_RANGE_PITCH)]
        # The four stages go through one call of the right-hand side (one inlined copy of the
        # observation, the law's call and the plant, not four): LLVM's work on those copies was
        # most of this kernel's compile time.
        for s in range(4):
            if s == 0:
                ts, ys, rs = t, y, row
            else:
                a = rk4_stage_offset(s, dt)
                _stage_state(y, ks[s - 1], a, yt, n)
                ts, ys, rs = t + a, yt, scratch
            ev = continuous_rhs(ts, ys, law, plant_true, env, ap, ref, con, p, ctx, sig, work, ks[s], rs)
            if s > 0:
                if ev != EV_OK:
                    break
                continue
            if ev == EV_DIVERGED:
                return float(ev), float(i), 0.0
            _track_violation(t, row, acc, con)
            if ev != EV_OK:
                return float(ev), float(i), sig[S_AMOUNT]
            if not _all_finite(row):
                return float(EV_DIVERGED), float(i), 0.0
            if recording:
                _copy(row, rec[i // record_every - row0])
            if i == n_total:
                break
            ctx[C_RECORD] = 0.0
        if i == n_total:
            break
        if ev == EV_DIVERGED:
            return float(ev), float(i + 1), 0.0
        if ev != EV_OK:
            # An intermediate stage left the domain: the step crosses the barrier.
            _track_violation(t + dt, scratch, acc, con)
            return float(ev), float(i + 1), sig[S_AMOUNT]
        _rk4_sum(y, k1, k2, k3, k4, dt, yt, n)
        if not _all_finite(yt):
            return float(EV_DIVERGED), float(i + 1), 0.0
        _copy(yt, y)
    return float(EV_OK), float(i_stop), 0.0


@inlined_kernel
def _record(t, xp, i, record_every, rec, row0, row, hold, n_sig, plant_true, env, ap, dxp, acc, con):
    """Complete ``row`` (already holding the loop's state part at ``t``) with the held command,
    the controller's last signals and measurement; store it when step ``i`` is recorded."""
    _track_violation(t, row, acc, con)
    if i % record_every != 0:
        return
    plant_rhs(t, xp, hold[H_U1], hold[H_U2], plant_true, env, ap, dxp, row)
    for j in range(n_sig):
        row[N_LOOP + j] = hold[H_OWN + j]
    m = H_OWN + n_sig  # the measurement the held command came from
    row[O_Y1] = hold[m + MEAS_Y1]
    row[O_Y2] = hold[m + MEAS_Y2]
    row[O_Y1_DOT] = hold[m + MEAS_Y1_DOT]
    row[O_Y2_DOT] = hold[m + MEAS_Y2_DOT]
    _copy(row, rec[i // record_every - row0])


@inlined_kernel
def _plant_rk4(ts, h, xp, u1, u2, plant_true, env, ap, k1, k2, k3, k4, xt, row):
    """One RK4 step of the plant alone from ``(ts, xp)`` over ``h`` with ``(u1, u2)`` held, into ``xt``."""
    # The stages are a loop around one call of the plant, not four inlined copies of it (LLVM's
    # work on those copies was most of the sampled loops' compile time); the same arithmetic.
    ks = (k1, k2, k3, k4)
    for s in range(4):
        if s == 0:
            t_s, src = ts, xp
        else:
            a = rk4_stage_offset(s, h)
            _stage_state(xp, ks[s - 1], a, xt, N_PLANT_STATE)
            t_s, src = ts + a, xt
        plant_rhs(t_s, src, u1, u2, plant_true, env, ap, ks[s], row)
    _rk4_sum(xp, k1, k2, k3, k4, h, xt, N_PLANT_STATE)


def workspace_size(row_width: int, n_controller_state: int = 0) -> int:
    """Length of the ``ws`` buffer of :func:`integrate_sampled` (with the controller's state size)
    and :func:`python_period` (without)."""
    return row_width + W_FIXED + n_controller_state


@inlined_kernel
def _hold_period(k, substeps, dt, xp, n_sig, record_every, rec, row0, acc, hold, model, ws):
    """The plant over control period ``k`` with the command ``hold[0:2]`` held: records and RK4
    substeps at ``dt``. Returns ``(event, step)``: ``EV_OK``, ``EV_DIVERGED`` or a range event at plant step
    ``step``."""
    plant_true, env, ap, ref, con = model[M_PLANT], model[M_ENV], model[M_AP], model[M_REF], model[M_CON]
    nr = rec.shape[1]
    row = ws[W_ROW:W_ROW + nr]
    scratch_ctx = ws[nr + W_CTX:nr + W_CTX + N_CTX]
    dxp = ws[nr + W_DXP:nr + W_DXP + N_PLANT_STATE]
    k1, k2, k3, k4, xt = _rk4_views(ws, nr + W_K1, N_PLANT_STATE)  # W_K1 .. W_XT
    u1 = hold[H_U1]
    u2 = hold[H_U2]
    i0 = k * substeps
    for s in range(substeps):
        i = i0 + s
        ts = i * dt
        ev = _out_of_range(xp, env)
        if ev != EV_OK:
            return ev, i
        m1, m2 = observe(ts, xp, ref, con, env, row, scratch_ctx)
        if not (math.isfinite(m1) and math.isfinite(m2)):
            return EV_DIVERGED, i
        _record(ts, xp, i, record_every, rec, row0, row, hold, n_sig, plant_true, env, ap, dxp, acc, con)
        if not _all_finite(row):
            return EV_DIVERGED, i
        # RK4 of the plant with the held command.
        _plant_rk4(ts, dt, xp, u1, u2, plant_true, env, ap, k1, k2, k3, k4, xt, row)
        if not _all_finite(xt):
            return EV_DIVERGED, i + 1
        for j in range(N_PLANT_STATE):
            xp[j] = xt[j]
    return EV_OK, i0 + substeps


@inlined_kernel
def _sample(k, substeps, dt, xp, model, sp, ss, noise, ctx, ws, nr):
    """The sampling instant ``t_k``: the final state when ``k`` is past the last period (recorded
    with the last command held), else the sensor's measurement into ``ctx`` (with the reference and
    constraint at ``t_k``). Returns ``EV_OK``, ``EV_DIVERGED`` or a range event. ``nr`` is the row's width."""
    env, ref, con = model[M_ENV], model[M_REF], model[M_CON]
    row = ws[W_ROW:W_ROW + nr]
    t = k * substeps * dt
    ev = _out_of_range(xp, env)
    if ev != EV_OK:
        return ev
    m1, m2 = observe(t, xp, ref, con, env, row, ctx)
    if not (math.isfinite(m1) and math.isfinite(m2)):
        return EV_DIVERGED
    meas = ws[nr + W_MEAS:nr + W_MEAS + N_MEAS]
    sense(xp, sp, ss, noise, meas)
    ctx[C_THETA] = meas[MEAS_Y1]
    ctx[C_PSI] = meas[MEAS_Y2]
    ctx[C_THETA_DOT] = meas[MEAS_Y1_DOT]
    ctx[C_PSI_DOT] = meas[MEAS_Y2_DOT]
    ctx[C_RECORD] = 1.0
    return EV_OK


@inlined_kernel
def _record_final(k, substeps, dt, xp, n_sig, record_every, rec, row0, acc, hold, model, ctx, ws):
    """The final state at ``t = k h`` (``k = n_periods``), recorded with the last command held."""
    plant_true, env, ap, ref, con = model[M_PLANT], model[M_ENV], model[M_AP], model[M_REF], model[M_CON]
    nr = rec.shape[1]
    row = ws[W_ROW:W_ROW + nr]
    i = k * substeps
    t = i * dt
    ev = _out_of_range(xp, env)
    if ev != EV_OK:
        return ev
    m1, m2 = observe(t, xp, ref, con, env, row, ctx)
    if not (math.isfinite(m1) and math.isfinite(m2)):
        return EV_DIVERGED
    _record(t, xp, i, record_every, rec, row0, row, hold, n_sig, plant_true, env, ap,
            ws[nr + W_DXP:nr + W_DXP + N_PLANT_STATE], acc, con)
    if not _all_finite(row):
        return EV_DIVERGED
    return EV_OK


@inlined_kernel
def _hold_from(ctx, sig, n_sig, hold):
    hold[H_U1] = sig[S_U1]
    hold[H_U2] = sig[S_U2]
    for j in range(n_sig):
        hold[H_OWN + j] = sig[S_OWN + j]
    m = H_OWN + n_sig
    hold[m + MEAS_Y1] = ctx[C_THETA]
    hold[m + MEAS_Y2] = ctx[C_PSI]
    hold[m + MEAS_Y1_DOT] = ctx[C_THETA_DOT]
    hold[m + MEAS_Y2_DOT] = ctx[C_PSI_DOT]


@inlined_kernel
def _event_amount(ev, xp):
    """The third value a kernel returns for a loop event: the angle for a range event, else 0."""
    if ev == EV_RANGE_PITCH or ev == EV_RANGE_YAW:
        return xp[XP_THETA + (ev - EV_RANGE_PITCH)]
    return 0.0


@njit(_RESULT(_LAW, _A, _A, _I, _I, _I, _I, types.float64, _I, _A2, _I, _A, _MODEL, _A, _A, _A, _A, _A2, _A, _A, _A,
              _A), **OPTIONS)
def integrate_sampled(law, xp, xc, k_start, k_stop, n_periods, substeps, dt, record_every, rec, row0, acc, model, p,
                      work, sp, ss, noise, hold, ctx, sig, ws):
    """Advance the sampled loop over control periods ``k_start`` to ``k_stop`` (``t_k = k h``,
    ``h = substeps dt``).

    At each ``t_k``: the sensor measures ``xp`` (``noise[k - k_start]``), the law computes u
    and ``dxc`` from the measurement, ``xc += h dxc`` (forward Euler), and u is held over the
    ``substeps`` RK4 steps of the plant. ``hold`` keeps ``[u1, u2]``, the controller's
    signals and the measurement between calls; ``ws`` is scratch of :func:`workspace_size`;
    ``model`` the run's fixed vectors (``M_*``).
    Rows are recorded at every ``record_every``-th plant step from the true state, the held
    command and the controller's last signals; after the last period (``k_stop ==
    n_periods``) the final state is recorded too. Returns ``(event, step, amount)`` like
    :func:`integrate_continuous`, ``step`` counted in plant steps.
    """
    con = model[M_CON]
    nc = xc.shape[0]
    nr = rec.shape[1]
    n_sig = sig.shape[0] - S_OWN
    h = substeps * dt
    end = nr + W_FIXED
    dxc = ws[end:end + nc]
    for k in range(k_start, k_stop):
        ev = _sample(k, substeps, dt, xp, model, sp, ss, noise[k - k_start], ctx, ws, nr)
        if ev != EV_OK:
            return float(ev), float(k * substeps), _event_amount(ev, xp)
        ev = law(ctx, p, xc, dxc, sig, work)
        if ev != EV_OK:
            _track_violation(k * substeps * dt, ws[W_ROW:W_ROW + nr], acc, con)
            return float(ev), float(k * substeps), sig[S_AMOUNT]
        if not _all_finite(sig):
            return float(EV_DIVERGED), float(k * substeps), 0.0
        for j in range(nc):
            xc[j] += h * dxc[j]
        _hold_from(ctx, sig, n_sig, hold)
        ev, step = _hold_period(k, substeps, dt, xp, n_sig, record_every, rec, row0, acc, hold, model, ws)
        if ev != EV_OK:
            return float(ev), float(step), _event_amount(ev, xp)
    if k_stop == n_periods:
        ev = _record_final(n_periods, substeps, dt, xp, n_sig, record_every, rec, row0, acc, hold, model, ctx, ws)
        if ev != EV_OK:
            return float(ev), float(n_periods * substeps), _event_amount(ev, xp)
    return float(EV_OK), float(k_stop * substeps), 0.0


@njit(types.UniTuple(types.int64, 2)(_A, _I, _I, _I, types.float64, _I, _A2, _I, _A, _A, _A, _A, _A, _A, _A, _A,
                                     _A, _A, _A, _A), **OPTIONS)
def python_period(xp, k, n_periods, substeps, dt, record_every, rec, row0, acc, plant_true, env, ap, ref, con, sp, ss,
                  noise, hold, ctx, ws):
    """The sampled loop for a controller outside the compiled code (a Python object): the plant
    over period ``k - 1`` with the command in ``hold`` (``k > 0``), then the measurement at ``t_k``
    into ``ctx`` (or, for ``k = n_periods``, the final state). The caller computes the command
    for period ``k`` from ``ctx`` and writes it (and its signals) into ``hold``.
    Returns ``(event, step)``.

    Called once per control period from Python, so it takes the five fixed vectors one by one:
    numba's dispatcher unboxes a tuple argument about 0.2 us slower than five arrays (measured),
    some 4 % of a Python controller's period.
    """
    model = (plant_true, env, ap, ref, con)  # M_* order; free inside the compiled code
    n_sig = hold.shape[0] - N_HOLD_FIXED
    if k > 0:
        ev, step = _hold_period(k - 1, substeps, dt, xp, n_sig, record_every, rec, row0, acc, hold, model, ws)
        if ev != EV_OK:
            return ev, step
    if k == n_periods:
        return _record_final(k, substeps, dt, xp, n_sig, record_every, rec, row0, acc, hold, model, ctx, ws), \
            k * substeps
    return _sample(k, substeps, dt, xp, model, sp, ss, noise, ctx, ws, rec.shape[1]), k * substeps


@njit(types.int64(_LAW, types.float64, _A, _A, _A, _A, _A, _A, _A, _A, _A, _A, _A, _A), **OPTIONS)
def evaluate_continuous(law, t, y, plant_true, env, ap, ref, con, p, work, sig, dy, row, ctx):
    """One evaluation of the continuous loop at ``(t, y)`` (outside the hot loop, but called per
    point by ``solve_ivp``: the vectors one by one, as in :func:`python_period`): the event code;
    ``dy``, ``row``, ``sig`` and ``ctx`` are written."""
    ctx[C_RECORD] = 1.0
    return continuous_rhs(t, y, law, plant_true, env, ap, ref, con, p, ctx, sig, work, dy, row)


#: Length of the ``ws`` buffer of :func:`advance_plant`.
ADVANCE_WORKSPACE = N_LOOP + N_RK4_VECTORS * N_PLANT_STATE


@njit(types.int64(_A, types.float64, types.float64, types.float64, types.float64, types.float64, _A, _A, _A, _A),
      **OPTIONS)
def advance_plant(xp, t0, t1, dt, u1, u2, plant_true, env, ap, ws):
    """The true plant alone (with actuator and thrust map) from ``t0`` to ``t1`` with ``(u1, u2)`` held:
    RK4 in ``ceil((t1 - t0) / dt)`` equal steps of at most ``dt``, ``xp`` advanced in place. For a
    plant clocked from outside (the digital twin of :mod:`heli2dof.rig.twin`, which advances by the
    wall-clock time that passed); the same :func:`plant_rhs` as both loops. ``ws`` is scratch of
    :data:`ADVANCE_WORKSPACE`. Returns ``EV_OK``, or ``EV_DIVERGED`` (``xp`` then unchanged)."""
    if not t1 > t0:
        return EV_OK
    n = int(math.ceil((t1 - t0) / dt - 1e-9))
    if n < 1:
        n = 1
    h = (t1 - t0) / n
    row = ws[W_ROW:W_ROW + N_LOOP]
    k1, k2, k3, k4, xt = _rk4_views(ws, W_ROW + N_LOOP, N_PLANT_STATE)
    for s in range(n):
        _plant_rk4(t0 + s * h, h, xp, u1, u2, plant_true, env, ap, k1, k2, k3, k4, xt, row)
        if not _all_finite(xt):
            return EV_DIVERGED
        _copy(xt, xp)
    return EV_OK
