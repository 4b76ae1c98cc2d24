"""The actuator component: from the saturated command to the voltage that drives the rotors.

Per axis::

    a = dac_step round(S(u) / dac_step)        DAC quantisation (dac_step = 0: none)
    v' = (a - v) / T                           first-order lag (T = time_constant; T = 0: v = a)

The saturation S(u) of (8) stays where it is, on the command (:mod:`heli2dof.model.plant`).
The lag models the rotor's speed (and so its thrust) following the voltage: the AERO 2
thruster's mechanical time constant ``R_m J / (k_t k_m)`` is 0.21 s unloaded (NOTES 3).
The lag state is part of the plant state (``xp[4:6]``) and starts at the first applied
command, as if the motor had settled on it.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import inlined_kernel

# Layout of the actuator parameter vector.
A_T1, A_T2, A_DAC1, A_DAC2 = range(4)
N_AP = 4


def parameters(actuator) -> np.ndarray:
    """The vector the kernels read, from an :class:`~heli2dof.scenario.config.Actuator`."""
    return np.array([*actuator.time_constant, *actuator.dac_step], dtype=np.float64)


@inlined_kernel
def dac(su, step):
    """DAC quantisation of one channel (``step = 0``: none)."""
    if step > 0.0:
        return step * math.floor(su / step + 0.5)
    return su


@inlined_kernel
def lag_input(xp, a1, a2, ap, dxp):
    """The voltages driving the plant and the lag states' rates; returns ``(v1, v2)``."""
    if ap[A_T1] > 0.0:
        v1 = xp[4]
        dxp[4] = (a1 - v1) / ap[A_T1]
    else:
        v1 = a1
        dxp[4] = 0.0
    if ap[A_T2] > 0.0:
        v2 = xp[5]
        dxp[5] = (a2 - v2) / ap[A_T2]
    else:
        v2 = a2
        dxp[5] = 0.0
    return v1, v2
