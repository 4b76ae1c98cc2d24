"""The proposed controller: virtual control (38), DSC filter (40), control law (45).

Readings adopted:

* NOTES 1.5: the term printed ``rho^T beta`` in (45) is ``beta e1``; it cancels the
  cross term ``e1^T beta e2`` of (39) in V2' (44). Writing V2' out: with (45),
  ``e2' = -k2 e2 - beta e1 + ...`` so ``e1^T beta e2 - e2^T beta e1 = 0`` (beta is diagonal).
* NOTES 1.6: ``e2 = x2 - alpha`` (23); ``rho = alpha_M - alpha``; ``alpha_M(0) = alpha(0)``;
  and the ``alpha_M'`` in (45) is the filter output rate ``-rho / tau``, so alpha is
  never differentiated.
"""

from __future__ import annotations

from ._jit import kernel

from .plant import solve2

# Layout of the controller parameter vector.
(CTL_K1_1, CTL_K1_2, CTL_K2_1, CTL_K2_2, CTL_TAU, CTL_MD1, CTL_MD2,
 CTL_GAIN_W, CTL_SIGMA_W, CTL_VARIANCE, CTL_DO_INPUT,
 CTL_LAW, CTL_BASIS, CTL_BARRIER, CTL_USE_OBSERVER, CTL_USE_NETWORK, CTL_ATV_BETA, CTL_ATV_P,
 CTL_ATV_WIDE) = range(19)
CTL_LIN = 19  # 12 gains of the PID or LQR law (heli2dof.linear)
N_CTL_PARAMS = CTL_LIN + 12

#: Codes of the structural options in the compiled kernels.
LAW_CODES = {"backstepping": 0, "pid": 1, "lqr": 2}
BASIS_CODES = {"rbf": 0, "fls": 1}
BARRIER_CODES = {"time_shift": 0, "atvblf": 1, "none": 2}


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
