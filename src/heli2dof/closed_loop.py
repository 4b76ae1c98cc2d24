"""The compiled closed loop: one right-hand side, one fixed-step RK4 integrator.

State vector ``y`` (all of it integrated together, NOTES 2)::

    y[0:2]   x1 = [Theta, Psi]          plant (3)
    y[2:4]   x2 = [Theta', Psi']        plant (4)
    y[4:6]   varrho                     observer (26)
    y[6:8]   alpha_M                    DSC filter (40)
    y[8:]    W_hat, row-major (nodes,2) adaptive law (46)

:func:`closed_loop` evaluates the derivative *and* every signal the paper plots into
``out`` (indices ``O_*``, names :data:`OUTPUT_NAMES`). The RK4 integrator reuses the
first-stage evaluation as the recorded sample, so recording costs almost nothing
(``||W_hat||`` is computed only for recorded samples). The
same function is the right-hand side given to ``scipy.integrate.solve_ivp`` in the
tests: the dynamics exist once. ``NUMBA_DISABLE_JIT=1`` runs all of it as plain
Python for debugging.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import inlined_kernel, kernel

from .approximators import INPUT_DIM, fls_basis, network_output, rbf_basis, weight_norm, weight_update
from .atvblf import atvblf_bound, atvblf_cross, atvblf_virtual_control
from .barrier import barrier, barrier_margin, barrier_partials
from .controller import (
    CTL_ATV_BETA, CTL_ATV_P, CTL_ATV_WIDE, CTL_BARRIER, CTL_BASIS, CTL_DO_INPUT, CTL_GAIN_W, CTL_K1_1, CTL_K1_2, CTL_K2_1,
    CTL_K2_2, CTL_LAW, CTL_LIN, CTL_MD1, CTL_MD2, CTL_SIGMA_W, CTL_TAU, CTL_USE_NETWORK, CTL_USE_OBSERVER,
    CTL_VARIANCE, control_law, dsc_filter_rate, virtual_control,
)
from .linear import lqr_control, pid_control
from .observer import observer_estimate, observer_rate
from .plant import disturbance, plant_terms, saturation
from .reference import reference
from .time_shift import CON_MU1, CON_MU2, CON_ORDER, CON_TX, CON_TY, constraint_bounds, time_shift

# Environment vector: actuator limits and disturbance scale.
ENV_UMIN1, ENV_UMIN2, ENV_UMAX1, ENV_UMAX2, ENV_DIST_SCALE = range(5)
N_ENV_PARAMS = 5

# State layout.
Y_X1, Y_X2, Y_VARRHO, Y_ALPHA_M, Y_W = 0, 2, 4, 6, 8

#: Names of the recorded signals, in the order of the ``O_*`` indices.
OUTPUT_NAMES = (
    "theta", "psi", "theta_dot", "psi_dot",
    "theta_d", "psi_d", "theta_d_dot", "psi_d_dot", "theta_d_ddot", "psi_d_ddot",
    "e11", "e12", "xi1", "xi2", "omega", "omega_dot",
    "Qf1", "Qf2", "Qg1", "Qg2",
    "u1", "u2", "su1", "su2", "Dhat1", "Dhat2", "W_norm",
    "alpha1", "alpha2", "e21", "e22", "d1", "d2", "margin1", "margin2",
)
(O_THETA, O_PSI, O_THETA_DOT, O_PSI_DOT,
 O_THETA_D, O_PSI_D, O_THETA_D_DOT, O_PSI_D_DOT, O_THETA_D_DDOT, O_PSI_D_DDOT,
 O_E11, O_E12, O_XI1, O_XI2, O_OMEGA, O_OMEGA_DOT,
 O_QF1, O_QF2, O_QG1, O_QG2,
 O_U1, O_U2, O_SU1, O_SU2, O_DHAT1, O_DHAT2, O_WNORM,
 O_ALPHA1, O_ALPHA2, O_E21, O_E22, O_D1, O_D2, O_MARGIN1, O_MARGIN2) = range(len(OUTPUT_NAMES))
N_OUT = len(OUTPUT_NAMES)

# Event codes returned by the kernels.
EV_OK, EV_VIOLATED_PITCH, EV_VIOLATED_YAW, EV_DIVERGED = 0, 1, 2, 3


@inlined_kernel
def closed_loop(t, y, plant_true, plant_nom, env, ref, con, ctl, centres, work, dy, out):
    """Closed-loop derivative ``dy = f(t, y)`` and the recorded signals ``out``.

    ``work`` is scratch of length ``INPUT_DIM + nodes`` (network input X, then H(X));
    a buffer rather than a tuple because indexing a tuple by a loop variable is slow
    in numba.

    Returns an event code: ``EV_OK``; ``EV_VIOLATED_PITCH`` / ``EV_VIOLATED_YAW`` when a
    barrier controller's error leaves its barrier's domain (``-Q_g < omega z < Q_f`` for
    (18), ``-Q_g < z < Q_f`` for ATVBLF; controllers without a barrier run on and the
    margins record it); ``EV_DIVERGED`` for a non-finite state. On an event ``dy`` is not
    written and ``out`` holds the time-domain signals and margins computed so far.
    """
    th, ps, thd, psd = y[0], y[1], y[2], y[3]

    # Reference and constraint (Section IV, (16), bounds).
    xd1, xd2, xdd1, xdd2, xddd1, xddd2 = reference(t, ref)
    om, om_dot = time_shift(t, con[CON_TX], con[CON_TY], con[CON_MU1], con[CON_MU2], con[CON_ORDER])
    qf1, qf1_dot, qf2, qf2_dot, qg1, qg1_dot, qg2, qg2_dot = constraint_bounds(t, con)

    z1 = th - xd1
    z2 = ps - xd2
    law = ctl[CTL_LAW]
    bar = ctl[CTL_BARRIER]
    if law == 0.0 and bar == 1.0:
        # ATVBLF: its bounds -k_a < z < k_b are active for all t (k = Q + wide (1 - omega), atvblf.atvblf_bound)
        wide = ctl[CTL_ATV_WIDE]
        m1 = barrier_margin(z1, 1.0, qf1 + wide * (1.0 - om), qg1 + wide * (1.0 - om))
        m2 = barrier_margin(z2, 1.0, qf2 + wide * (1.0 - om), qg2 + wide * (1.0 - om))
    else:
        # the scenario's prescribed constraint -Q_g < omega z < Q_f
        m1 = barrier_margin(z1, om, qf1, qg1)
        m2 = barrier_margin(z2, om, qf2, qg2)
    out[O_THETA] = th
    out[O_PSI] = ps
    out[O_THETA_DOT] = thd
    out[O_PSI_DOT] = psd
    out[O_THETA_D] = xd1
    out[O_PSI_D] = xd2
    out[O_THETA_D_DOT] = xdd1
    out[O_PSI_D_DOT] = xdd2
    out[O_THETA_D_DDOT] = xddd1
    out[O_PSI_D_DDOT] = xddd2
    out[O_E11] = z1
    out[O_E12] = z2
    out[O_OMEGA] = om
    out[O_OMEGA_DOT] = om_dot
    out[O_QF1] = qf1
    out[O_QF2] = qf2
    out[O_QG1] = qg1
    out[O_QG2] = qg2
    out[O_MARGIN1] = m1
    out[O_MARGIN2] = m2
    if not (math.isfinite(m1) and math.isfinite(m2)):
        return EV_DIVERGED  # a non-finite state is a blow-up, not a constraint violation
    # Only a barrier stops the run when its domain is left: without one (no barrier, PID,
    # LQR) the run goes on and the margins record the violation.
    if law == 0.0 and bar != 2.0:
        if not m1 > 0.0:
            return EV_VIOLATED_PITCH
        if not m2 > 0.0:
            return EV_VIOLATED_YAW
    b1, b2, n11, n12, n21, n22 = plant_terms(plant_nom, th, ps, thd, psd)
    if law == 0.0:
        su1, su2 = _backstepping(t, y, z1, z2, om, om_dot, qf1, qf1_dot, qf2, qf2_dot, qg1, qg1_dot, qg2,
                                 qg2_dot, xd1, xd2, xdd1, xdd2, b1, b2, n11, n12, n21, n22,
                                 env, ctl, centres, work, dy, out)
    else:
        i1 = y[Y_VARRHO]
        i2 = y[Y_VARRHO + 1]
        dz1 = thd - xdd1
        dz2 = psd - xdd2
        g = ctl[CTL_LIN:CTL_LIN + 12]
        if law == 1.0:
            u1, u2 = pid_control(plant_nom, th, n11, n12, n21, n22, z1, z2, dz1, dz2, i1, i2, xddd1, xddd2, g)
        else:
            u1, u2 = lqr_control(plant_nom, xd1, xd2, xdd1, xdd2, xddd1, xddd2, z1, z2, dz1, dz2, i1, i2, g)
        su1 = saturation(u1, env[ENV_UMIN1], env[ENV_UMAX1])
        su2 = saturation(u2, env[ENV_UMIN2], env[ENV_UMAX2])
        hold = su1 != u1 or su2 != u2  # conditional integration (anti-windup)
        dy[Y_VARRHO] = 0.0 if hold else z1
        dy[Y_VARRHO + 1] = 0.0 if hold else z2
        for j in range(Y_ALPHA_M, y.shape[0]):
            dy[j] = 0.0
        out[O_XI1] = z1
        out[O_XI2] = z2
        out[O_U1] = u1
        out[O_U2] = u2
        out[O_SU1] = su1
        out[O_SU2] = su2
        out[O_DHAT1] = 0.0
        out[O_DHAT2] = 0.0
        out[O_ALPHA1] = xdd1
        out[O_ALPHA2] = xdd2
        out[O_E21] = dz1
        out[O_E22] = dz2

    # True plant (3)-(4): perturbed parameters, saturated input, disturbance.
    tb1, tb2, tn11, tn12, tn21, tn22 = plant_terms(plant_true, th, ps, thd, psd)
    d1, d2 = disturbance(t, env[ENV_DIST_SCALE])
    dy[Y_X1] = thd
    dy[Y_X1 + 1] = psd
    dy[Y_X2] = tb1 + tn11 * su1 + tn12 * su2 + d1
    dy[Y_X2 + 1] = tb2 + tn21 * su1 + tn22 * su2 + d2
    out[O_D1] = d1
    out[O_D2] = d2
    return EV_OK


@inlined_kernel
def _backstepping(t, y, z1, z2, om, om_dot, qf1, qf1_dot, qf2, qf2_dot, qg1, qg1_dot, qg2, qg2_dot,
                  xd1, xd2, xdd1, xdd2, b1, b2, n11, n12, n21, n22, env, ctl, centres, work, dy, out):
    """The paper's design and its variants: writes the controller's state derivatives and
    outputs; returns the applied input ``(S(u1), S(u2))``."""
    th, ps, thd, psd = y[0], y[1], y[2], y[3]
    bar = ctl[CTL_BARRIER]
    k1_1 = ctl[CTL_K1_1]
    k1_2 = ctl[CTL_K1_2]
    if bar == 0.0:
        # Barrier (18), partials (33), virtual control (38); the law cancels beta e1 (45).
        e1_1 = barrier(z1, om, qf1, qg1)
        e1_2 = barrier(z2, om, qf2, qg2)
        be1, ep1, ps1, ga1 = barrier_partials(z1, om, qf1, qg1)
        be2, ep2, ps2, ga2 = barrier_partials(z2, om, qf2, qg2)
        al1 = virtual_control(k1_1, e1_1, be1, ep1, ps1, ga1, om_dot, qf1_dot, qg1_dot, xdd1)
        al2 = virtual_control(k1_2, e1_2, be2, ep2, ps2, ga2, om_dot, qf2_dot, qg2_dot, xdd2)
        c1 = be1 * e1_1
        c2 = be2 * e1_2
    elif bar == 1.0:
        # ATVBLF (Tee, Ren, Ge 2011) with k_b = Q_f, k_a = Q_g, widened by wide (1 - omega).
        p = ctl[CTL_ATV_P]
        beta = ctl[CTL_ATV_BETA]
        wide = ctl[CTL_ATV_WIDE]
        kb1, kb1_dot = atvblf_bound(qf1, qf1_dot, om, om_dot, wide)
        ka1, ka1_dot = atvblf_bound(qg1, qg1_dot, om, om_dot, wide)
        kb2, kb2_dot = atvblf_bound(qf2, qf2_dot, om, om_dot, wide)
        ka2, ka2_dot = atvblf_bound(qg2, qg2_dot, om, om_dot, wide)
        e1_1 = atvblf_cross(z1, ka1, kb1, p)
        e1_2 = atvblf_cross(z2, ka2, kb2, p)
        al1 = atvblf_virtual_control(z1, ka1, kb1, ka1_dot, kb1_dot, k1_1, beta, xdd1)
        al2 = atvblf_virtual_control(z2, ka2, kb2, ka2_dot, kb2_dot, k1_2, beta, xdd2)
        c1 = e1_1
        c2 = e1_2
    else:
        # No barrier: plain backstepping on z1, V1 = z1^2 / 2.
        e1_1 = z1
        e1_2 = z2
        al1 = xdd1 - k1_1 * z1
        al2 = xdd2 - k1_2 * z2
        c1 = z1
        c2 = z2
    e2_1 = thd - al1  # (23)
    e2_2 = psd - al2

    # DSC filter (40).
    tau = ctl[CTL_TAU]
    dam1 = dsc_filter_rate(al1, y[Y_ALPHA_M], tau)
    dam2 = dsc_filter_rate(al2, y[Y_ALPHA_M + 1], tau)

    # Network (12) or Wang FLS basis on X = [x1, x2, x_d, x_d'], and its output W^T H.
    nodes = centres.shape[0]
    w = y[Y_W:Y_W + 2 * nodes]
    dw = dy[Y_W:Y_W + 2 * nodes]
    md1 = ctl[CTL_MD1]
    md2 = ctl[CTL_MD2]
    use_net = ctl[CTL_USE_NETWORK] != 0.0
    if use_net:
        x_in = work[:INPUT_DIM]
        h = work[INPUT_DIM:]
        x_in[0] = th
        x_in[1] = ps
        x_in[2] = thd
        x_in[3] = psd
        x_in[4] = xd1
        x_in[5] = xd2
        x_in[6] = xdd1
        x_in[7] = xdd2
        if ctl[CTL_BASIS] == 0.0:
            rbf_basis(x_in, centres, ctl[CTL_VARIANCE], h)
        else:
            fls_basis(x_in, centres, ctl[CTL_VARIANCE], h)
        wh1, wh2 = network_output(w, h)
        weight_update(h, w, e2_1, e2_2, md1, md2, ctl[CTL_GAIN_W], ctl[CTL_SIGMA_W], dw)  # (46)
    else:
        wh1 = 0.0
        wh2 = 0.0
        for j in range(dw.shape[0]):
            dw[j] = 0.0

    # Observer estimate (25); without the observer the law does not use it.
    dh1 = observer_estimate(y[Y_VARRHO], md1, thd)
    dh2 = observer_estimate(y[Y_VARRHO + 1], md2, psd)
    obs = ctl[CTL_USE_OBSERVER] != 0.0
    u1, u2 = control_law(b1, b2, n11, n12, n21, n22, wh1 / md1, wh2 / md2, c1, c2,
                         dh1 if obs else 0.0, dh2 if obs else 0.0, dam1, dam2,
                         ctl[CTL_K2_1], ctl[CTL_K2_2], e2_1, e2_2)  # (45)
    su1 = saturation(u1, env[ENV_UMIN1], env[ENV_UMAX1])  # (8)
    su2 = saturation(u2, env[ENV_UMIN2], env[ENV_UMAX2])

    # Observer ODE (26) with the input it is configured to see.
    if ctl[CTL_DO_INPUT] == 0.0:
        uo1, uo2 = u1, u2
    else:
        uo1, uo2 = su1, su2
    dy[Y_VARRHO] = observer_rate(md1, b1, n11 * uo1 + n12 * uo2, dh1, wh1, e2_1)
    dy[Y_VARRHO + 1] = observer_rate(md2, b2, n21 * uo1 + n22 * uo2, dh2, wh2, e2_2)
    dy[Y_ALPHA_M] = dam1
    dy[Y_ALPHA_M + 1] = dam2

    out[O_XI1] = e1_1
    out[O_XI2] = e1_2
    out[O_U1] = u1
    out[O_U2] = u2
    out[O_SU1] = su1
    out[O_SU2] = su2
    out[O_DHAT1] = dh1
    out[O_DHAT2] = dh2
    out[O_ALPHA1] = al1
    out[O_ALPHA2] = al2
    out[O_E21] = e2_1
    out[O_E22] = e2_2
    return su1, su2


@kernel
def _all_finite(v):
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@kernel
def integrate(y, i_start, i_stop, n_total, dt, record_every, rec,
              plant_true, plant_nom, env, ref, con, ctl, centres):
    """Advance ``y`` in place by RK4 from step ``i_start`` to ``i_stop`` (``t_i = i dt``).

    The sample at step ``i`` is written to ``rec[i // record_every]`` when
    ``i % record_every == 0``; when ``i_stop == n_total`` the final state is evaluated
    (and recorded if aligned) too. Stops at the first event.

    Returns
    -------
    (event, step, amount) : (int, int, float)
        ``event`` is an ``EV_*`` code; ``step`` the index at which it happened (the
        rows recorded before it are valid) or ``i_stop`` when none did; ``amount`` by
        how much the barrier's domain was left (rad, ``> 0``) for a violation, else 0.
    """
    n = y.shape[0]
    nodes = centres.shape[0]
    h = np.empty(INPUT_DIM + nodes)
    out = np.empty(N_OUT)
    scratch = np.empty(N_OUT)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    yt = np.empty(n)
    last = i_stop + 1 if i_stop == n_total else i_stop
    for i in range(i_start, last):
        t = i * dt
        ev = closed_loop(t, y, plant_true, plant_nom, env, ref, con, ctl, centres, h, k1, out)
        if ev == EV_DIVERGED:
            return ev, i, 0.0
        if ev != EV_OK:
            m = out[O_MARGIN1] if ev == EV_VIOLATED_PITCH else out[O_MARGIN2]
            return ev, i, -m
        if not _all_finite(out):
            return EV_DIVERGED, i, 0.0
        if i % record_every == 0:
            out[O_WNORM] = weight_norm(y[Y_W:])  # only needed on recorded samples
            rec[i // record_every, :] = out
        if i == n_total:
            break
        for j in range(n):
            yt[j] = y[j] + 0.5 * dt * k1[j]
        ev = closed_loop(t + 0.5 * dt, yt, plant_true, plant_nom, env, ref, con, ctl, centres, h, k2, scratch)
        if ev == EV_OK:
            for j in range(n):
                yt[j] = y[j] + 0.5 * dt * k2[j]
            ev = closed_loop(t + 0.5 * dt, yt, plant_true, plant_nom, env, ref, con, ctl, centres, h, k3, scratch)
        if ev == EV_OK:
            for j in range(n):
                yt[j] = y[j] + dt * k3[j]
            ev = closed_loop(t + dt, yt, plant_true, plant_nom, env, ref, con, ctl, centres, h, k4, scratch)
        if ev == EV_DIVERGED:
            return ev, i + 1, 0.0
        if ev != EV_OK:
            # An intermediate stage left the domain: the step crosses the barrier.
            m = scratch[O_MARGIN1] if ev == EV_VIOLATED_PITCH else scratch[O_MARGIN2]
            return ev, i + 1, -m
        for j in range(n):
            yt[j] = y[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if not _all_finite(yt):
            return EV_DIVERGED, i + 1, 0.0
        y[:] = yt
    return EV_OK, i_stop, 0.0


@kernel
def evaluate(t, y, plant_true, plant_nom, env, ref, con, ctl, centres):
    """``(event, dy, out)`` at one point; the allocating form used outside the hot loop."""
    dy = np.zeros(y.shape[0])
    out = np.zeros(N_OUT)
    h = np.empty(INPUT_DIM + centres.shape[0])
    ev = closed_loop(t, y, plant_true, plant_nom, env, ref, con, ctl, centres, h, dy, out)
    out[O_WNORM] = weight_norm(y[Y_W:])
    return ev, dy, out
