"""The paper's controller: virtual control (38), DSC filter (40), control law (45), with the
RBF network (12)/(46) and the disturbance observer (25)-(26); and its variants.

Readings adopted:

* NOTES 1.5: the term printed ``rho^T beta`` in (45) is ``beta e1``; it cancels the
  cross term ``e1^T beta e2`` of (39) in V2' (44). Writing V2' out: with (45),
  ``e2' = -k2 e2 - beta e1 + ...`` so ``e1^T beta e2 - e2^T beta e1 = 0`` (beta is diagonal).
* NOTES 1.6: ``e2 = x2 - alpha`` (23); ``rho = alpha_M - alpha``; ``alpha_M(0) = alpha(0)``;
  and the ``alpha_M'`` in (45) is the filter output rate ``-rho / tau``, so alpha is
  never differentiated.

Variants, by ``[controller]`` keys: ``basis = "fls"`` (FLS comparison, a Wang grid fuzzy
logic system), ``barrier = "atvblf"`` (Tee-Ren-Ge, :mod:`heli2dof.controllers.atvblf`, with
``atvblf_wide`` its wide-bound variant) or ``"none"``
(backstepping on z1), ``observer = false``, ``network = false``, ``do_input``.

Controller state ``xc`` (:func:`backstepping_law`; slots ``XC_*`` of :mod:`heli2dof.layout`)::

    XC_VARRHOS   varrho     observer (26)
    XC_ALPHA_MS  alpha_M    DSC filter (40)
    XC_WS        W_hat      adaptive law (46), row-major (nodes, 2)

In the sampled loop all three advance by forward Euler at the control period from the
sampled measurement (see :mod:`heli2dof.controllers.base`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import OPTIONS, inlined_kernel, kernel
from ..model.barrier import barrier, barrier_margin, barrier_partials
from ..model.plant import plant_terms, saturation, solve2
from .approximators import (
    INPUT_DIM, fls_basis, fls_width, grid_centres, network_output, rbf_basis_diagonal, weight_norm, weight_update,
)
from .atvblf import atvblf_bound, atvblf_cross, atvblf_virtual_control
from ..errors import BarrierDomainError
from ..layout import (  # noqa: F401 (P_*, XC_*, G_* re-exported: the law's layouts)
    AXES, BACKSTEPPING_SIGNALS, BW_B1, BW_B2, BW_C1, BW_C2, BW_DAM1, BW_DAM2, BW_DIRECT, BW_DMIN, BW_H, BW_HQ,
    BW_N11, BW_N12, BW_N21, BW_N22, BW_RQ, BW_SUM, BW_WH1, BW_WH2, BW_X, C_OMEGA, C_OMEGA_DOT, C_PSI, C_PSI_DOT, C_QF1, C_QF1_DOT, C_QF2, C_QF2_DOT, C_QG1,
    C_QG1_DOT, C_QG2, C_QG2_DOT, C_RECORD, C_T, C_THETA, C_THETA_DOT, C_UMAX1, C_UMAX2, C_UMIN1, C_UMIN2, C_XD1,
    C_XD2, C_XD_DOT1, C_XD_DOT2, CTX_Y_DOT, G_ALPHA1, G_ALPHA2, G_DHAT1, G_DHAT2, G_E21, G_E22, G_WNORM, G_XI1,
    G_XI2, N_AXES, NET_PSI, NET_PSI_DOT, NET_THETA, NET_THETA_DOT, NET_XD1, NET_XD2, NET_XD_DOT1, NET_XD_DOT2,
    P_ATV_BETA, P_ATV_P, P_ATV_WIDE, P_BARRIER, P_BASIS, P_CENTRES, P_DO_INPUT, P_DV, P_GAIN_W, P_K1_1, P_K1_2,
    P_K2_1, P_K2_2, P_MD1, P_MD2, P_NODES, P_PLANT, P_RATIO, P_SIGMA_W, P_TAU, P_USE_NETWORK, P_USE_OBSERVER, P_V0,
    P_VARIANCE, S_AMOUNT, S_OWN, S_U1, S_U2, XC_ALPHA_M, XC_ALPHA_M1, XC_ALPHA_M2, XC_ALPHA_MS, XC_VARRHO,
    XC_VARRHO1, XC_VARRHO2, XC_VARRHOS, XC_W, XC_WS,
)
from .base import EV_OK, EV_VIOLATED_PITCH, EV_VIOLATED_YAW, LAW_SIGNATURE, ControllerSpec
from .observer import DO_INPUT_CODES, observer_estimate, observer_rate

from ..codes import BARRIER_CODES, BASIS_CODES  # noqa: E402 - the structural options' codes in p

#: Names of sig[S_OWN:] (the ``G_*`` slots of :mod:`heli2dof.layout`).
SIGNALS = BACKSTEPPING_SIGNALS


@kernel
def virtual_control(k1, e1, beta, epsilon, psi, gamma, omega_dot, qf_dot, qg_dot, xd_dot):
    """Virtual control alpha of (38) for one axis (beta, ... are diagonal)::

        alpha = -beta^-1 (k1 e1 + epsilon omega' - psi Q_f' + gamma Q_g') + x_d'
    """
    return -(k1 * e1 + epsilon * omega_dot - psi * qf_dot + gamma * qg_dot) / beta + xd_dot


@kernel
def dsc_filter_rate(alpha, alpha_m, tau):
    """First-order filter (40): ``alpha_M' = (alpha - alpha_M) / tau = -rho / tau``."""
    return (alpha - alpha_m) / tau


@kernel
def control_law(b1, b2, n11, n12, n21, n22, nn1, nn2, cross1, cross2,
                dh1, dh2, dam1, dam2, k2_1, k2_2, e2_1, e2_2):
    """Adaptive NN control law (45) with the reading ``beta e1`` (NOTES 1.5)::

        u = N^-1 [ -B - M_D^-1 W^T H - beta e1 - D_hat + alpha_M' - k2 e2 ]

    ``nn1, nn2`` are the already-scaled network terms ``M_D^-1 W^T H``; ``cross`` is the
    coefficient of e2 in V1' that the law cancels: ``beta e1`` for the barrier (18),
    ``dV1/dz`` for the ATVBLF comparison, ``z`` without a barrier.
    """
    r1 = -b1 - nn1 - cross1 - dh1 + dam1 - k2_1 * e2_1
    r2 = -b2 - nn2 - cross2 - dh2 + dam2 - k2_2 * e2_2
    return solve2(n11, n12, n21, n22, r1, r2)


@inlined_kernel
def domain_event(ctx, p, sig):
    """``EV_OK``, or ``EV_VIOLATED_PITCH`` / ``EV_VIOLATED_YAW`` with by how much in ``sig[S_AMOUNT]``
    when the measured error is outside the law's barrier domain: a barrier law cannot act there
    ((18) on omega z; ATVBLF on z with its bounds k = Q + wide (1 - omega), active for all t)."""
    bar = p[P_BARRIER]
    if bar == 2.0:
        return EV_OK
    om = ctx[C_OMEGA]
    z1 = ctx[C_THETA] - ctx[C_XD1]
    z2 = ctx[C_PSI] - ctx[C_XD2]
    if bar == 0.0:
        m1 = barrier_margin(z1, om, ctx[C_QF1], ctx[C_QG1])
        m2 = barrier_margin(z2, om, ctx[C_QF2], ctx[C_QG2])
    else:
        widen = p[P_ATV_WIDE] * (1.0 - om)
        m1 = barrier_margin(z1, 1.0, ctx[C_QF1] + widen, ctx[C_QG1] + widen)
        m2 = barrier_margin(z2, 1.0, ctx[C_QF2] + widen, ctx[C_QG2] + widen)
    if not m1 > 0.0:
        sig[S_AMOUNT] = -m1
        return EV_VIOLATED_PITCH
    if not m2 > 0.0:
        sig[S_AMOUNT] = -m2
        return EV_VIOLATED_YAW
    return EV_OK


@inlined_kernel
def law_front(ctx, p, xc, sig, work):
    """The law up to the network: plant terms (6)-(7) at the measured state, the barrier (18) and
    virtual control (38) (or the ATVBLF's, or none), e2 (23), the DSC filter rate (40), and the
    network input X. Results in ``work`` (``BW_*``) and ``sig`` (``G_XI*``, ``G_ALPHA*``,
    ``G_E2*``)."""
    law_front_with(ctx, p, xc, sig, work, p[P_BARRIER])


@inlined_kernel
def law_front_with(ctx, p, xc, sig, work, bar):
    """:func:`law_front` with the barrier's code ``bar`` (``BARRIER_CODES``, ``p[P_BARRIER]``) as an
    argument: the batched law passes it as a constant, the same for every run of a batch, so that
    a loop over runs computes one barrier's arithmetic (vectorised, a loop computes every branch
    for every run and selects: all three barriers; measured alone on 16 runs, 43.8 -> 42 ns a
    run a call)."""
    th = ctx[C_THETA]
    ps = ctx[C_PSI]
    thd = ctx[C_THETA_DOT]
    psd = ctx[C_PSI_DOT]
    xd1 = ctx[C_XD1]
    xd2 = ctx[C_XD2]
    xdd1 = ctx[C_XD_DOT1]
    xdd2 = ctx[C_XD_DOT2]
    om = ctx[C_OMEGA]
    om_dot = ctx[C_OMEGA_DOT]
    qf1 = ctx[C_QF1]
    qf2 = ctx[C_QF2]
    qg1 = ctx[C_QG1]
    qg2 = ctx[C_QG2]
    z1 = th - xd1
    z2 = ps - xd2
    b1, b2, n11, n12, n21, n22 = plant_terms(p, th, ps, thd, psd, P_PLANT)
    k1_1 = p[P_K1_1]
    k1_2 = p[P_K1_2]
    if bar == 0.0:
        # Barrier (18), partials (33), virtual control (38); the law cancels beta e1 (45).
        e1_1 = barrier(z1, om, qf1, qg1)
        e1_2 = barrier(z2, om, qf2, qg2)
        be1, ep1, ps1, ga1 = barrier_partials(z1, om, qf1, qg1)
        be2, ep2, ps2, ga2 = barrier_partials(z2, om, qf2, qg2)
        al1 = virtual_control(k1_1, e1_1, be1, ep1, ps1, ga1, om_dot, ctx[C_QF1_DOT], ctx[C_QG1_DOT], xdd1)
        al2 = virtual_control(k1_2, e1_2, be2, ep2, ps2, ga2, om_dot, ctx[C_QF2_DOT], ctx[C_QG2_DOT], xdd2)
        c1 = be1 * e1_1
        c2 = be2 * e1_2
    elif bar == 1.0:
        # ATVBLF (Tee, Ren, Ge 2011) with k_b = Q_f, k_a = Q_g, widened by wide (1 - omega).
        pp = p[P_ATV_P]
        beta = p[P_ATV_BETA]
        wide = p[P_ATV_WIDE]
        kb1, kb1_dot = atvblf_bound(qf1, ctx[C_QF1_DOT], om, om_dot, wide)
        ka1, ka1_dot = atvblf_bound(qg1, ctx[C_QG1_DOT], om, om_dot, wide)
        kb2, kb2_dot = atvblf_bound(qf2, ctx[C_QF2_DOT], om, om_dot, wide)
        ka2, ka2_dot = atvblf_bound(qg2, ctx[C_QG2_DOT], om, om_dot, wide)
        e1_1 = atvblf_cross(z1, ka1, kb1, pp)
        e1_2 = atvblf_cross(z2, ka2, kb2, pp)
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
    sig[G_XI1] = e1_1
    sig[G_XI2] = e1_2
    sig[G_ALPHA1] = al1
    sig[G_ALPHA2] = al2
    sig[G_E21] = thd - al1  # (23)
    sig[G_E22] = psd - al2
    work[BW_B1] = b1
    work[BW_B2] = b2
    work[BW_N11] = n11
    work[BW_N12] = n12
    work[BW_N21] = n21
    work[BW_N22] = n22
    work[BW_C1] = c1
    work[BW_C2] = c2
    # DSC filter (40).
    tau = p[P_TAU]
    work[BW_DAM1] = dsc_filter_rate(al1, xc[XC_ALPHA_M1], tau)
    work[BW_DAM2] = dsc_filter_rate(al2, xc[XC_ALPHA_M2], tau)
    # The network input X = [x1, x2, x_d, x_d'].
    work[BW_X + NET_THETA] = th
    work[BW_X + NET_PSI] = ps
    work[BW_X + NET_THETA_DOT] = thd
    work[BW_X + NET_PSI_DOT] = psd
    work[BW_X + NET_XD1] = xd1
    work[BW_X + NET_XD2] = xd2
    work[BW_X + NET_XD_DOT1] = xdd1
    work[BW_X + NET_XD_DOT2] = xdd2


@inlined_kernel
def law_network(p, xc, dxc, sig, work):
    """The network (12) or the Wang FLS on X: H(X) into ``work[BW_H:]``, its output W^T H into
    ``work[BW_WH*]``, the adaptive law (46) into ``dxc``. One run; the batched form is
    :func:`heli2dof.controllers.lanes.network_lanes`."""
    nodes = int(p[P_NODES])
    w = xc[XC_W:XC_W + N_AXES * nodes]
    dw = dxc[XC_W:XC_W + N_AXES * nodes]
    if p[P_USE_NETWORK] != 0.0:
        x_in = work[BW_X:BW_X + INPUT_DIM]
        h = work[BW_H:BW_H + nodes]
        centres = p[P_CENTRES:P_CENTRES + nodes * INPUT_DIM].reshape((nodes, INPUT_DIM))
        if p[P_BASIS] == 0.0:
            rbf_basis_diagonal(x_in, centres, p[P_V0], p[P_DV], p[P_RATIO], p[P_VARIANCE], h)
        else:
            fls_basis(x_in, centres, p[P_VARIANCE], h)
        work[BW_WH1], work[BW_WH2] = network_output(w, h)
        weight_update(h, w, sig[G_E21], sig[G_E22], p[P_MD1], p[P_MD2], p[P_GAIN_W], p[P_SIGMA_W], dw)  # (46)
    else:
        work[BW_WH1] = 0.0
        work[BW_WH2] = 0.0
        for j in range(dw.shape[0]):
            dw[j] = 0.0


@inlined_kernel
def law_back(ctx, p, xc, dxc, sig, work):
    """The law after the network: the observer estimate (25), the control law (45), the observer
    ODE (26) with the input it is configured to see, the filter's rate, and the signals."""
    md1 = p[P_MD1]
    md2 = p[P_MD2]
    wh1 = work[BW_WH1]
    wh2 = work[BW_WH2]
    e2_1 = sig[G_E21]
    e2_2 = sig[G_E22]
    b1 = work[BW_B1]
    b2 = work[BW_B2]
    n11 = work[BW_N11]
    n12 = work[BW_N12]
    n21 = work[BW_N21]
    n22 = work[BW_N22]
    dam1 = work[BW_DAM1]
    dam2 = work[BW_DAM2]
    # Observer estimate (25); without the observer the law does not use it.
    dh1 = observer_estimate(xc[XC_VARRHO1], md1, ctx[C_THETA_DOT])
    dh2 = observer_estimate(xc[XC_VARRHO2], md2, ctx[C_PSI_DOT])
    obs = p[P_USE_OBSERVER] != 0.0
    u1, u2 = control_law(b1, b2, n11, n12, n21, n22, wh1 / md1, wh2 / md2, work[BW_C1], work[BW_C2],
                         dh1 if obs else 0.0, dh2 if obs else 0.0, dam1, dam2,
                         p[P_K2_1], p[P_K2_2], e2_1, e2_2)  # (45)
    # Observer ODE (26) with the input it is configured to see.
    if p[P_DO_INPUT] == 0.0:
        uo1, uo2 = u1, u2
    else:
        uo1 = saturation(u1, ctx[C_UMIN1], ctx[C_UMAX1])  # (8)
        uo2 = saturation(u2, ctx[C_UMIN2], ctx[C_UMAX2])
    dxc[XC_VARRHO1] = observer_rate(md1, b1, n11 * uo1 + n12 * uo2, dh1, wh1, e2_1)
    dxc[XC_VARRHO2] = observer_rate(md2, b2, n21 * uo1 + n22 * uo2, dh2, wh2, e2_2)
    dxc[XC_ALPHA_M1] = dam1
    dxc[XC_ALPHA_M2] = dam2
    sig[S_U1] = u1
    sig[S_U2] = u2
    sig[G_DHAT1] = dh1
    sig[G_DHAT2] = dh2


@njit(LAW_SIGNATURE, **OPTIONS)
def backstepping_law(ctx, p, xc, dxc, sig, work):
    """The paper's law (38)-(46) and its variants: writes u, the state rates and the signals.

    In four parts (:func:`domain_event`, :func:`law_front`, :func:`law_network`,
    :func:`law_back`) so that the batched law of :mod:`heli2dof.controllers.lanes` runs the
    same arithmetic with the run index innermost. ``work`` holds X = [x1, x2, x_d, x_d']
    (NOTES 1.8), H(X) and what the parts hand on (``BW_*``).
    """
    ev = domain_event(ctx, p, sig)
    if ev != EV_OK:
        return ev
    law_front(ctx, p, xc, sig, work)
    law_network(p, xc, dxc, sig, work)
    law_back(ctx, p, xc, dxc, sig, work)
    if ctx[C_RECORD] != 0.0:
        nodes = int(p[P_NODES])
        sig[G_WNORM] = weight_norm(xc[XC_W:XC_W + N_AXES * nodes])  # only needed on recorded samples
    return EV_OK


def parameters(sc) -> np.ndarray:
    """The vector ``p`` of :func:`backstepping_law` for a scenario."""
    c, o, n = sc.controller, sc.observer, sc.network
    centres, variance = n.centres(), n.variance
    if c.basis == "fls":  # Wang FLS: grid rule centres, membership variance 2 s^2
        m = sc.fls_per_input
        centres = grid_centres(m, n.centre_min, n.centre_max)
        variance = 2.0 * fls_width(m, n.centre_min, n.centre_max) ** 2
    dv = (n.centre_max - n.centre_min) / (n.nodes - 1)
    head = [*c.k1, *c.k2, c.tau, *o.M_D, n.gain, n.sigma, variance, DO_INPUT_CODES[c.do_input],
            BASIS_CODES[c.basis], BARRIER_CODES[c.barrier], float(c.observer), float(c.network), c.atvblf_beta,
            c.atvblf_p, c.atvblf_wide, float(n.nodes), n.centre_min, dv,
            math.exp(-2.0 * INPUT_DIM * dv * dv / variance)]
    assert len(head) == P_PLANT
    return np.concatenate([np.array(head, dtype=np.float64), sc.plant.nominal.vector(), centres.ravel()])


def n_states(sc) -> int:
    """Length of the controller state ``xc`` of :func:`backstepping_law` for a scenario: the observer
    and DSC filter slots, then W_hat (``nodes x 2``) from ``XC_W``."""
    return XC_W + N_AXES * sc.network.nodes


def work_size(sc) -> int:
    """Length of the scratch ``work`` of :func:`backstepping_law` for a scenario: the ``BW_*`` slots,
    then H(X) (one per node) from ``BW_H``."""
    return BW_H + sc.network.nodes


def initial_state(sc, ctx0: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``varrho(0) = D_hat0 - M_D x2(0)`` so that ``D_hat(0) = D_hat0`` (NOTES 1.4),
    ``alpha_M(0) = alpha(0)`` (40), ``W_hat(0) = W0``. Raises
    :class:`~heli2dof.errors.BarrierDomainError` (axis, time, amount) when the law cannot act
    at t = 0 (outside its barrier's domain)."""
    xc = np.zeros(n_states(sc))
    md = np.asarray(sc.observer.M_D)
    xc[XC_VARRHOS] = np.asarray(sc.observer.D_hat0) - md * ctx0[CTX_Y_DOT]
    xc[XC_WS] = sc.network.W0
    dxc = np.zeros_like(xc)
    sig = np.zeros(S_OWN + len(SIGNALS))
    ev = backstepping_law(ctx0, p, xc, dxc, sig, np.zeros(work_size(sc)))
    if ev != EV_OK:
        raise BarrierDomainError(AXES[ev - EV_VIOLATED_PITCH], float(ctx0[C_T]), float(sig[S_AMOUNT]))
    xc[XC_ALPHA_M1] = sig[G_ALPHA1]
    xc[XC_ALPHA_M2] = sig[G_ALPHA2]
    return xc


SPEC = ControllerSpec(
    name="backstepping", law=backstepping_law, signals=SIGNALS, parameters=parameters, n_states=n_states,
    initial_state=initial_state, work_size=work_size, barrier=lambda sc: sc.controller.barrier != "none",
)
