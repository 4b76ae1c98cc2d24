"""The actuator component: from the saturated command to the voltage that drives the rotors.

Per axis::

    a = dac_step round(S(u) / dac_step)        DAC quantisation (dac_step = 0: none)
    v' = (a - v) / T                           first-order lag (T = time_constant; T = 0: v = a)

The saturation S(u) of (8) stays where it is, on the command (:mod:`heli2dof.model.plant`).
The lag models the rotor's speed (and so its thrust) following the voltage: the AERO 2
thruster's mechanical time constant ``R_m J / (k_t k_m)`` is 0.21 s unloaded (NOTES 3).
The lag state is part of the plant state (``xp[XP_LAG]``) and starts at the first applied
command, as if the motor had settled on it.
"""

from __future__ import annotations

import numpy as np

from .._jit import inlined_kernel
from ..layout import A_DAC1, A_DAC2, A_T1, A_T2, N_AP, XP_V1, XP_V2  # noqa: F401 (A_*, N_AP re-exported)
from .quantiser import quantise


def parameters(actuator) -> np.ndarray:
    """The vector the kernels read, from an :class:`~heli2dof.scenario.config.Actuator`."""
    return np.array([*actuator.time_constant, *actuator.dac_step], dtype=np.float64)


@inlined_kernel
def dac(su, step):
    """DAC quantisation of one channel (``step = 0``: none)."""
    return quantise(su, step)


@inlined_kernel
def _lag(v, a, tc):
    """One channel: the voltage driving the rotor and the lag state's rate (``tc = 0``: no lag)."""
    if tc > 0.0:
        return v, (a - v) / tc
    return a, 0.0


@inlined_kernel
def lag_input(xp, a1, a2, ap, dxp):
    """The voltages driving the plant and the lag states' rates ``dxp[XP_LAG]``; returns ``(v1, v2)``."""
    v1, dxp[XP_V1] = _lag(xp[XP_V1], a1, ap[A_T1])
    v2, dxp[XP_V2] = _lag(xp[XP_V2], a2, ap[A_T2])
    return v1, v2


def first_applied(scenario, u1: float, u2: float) -> tuple[float, float]:
    """The voltage the actuator starts at: the first command, saturated and quantised (the lag
    starts as if the motor had settled on it)."""
    from ..model.plant import saturation

    pl, ac = scenario.plant, scenario.actuator
    return tuple(float(quantise(saturation(u, lo, hi), step))
                 for u, lo, hi, step in zip((u1, u2), pl.u_min, pl.u_max, ac.dac_step))
