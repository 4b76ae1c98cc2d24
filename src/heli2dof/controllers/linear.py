"""The controllers rig owners already use: per-axis PID and LQR with integral action, and a
model-based classical baseline, sliding-mode control on the nominal model.

Both act on the same measured state and saturated actuators as the proposed controller.
Each has its own state, one integrator per axis (``xc[XI_1]``, ``xc[XI_2]``, the integral of the tracking
error ``z1 = x1 - x_d``, recorded as ``z_int1``, ``z_int2``), with conditional-integration
anti-windup: the integrators hold while any input is saturated. In the sampled loop the
integrators advance by forward Euler at the control period.

* **PID** (:func:`pid_control`): per axis, a desired acceleration
  ``v = x_d'' - Kp z1 - Ki int(z1) - Kd (x2 - x_d')``, mapped to voltages through the
  nominal input matrix with gravity feed-forward: ``u = N(x)^-1 (v - G(x))``,
  ``G = [-m g l cos(Theta) / J_p, 0]``. The per-axis loops are decoupled by ``N^-1``.
* **LQR** (:func:`lqr_control`): ``u = u_ff - K [z1, x2 - x_d', int(z1)]`` with
  ``u_ff = N(x_d)^-1 (x_d'' - B(x_d, x_d'))`` (the nominal model's exact-tracking input)
  and ``K`` from ``control.lqr`` on the nominal model linearised about
  ``Theta = theta0`` at rest (:func:`lqr_gain`).

* **Sliding mode** (:func:`smc_control`): per axis the sliding variable
  ``s = (x2 - x_d') + lam z1``, the desired acceleration
  ``v = x_d'' - lam (x2 - x_d') - k s - eta sat(s / phi)`` (exponential reaching law with a
  boundary layer of width ``phi``; ``sat`` clips to [-1, 1]), inverted through the nominal drift
  and input matrix of (6)-(7) at the measured state: ``u = N(x)^-1 (v - B(x))`` (computed
  torque). Inside the layer the error dynamics are linear with poles ``-lam`` and
  ``-(k + eta / phi)``. No state of its own.

The gains are tuned by :mod:`heli2dof.analysis.tuning`, not by hand.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import vmath
from .._jit import OPTIONS, kernel
from ..layout import (
    GV, LA, MV, TPP, C_PSI, C_PSI_DOT, C_THETA, C_THETA_DOT, C_UMAX1, C_UMAX2, C_UMIN1, C_UMIN2, C_XD1, C_XD2, C_XD_DDOT1,
    C_XD_DDOT2, C_XD_DOT1, C_XD_DOT2, LP_GAINS, LP_PLANT, LQR_DZ1, LQR_DZ2, LQR_I1, LQR_I2, LQR_ROW1, LQR_ROW2,
    LQR_Z1, LQR_Z2, N_XI, PID_KD1, PID_KD2, PID_KI1, PID_KI2, PID_KP1, PID_KP2,
    S_OWN, S_U1, S_U2, SMC_ETA1, SMC_ETA2, SMC_K1, SMC_K2, SMC_LAM1, SMC_LAM2, SMC_PHI1, SMC_PHI2, SMC_S1, SMC_S2,
    SMC_SIGNALS, XI_1, XI_2,
)
from ..model.plant import plant_terms, saturation, solve2
from .base import EV_OK, LAW_SIGNATURE, ControllerSpec

#: Names of the recorded signals of both laws (sig[S_OWN:]).
SIGNALS = ("z_int1", "z_int2")
#: Start of the nominal plant vector in p (after the gains; ``LP_PLANT`` of :mod:`heli2dof.layout`).
P_PLANT = LP_PLANT


@kernel
def pid_control(p_nom, th, n11, n12, n21, n22, z1, z2, dz1, dz2, i1, i2, xd_ddot1, xd_ddot2, gains, at=0):
    """PID voltages; ``gains`` in the ``PID_*`` slots (kp, ki, kd per axis); the nominal plant in
    ``p_nom[at:]`` (an offset, not a slice: see :func:`heli2dof.model.plant.plant_terms`).

    ``n11 ... n22`` is the nominal input matrix N at the measured state (the caller has it).
    """
    v1 = xd_ddot1 - gains[PID_KP1] * z1 - gains[PID_KI1] * i1 - gains[PID_KD1] * dz1
    v2 = xd_ddot2 - gains[PID_KP2] * z2 - gains[PID_KI2] * i2 - gains[PID_KD2] * dz2
    ml2 = p_nom[at + MV] * p_nom[at + LA] * p_nom[at + LA]
    g1 = -p_nom[at + MV] * p_nom[at + GV] * p_nom[at + LA] * vmath.cos(th) / (p_nom[at + TPP] + ml2)
    return solve2(n11, n12, n21, n22, v1 - g1, v2)


@kernel
def lqr_control(p_nom, xd1, xd2, xd_dot1, xd_dot2, xd_ddot1, xd_ddot2, z1, z2, dz1, dz2, i1, i2, gains, at=0):
    """LQR voltages; ``gains`` holds K (2 x 6, row-major, the ``LQR_*`` slots); the nominal plant
    in ``p_nom[at:]``.

    Written out rather than looped over a tuple of the six errors: indexing a tuple by a
    loop variable is slow in numba.
    """
    b1, b2, n11, n12, n21, n22 = plant_terms(p_nom, xd1, xd2, xd_dot1, xd_dot2, at)
    uf1, uf2 = solve2(n11, n12, n21, n22, xd_ddot1 - b1, xd_ddot2 - b2)
    k = gains
    r = LQR_ROW1
    u1 = uf1 - (k[r + LQR_Z1] * z1 + k[r + LQR_Z2] * z2 + k[r + LQR_DZ1] * dz1 + k[r + LQR_DZ2] * dz2
                + k[r + LQR_I1] * i1 + k[r + LQR_I2] * i2)
    r = LQR_ROW2
    u2 = uf2 - (k[r + LQR_Z1] * z1 + k[r + LQR_Z2] * z2 + k[r + LQR_DZ1] * dz1 + k[r + LQR_DZ2] * dz2
                + k[r + LQR_I1] * i1 + k[r + LQR_I2] * i2)
    return u1, u2


@kernel
def smc_control(p_nom, th, psi, th_dot, psi_dot, z1, z2, dz1, dz2, xd_ddot1, xd_ddot2, gains, at=0):
    """Sliding-mode voltages and the sliding variables ``(u1, u2, s1, s2)``;
    ``gains`` in the ``SMC_*`` slots (lam, k, eta, phi per axis); the nominal plant in ``p_nom[at:]``."""
    s1 = dz1 + gains[SMC_LAM1] * z1
    s2 = dz2 + gains[SMC_LAM2] * z2
    v1 = (xd_ddot1 - gains[SMC_LAM1] * dz1 - gains[SMC_K1] * s1
          - gains[SMC_ETA1] * min(1.0, max(-1.0, s1 / gains[SMC_PHI1])))
    v2 = (xd_ddot2 - gains[SMC_LAM2] * dz2 - gains[SMC_K2] * s2
          - gains[SMC_ETA2] * min(1.0, max(-1.0, s2 / gains[SMC_PHI2])))
    b1, b2, n11, n12, n21, n22 = plant_terms(p_nom, th, psi, th_dot, psi_dot, at)
    u1, u2 = solve2(n11, n12, n21, n22, v1 - b1, v2 - b2)
    return u1, u2, s1, s2


def linearise(p_nom: np.ndarray, theta0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of x' = f(x, u) = [x2, B(x) + N(x) u] about ``Theta = theta0`` at rest, with the
    input ``u0`` that holds it there, by ``control.linearize`` of the plant as a python-control
    system (:func:`heli2dof.interop.control.plant_nlsys`)."""
    import control

    from ..model.control_system import equilibrium_input, plant_nlsys
    from ..model.plant import PlantParameters
    from ..scenario.config import Plant, PlantUncertainty, Scenario

    nominal = PlantParameters(*[float(v) for v in p_nom])
    sys = plant_nlsys(Scenario(plant=Plant(nominal=nominal, uncertainty=PlantUncertainty())), "nominal")
    # control.linearize takes forward differences: a step of 1e-8 keeps their error near 1e-8
    lin = control.linearize(sys, [theta0, 0.0, 0.0, 0.0], equilibrium_input(p_nom, theta0), eps=1e-8)
    return np.asarray(lin.A), np.asarray(lin.B)


def lqr_gain(p_nom: np.ndarray, q_angle: float, q_rate: float, q_integral: float, r: float,
             theta0: float = 0.0, linear=None) -> np.ndarray:
    """K (2 x 6) of LQR with integral action: states ``[z1, x2 - x_d', int z1]``, ``control.lqr``;
    ``linear``: the ``(A, B)`` of :func:`linearise` at ``theta0`` when the caller has it."""
    import control

    A, B = linear if linear is not None else linearise(p_nom, theta0)
    Aa = np.zeros((6, 6))
    Aa[:4, :4] = A
    Aa[4:, :2] = np.eye(2)  # d/dt int z1 = z1
    Ba = np.vstack([B, np.zeros((2, 2))])
    Q = np.diag([q_angle, q_angle, q_rate, q_rate, q_integral, q_integral])
    K, _, _ = control.lqr(Aa, Ba, Q, r * np.eye(2))
    return np.asarray(K)


@kernel
def _errors(ctx):
    """The tracking errors ``z1 = x1 - x_d`` and their rates ``x2 - x_d'`` at the measured state."""
    return (ctx[C_THETA] - ctx[C_XD1], ctx[C_PSI] - ctx[C_XD2],
            ctx[C_THETA_DOT] - ctx[C_XD_DOT1], ctx[C_PSI_DOT] - ctx[C_XD_DOT2])


@kernel
def _integrate_unless_saturated(ctx, u1, u2, z1, z2, xc, dxc, sig):
    """Conditional integration: the integrators hold while either input is saturated."""
    su1 = saturation(u1, ctx[C_UMIN1], ctx[C_UMAX1])
    su2 = saturation(u2, ctx[C_UMIN2], ctx[C_UMAX2])
    hold = su1 != u1 or su2 != u2
    dxc[XI_1] = 0.0 if hold else z1
    dxc[XI_2] = 0.0 if hold else z2
    sig[S_U1] = u1
    sig[S_U2] = u2
    sig[S_OWN + XI_1] = xc[XI_1]
    sig[S_OWN + XI_2] = xc[XI_2]


@njit(LAW_SIGNATURE, **OPTIONS)
def pid_law(ctx, p, xc, dxc, sig, work):
    """The PID law of this module as a controller component; ``p = [gains (12), nominal plant]``."""
    th = ctx[C_THETA]
    z1, z2, dz1, dz2 = _errors(ctx)
    _, _, n11, n12, n21, n22 = plant_terms(p, th, ctx[C_PSI], ctx[C_THETA_DOT], ctx[C_PSI_DOT], P_PLANT)
    u1, u2 = pid_control(p, th, n11, n12, n21, n22, z1, z2, dz1, dz2, xc[XI_1], xc[XI_2],
                         ctx[C_XD_DDOT1], ctx[C_XD_DDOT2], p, P_PLANT)
    _integrate_unless_saturated(ctx, u1, u2, z1, z2, xc, dxc, sig)
    return EV_OK


@njit(LAW_SIGNATURE, **OPTIONS)
def lqr_law(ctx, p, xc, dxc, sig, work):
    """The LQR law of this module as a controller component; ``p = [K (12), nominal plant]``."""
    z1, z2, dz1, dz2 = _errors(ctx)
    u1, u2 = lqr_control(p, ctx[C_XD1], ctx[C_XD2], ctx[C_XD_DOT1], ctx[C_XD_DOT2], ctx[C_XD_DDOT1],
                         ctx[C_XD_DDOT2], z1, z2, dz1, dz2, xc[XI_1], xc[XI_2], p, P_PLANT)
    _integrate_unless_saturated(ctx, u1, u2, z1, z2, xc, dxc, sig)
    return EV_OK


@njit(LAW_SIGNATURE, **OPTIONS)
def smc_law(ctx, p, xc, dxc, sig, work):
    """The sliding-mode law of this module as a controller component; ``p = [gains (12), nominal plant]``."""
    th = ctx[C_THETA]
    z1, z2, dz1, dz2 = _errors(ctx)
    u1, u2, s1, s2 = smc_control(p, th, ctx[C_PSI], ctx[C_THETA_DOT], ctx[C_PSI_DOT], z1, z2, dz1, dz2,
                                 ctx[C_XD_DDOT1], ctx[C_XD_DDOT2], p, P_PLANT)
    sig[S_U1] = u1
    sig[S_U2] = u2
    sig[S_OWN + SMC_S1] = s1
    sig[S_OWN + SMC_S2] = s2
    return EV_OK


def smc_parameters(sc) -> np.ndarray:
    """The vector ``p`` of :func:`smc_law` for a scenario: ``lam``, ``k``, ``eta``, ``phi`` of ``[smc]`` in
    the ``LP_GAINS`` gain slots (the rest zero), then the nominal plant vector."""
    gains = np.zeros(LP_GAINS)
    g = sc.smc
    gains[[SMC_LAM1, SMC_LAM2, SMC_K1, SMC_K2, SMC_ETA1, SMC_ETA2, SMC_PHI1, SMC_PHI2]] = [*g.lam, *g.k, *g.eta, *g.phi]
    return np.concatenate([gains, sc.plant.nominal.vector()])


def pid_parameters(sc) -> np.ndarray:
    """The vector ``p`` of :func:`pid_law` for a scenario: ``kp``, ``ki``, ``kd`` of ``[pid]`` in the
    ``LP_GAINS`` gain slots (the rest zero), then the nominal plant vector."""
    gains = np.zeros(LP_GAINS)
    gains[[PID_KP1, PID_KP2, PID_KI1, PID_KI2, PID_KD1, PID_KD2]] = [*sc.pid.kp, *sc.pid.ki, *sc.pid.kd]
    return np.concatenate([gains, sc.plant.nominal.vector()])


def lqr_parameters(sc) -> np.ndarray:
    """The vector ``p`` of :func:`lqr_law` for a scenario: K (2 x 6, row-major) of :func:`lqr_gain` on
    the nominal plant with the ``[lqr]`` weights at ``theta0``, then the nominal plant vector."""
    q = sc.lqr
    p_nom = sc.plant.nominal.vector()
    return np.concatenate([lqr_gain(p_nom, q.q_angle, q.q_rate, q.q_integral, q.r, q.theta0).ravel(), p_nom])


def _integrators(sc, ctx0, p) -> np.ndarray:
    return np.zeros(N_XI)


def _spec(name, law, parameters) -> ControllerSpec:
    return ControllerSpec(name=name, law=law, signals=SIGNALS, parameters=parameters, n_states=lambda sc: N_XI,
                          initial_state=_integrators, work_size=lambda sc: 1, barrier=lambda sc: False)


PID_SPEC = _spec("pid", pid_law, pid_parameters)
#: The sliding-mode law has no state; its recorded signals are the sliding variables s1, s2.
SMC_SPEC = ControllerSpec(name="smc", law=smc_law, signals=SMC_SIGNALS, parameters=smc_parameters,
                          n_states=lambda sc: 0, initial_state=lambda sc, ctx0, p: np.zeros(0),
                          work_size=lambda sc: 1, barrier=lambda sc: False)
LQR_SPEC = _spec("lqr", lqr_law, lqr_parameters)
