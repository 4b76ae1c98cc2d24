"""The 2-DOF helicopter: dynamics (1)-(7), input saturation (8), disturbance of Section IV.

State ``x = [x1, x2]`` with ``x1 = [Theta, Psi]`` (pitch, yaw) and ``x2 = dx1/dt``.
The acceleration is (4)::

    x2' = B(x1, x2) + Delta_B + (N(x1, x2) + Delta_N) S(u) + d(t)

The controller knows only the *nominal* ``B`` and ``N``; the simulated *true* plant
evaluates the same formulas (6)-(7) with perturbed physical parameters
(:func:`perturbed`), which is how ``Delta_B`` and ``Delta_N`` arise. The paper never
states its uncertainty; :data:`DEFAULT_UNCERTAINTY` is this project's choice.

Numba-compiled kernels take a parameter vector laid out by the index constants below
(``TPP`` ... ``LDD``); :meth:`PlantParameters.vector` builds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .. import vmath
from .._jit import kernel

from ..errors import ConfigError

# Layout of the parameter vector used by the compiled kernels (heli2dof.layout; re-exported).
from ..layout import DPP, DYY, GV, LA, LDD, LDF, LFD, LFF, MV, N_PLANT_PARAMS, TPP, TYY  # noqa: F401


@dataclass(frozen=True)
class PlantParameters:
    """Physical parameters of (1)-(2); defaults are the values of Section IV.

    Parameters
    ----------
    T_pp, T_yy : float
        Moments of inertia about the pitch and yaw axes, kg m^2.
    l_a : float
        Distance from the body-frame origin to the centre of mass, m.
    m_v : float
        Mass of the helicopter body, kg.
    g_v : float
        Gravitational acceleration, m/s^2.
    D_pp, D_yy : float
        Viscous damping of pitch and yaw (units as printed in the paper).
    L_ff, L_fd, L_df, L_dd : float
        Thrust torque constants, N m / V: pitch from pitch voltage, pitch from yaw
        voltage, yaw from pitch voltage, yaw from yaw voltage.
    """

    T_pp: float = 0.0215
    T_yy: float = 0.0237
    l_a: float = 0.0025
    m_v: float = 1.0750
    g_v: float = 9.81
    D_pp: float = 0.0071
    D_yy: float = 0.0220
    L_ff: float = 0.0011
    L_fd: float = 0.0021
    L_df: float = -0.0027
    L_dd: float = 0.0022

    def __post_init__(self) -> None:
        for f in fields(self):
            if not math.isfinite(getattr(self, f.name)):
                raise ConfigError(f.name, f"must be finite, got {getattr(self, f.name)!r}")
        for name in ("T_pp", "T_yy", "m_v"):
            if not getattr(self, name) > 0:
                raise ConfigError(name, f"must be > 0, got {getattr(self, name)!r}")

    def vector(self) -> np.ndarray:
        """Parameters as the float64 vector the compiled kernels read (order TPP..LDD)."""
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)


#: The parameter set of Section IV (it matches the public Quanser AERO model).
PAPER = PlantParameters()

#: The Quanser 2-DOF Helicopter (NOTES 3), in the structure of (1)-(2). Readings adopted:
#: ``T_pp``, ``T_yy`` are Quanser's equivalent inertias J_eq,p = 0.0384 and J_eq,y = 0.0432
#: kg m^2, to which (1)-(2) add ``m_v l_a^2`` as Quanser's model does; ``L_ff = K_pp``,
#: ``L_fd = K_py``, ``L_df = K_yp``, ``L_dd = K_yy`` (N m/V) are taken per *motor* volt, with
#: the amplifier limits +-24 V (pitch, UPM-24-05) and +-15 V (yaw, UPM-15-03) in the shipped
#: scenario. Caveat: Quanser's courseware may fold the cable gains 5 and 3 into these
#: constants, making them per DAC volt (DAC +-10 V); the motor-volt reading is the one whose
#: limits the amplifiers can actually deliver.
QUANSER_2DOF_HELICOPTER = PlantParameters(
    T_pp=0.0384, T_yy=0.0432, l_a=0.186, m_v=1.3872, g_v=9.81, D_pp=0.800, D_yy=0.318,
    L_ff=0.204, L_fd=0.0068, L_df=0.0219, L_dd=0.072,
)

#: The Quanser AERO 2 (NOTES 6): the user manual's body inertias J_p = 0.0232 and J_y = 0.0238
#: kg m^2 (Table 2.2, as quoted by public lab code); every other value is the paper's set, which is
#: the AERO's identified model (mass, centre-of-mass offset, damping, thrust constants): the
#: manual quotes no thrust constants, and the AERO 2 shares the AERO's rotors and 0.168 m arm.
#: Readings adopted: ``T_pp``, ``T_yy`` are the manual's J (to which (1)-(2) add ``m_v l_a^2``,
#: 7e-6 kg m^2 here). Its scenarios drive the true plant with the quadratic thrust and the dead
#: zone of :mod:`heli2dof.model.thrust`.
QUANSER_AERO2 = PlantParameters(T_pp=0.0232, T_yy=0.0238)

#: Named presets usable from scenario files (``plant.preset``).
PRESETS = {"paper": PAPER, "quanser_2dof_helicopter": QUANSER_2DOF_HELICOPTER, "quanser_aero2": QUANSER_AERO2}

#: Default relative deviation of the true plant from the nominal model,
#: ``true = nominal * (1 + delta)``. The paper leaves Delta B and Delta N unspecified;
#: this choice (inertias +10 %, damping +20 %, thrust constants -10 %, centre-of-mass
#: offset +20 %) gives an 18 % input-gain error and a 20 % gravity-torque error.
DEFAULT_UNCERTAINTY = {
    "T_pp": 0.10,
    "T_yy": 0.10,
    "l_a": 0.20,
    "D_pp": 0.20,
    "D_yy": 0.20,
    "L_ff": -0.10,
    "L_fd": -0.10,
    "L_df": -0.10,
    "L_dd": -0.10,
}


def perturbed(nominal: PlantParameters, uncertainty: dict[str, float]) -> PlantParameters:
    """The true plant: each named parameter scaled by ``1 + uncertainty[name]``.

    Parameters
    ----------
    nominal : PlantParameters
        The controller's model.
    uncertainty : dict
        Relative deviations by parameter name; names not given are unchanged.
    """
    known = {f.name for f in fields(nominal)}
    unknown = set(uncertainty) - known
    if unknown:
        raise ValueError(f"unknown plant parameter(s) in uncertainty: {sorted(unknown)}")
    return replace(nominal, **{k: getattr(nominal, k) * (1.0 + v) for k, v in uncertainty.items()})


@kernel
def plant_terms_of(p, sin_theta, cos_theta, theta_dot, psi_dot, at=0):
    """:func:`plant_terms` given ``sin(Theta)`` and ``cos(Theta)``: the dynamics written once,
    for the compiled kernels (``heli2dof.vmath`` sines) and :func:`plant_terms_numpy` alike.
    The parameters are ``p[at:]`` (the offset of a vector that holds them among others)."""
    s = sin_theta
    c = cos_theta
    ml2 = p[at + MV] * p[at + LA] * p[at + LA]
    jp = p[at + TPP] + ml2
    jy = p[at + TYY] + ml2 * c * c
    b1 = (-p[at + MV] * p[at + GV] * p[at + LA] * c - p[at + DPP] * theta_dot - ml2 * psi_dot * psi_dot * s * c) / jp
    b2 = (-p[at + DYY] * psi_dot + 2.0 * ml2 * theta_dot * psi_dot * s * c) / jy
    return b1, b2, p[at + LFF] / jp, p[at + LFD] / jp, p[at + LDF] / jy, p[at + LDD] / jy


@kernel
def plant_terms(p, theta, psi, theta_dot, psi_dot, at=0):
    """Drift ``B`` (6) and input matrix ``N`` (7) of the helicopter.

    Returns ``(B1, B2, N11, N12, N21, N22)``. Signs follow (1)-(2) as printed.
    ``psi`` does not enter: the dynamics are invariant to the yaw angle. The sine and cosine
    are :func:`heli2dof.vmath.sincos`, so that the one-run and the batched loops compute the same
    arithmetic; on numpy arrays, complex numbers or CasADi symbols use :func:`plant_terms_numpy`.
    The parameters are ``p[at:]``: an offset rather than a slice ``p[at:]``, whose bounds numba
    clamps at run time, so that LLVM cannot bound its addresses and leaves a loop over runs
    that reads it scalar (the batched law's front: 52 ns a run a call, all scalar).
    """
    s, c = vmath.sincos(theta)
    return plant_terms_of(p, s, c, theta_dot, psi_dot, at)


def plant_terms_numpy(p, theta, psi, theta_dot, psi_dot):
    """:func:`plant_terms` on anything ``np.sin`` and ``np.cos`` take: arrays, complex numbers
    (the complex-step Jacobian), CasADi symbols (the optimal-control problem of
    :mod:`heli2dof.analysis.feasibility` and the MPCs, :mod:`heli2dof.model.symbolic`).

    The same formulas (:func:`plant_terms_of`) with numpy's sine and cosine, so on floats it
    agrees with :func:`plant_terms` to about one ulp of the sines.
    """
    terms = getattr(plant_terms_of, "py_func", plant_terms_of)  # the plain-Python form
    return terms(p, np.sin(theta), np.cos(theta), theta_dot, psi_dot)


@kernel
def saturation(u, u_min, u_max):
    """Input saturation S(u) of (8) for one channel; infinite bounds mean no saturation."""
    if u > u_max:
        return u_max
    if u < u_min:
        return u_min
    return u


#: Bounds of |d1| and |d2| of :func:`disturbance` at ``scale = 1`` (rad/s^2): the sums of the
#: amplitudes of its sinusoids, 0.2 and 0.2 + 0.1, attained or approached for every phase.
DISTURBANCE_BOUND = (0.2, 0.3)


@kernel
def disturbance(t, scale, phase):
    """External disturbance d(t) of Section IV, times ``scale``, with ``phase`` (rad) added to the
    argument of each sinusoid (``phase = 0`` is the paper's); returns ``(d1, d2)``::

        d1 = -0.2 sin(0.6 t + 0.4 + phase)
        d2 = -0.2 sin(0.6 t + 0.2 + phase) + 0.1 cos(0.4 t + phase)

    The amplitudes, hence the bounds ``|d1| <= 0.2``, ``|d2| <= 0.3``, do not depend on the phase.
    """
    d1 = -0.2 * vmath.sin(0.6 * t + 0.4 + phase)
    d2 = -0.2 * vmath.sin(0.6 * t + 0.2 + phase) + 0.1 * vmath.cos(0.4 * t + phase)
    return scale * d1, scale * d2


def disturbance_stages(t0: float, h: float, scale: float, phase: float) -> list[float]:
    """``[d1, d2]`` at the three times an RK4 step ``[t0, t0 + h]`` evaluates, ``t0``, ``t0 + h/2``
    and ``t0 + h`` (six values): the disturbance of the optimal-control problems' steps."""
    return [*disturbance(t0, scale, phase), *disturbance(t0 + h / 2, scale, phase), *disturbance(t0 + h, scale, phase)]


@kernel
def solve2(a11, a12, a21, a22, r1, r2):
    """Solve the 2x2 system ``A v = r`` (Cramer's rule; used for ``N^-1``)."""
    det = a11 * a22 - a12 * a21
    return (a22 * r1 - a12 * r2) / det, (a11 * r2 - a21 * r1) / det
