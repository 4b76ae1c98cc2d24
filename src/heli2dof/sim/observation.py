"""The observation of the closed loop: reference, time shift, bounds and constraint margins at an
instant, into the controller's ``ctx`` (:func:`observe_context`) and the recorded row
(:func:`observed_row`); :func:`observe` does both, as the one-run loop, the rig runtime, the
gymnasium environment and :class:`~heli2dof.sim.compose.ComposedLoop` use it. The lane loops
(:mod:`heli2dof.sim.ensemble_loop`) run the two parts as separate passes over the runs, and compute
the part that depends on time alone (:func:`time_terms`) once when every run of a batch shares it."""

from __future__ import annotations

from .._jit import inlined_kernel
from ..layout import (
    C_OMEGA, C_OMEGA_DOT, C_PSI, C_PSI_DOT, C_QF1, C_QF1_DOT, C_QF2, C_QF2_DOT, C_QG1, C_QG1_DOT, C_QG2, C_QG2_DOT,
    C_T, C_THETA, C_THETA_DOT, C_UMAX1, C_UMAX2, C_UMIN1, C_UMIN2, C_XD1, C_XD2, C_XD_DDOT1, C_XD_DDOT2, C_XD_DOT1,
    C_XD_DOT2, CON_MU1, CON_MU2, CON_ORDER, CON_TX, CON_TY, ENV_UMAX1, ENV_UMAX2, ENV_UMIN1, ENV_UMIN2, O_E11, O_E12,
    O_MARGIN1, O_MARGIN2, O_OMEGA, O_OMEGA_DOT, O_PSI, O_PSI_D, O_PSI_D_DDOT, O_PSI_D_DOT, O_PSI_DOT, O_QF1, O_QF2,
    O_QG1, O_QG2, O_THETA, O_THETA_D, O_THETA_D_DDOT, O_THETA_D_DOT, O_THETA_DOT, O_Y1, O_Y1_DOT, O_Y2, O_Y2_DOT,
    XP_PSI, XP_PSI_DOT, XP_THETA, XP_THETA_DOT,
)
from ..model.barrier import barrier_margin
from ..model.reference import reference
from ..model.time_shift import constraint_bounds, time_shift


@inlined_kernel
def time_terms(t, ref, con, order):
    """What the observation at ``t`` takes from time and the run's reference and constraint
    vectors alone, not from the state: the reference ``(x_d1, x_d2, x_d1', x_d2', x_d1'', x_d2'')``
    (Section IV), the time shift ``(omega, omega')`` (16) and the bounds ``(Q_f1, Q_f1', Q_f2,
    Q_f2', Q_g1, Q_g1', Q_g2, Q_g2')``, as one 16-tuple. ``order`` is as in :func:`observe_context`.
    The lane loops compute it once for a batch whose runs share ``ref`` and ``con``."""
    return (reference(t, ref)  # Section IV
            + time_shift(t, con[CON_TX], con[CON_TY], con[CON_MU1], con[CON_MU2], order)  # (16)
            + constraint_bounds(t, con))


@inlined_kernel
def context_from_terms(t, xp, env, terms, ctx):
    """``ctx`` at ``t`` from the true state ``xp`` (the measurement), the input limits of ``env``
    and the :func:`time_terms` at ``t``; returns the constraint margins ``(m1, m2)``."""
    xd1, xd2, xdd1, xdd2, xddd1, xddd2, om, om_dot, qf1, qf1_dot, qf2, qf2_dot, qg1, qg1_dot, qg2, qg2_dot = terms
    th, ps, thd, psd = xp[XP_THETA], xp[XP_PSI], xp[XP_THETA_DOT], xp[XP_PSI_DOT]
    m1 = barrier_margin(th - xd1, om, qf1, qg1)
    m2 = barrier_margin(ps - xd2, om, qf2, qg2)
    ctx[C_T] = t
    ctx[C_THETA] = th
    ctx[C_PSI] = ps
    ctx[C_THETA_DOT] = thd
    ctx[C_PSI_DOT] = psd
    ctx[C_XD1] = xd1
    ctx[C_XD2] = xd2
    ctx[C_XD_DOT1] = xdd1
    ctx[C_XD_DOT2] = xdd2
    ctx[C_XD_DDOT1] = xddd1
    ctx[C_XD_DDOT2] = xddd2
    ctx[C_OMEGA] = om
    ctx[C_OMEGA_DOT] = om_dot
    ctx[C_QF1] = qf1
    ctx[C_QF1_DOT] = qf1_dot
    ctx[C_QF2] = qf2
    ctx[C_QF2_DOT] = qf2_dot
    ctx[C_QG1] = qg1
    ctx[C_QG1_DOT] = qg1_dot
    ctx[C_QG2] = qg2
    ctx[C_QG2_DOT] = qg2_dot
    ctx[C_UMIN1] = env[ENV_UMIN1]
    ctx[C_UMIN2] = env[ENV_UMIN2]
    ctx[C_UMAX1] = env[ENV_UMAX1]
    ctx[C_UMAX2] = env[ENV_UMAX2]
    return m1, m2


@inlined_kernel
def observe_context(t, xp, ref, con, env, ctx, order):
    """Reference, constraint and true state at ``t`` into ``ctx`` (with the true state as the
    measurement); returns the constraint margins ``(m1, m2)``. ``order`` is the constraint's
    ``con[CON_ORDER]`` (the m of (16)), an argument so that the lane loops can pass the usual 2
    as a constant (a vectorised loop computes every branch of the time shift's powers for every
    run: ``pow`` for a general order, which dominated its cost). :func:`observe` without the row:
    the lane loops write the row in a pass of their own (:func:`observed_row`), so that this pass
    writes one array and LLVM can vectorise it across runs."""
    return context_from_terms(t, xp, env, time_terms(t, ref, con, order), ctx)


@inlined_kernel
def observed_row(xp, ctx, m1, m2, row):
    """The loop part of ``row`` (the state, reference, errors, time shift, bounds, margins) from the
    state ``xp``, the ``ctx`` that :func:`observe_context` wrote at the same instant and its
    margins: the values :func:`observe` writes, bit for bit (the errors ``z = y - x_d`` are the
    same subtraction)."""
    th, ps = xp[XP_THETA], xp[XP_PSI]
    row[O_THETA] = th
    row[O_PSI] = ps
    row[O_THETA_DOT] = xp[XP_THETA_DOT]
    row[O_PSI_DOT] = xp[XP_PSI_DOT]
    row[O_THETA_D] = ctx[C_XD1]
    row[O_PSI_D] = ctx[C_XD2]
    row[O_THETA_D_DOT] = ctx[C_XD_DOT1]
    row[O_PSI_D_DOT] = ctx[C_XD_DOT2]
    row[O_THETA_D_DDOT] = ctx[C_XD_DDOT1]
    row[O_PSI_D_DDOT] = ctx[C_XD_DDOT2]
    row[O_E11] = th - ctx[C_XD1]
    row[O_E12] = ps - ctx[C_XD2]
    row[O_OMEGA] = ctx[C_OMEGA]
    row[O_OMEGA_DOT] = ctx[C_OMEGA_DOT]
    row[O_QF1] = ctx[C_QF1]
    row[O_QF2] = ctx[C_QF2]
    row[O_QG1] = ctx[C_QG1]
    row[O_QG2] = ctx[C_QG2]
    row[O_MARGIN1] = m1
    row[O_MARGIN2] = m2
    row[O_Y1] = th
    row[O_Y2] = ps
    row[O_Y1_DOT] = xp[XP_THETA_DOT]
    row[O_Y2_DOT] = xp[XP_PSI_DOT]


@inlined_kernel
def observe(t, xp, ref, con, env, row, ctx):
    """Reference, constraint and true state at ``t`` into ``row`` (loop part) and ``ctx``
    (with the true state as the measurement); returns the constraint margins ``(m1, m2)``."""
    m1, m2 = observe_context(t, xp, ref, con, env, ctx, con[CON_ORDER])
    observed_row(xp, ctx, m1, m2, row)
    return m1, m2
