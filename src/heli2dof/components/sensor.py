"""The sensor component of the sampled loop: what the controller sees of the plant.

Per axis, at each sampling instant ``t_k = k h`` (``h`` the control period)::

    y_k     = q round(x1(t_k) / q) + sigma n_k           quantised angle plus noise
    y_dot_k = x2(t_k)                                    velocity = "exact"
            = C f_k,  f_(k+1) = A_d f_k + B_d y_k         velocity = "filter"

and the controller receives ``(y, y_dot)`` of ``delay`` samples earlier.

* Quantisation ``q = 2 pi / counts_per_rev`` (``counts_per_rev = 0``: none), rounding to
  the nearest count of the absolute angle (an encoder zeroed at a known angle).
* ``n_k`` standard normal, drawn from the run's seed (:func:`noise_block`); ``sigma`` is
  ``noise_std`` (rad).
* The velocity filter is the second-order filtered derivative of Quanser's 2-DOF
  helicopter lab, ``H(s) = w^2 s / (s^2 + 2 zeta w s + w^2)``, ``w = 2 pi cutoff``, realised
  as ``f = [low-passed angle, its rate]``, ``f' = A f + B y``, output the rate, and
  discretised exactly for a held input (zero-order hold, :func:`filter_matrices`). Its
  output at ``t_k`` is the state at ``t_k``, built from the samples before ``t_k``.
  Started at ``f_0 = [y_0, x2(0)]``, as if it had been running.
* The delay buffer starts full of the first measurement.

The sensor acts only in the sampled loop; with every option off it returns the true
state, exactly.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import inlined_kernel
from ..layout import (  # noqa: F401 (SP_*, SS_*, N_SP re-exported)
    MEAS_Y1, MEAS_Y1_DOT, MEAS_Y2, MEAS_Y2_DOT, N_MEAS, N_SP, SP_A, SP_A11, SP_A12, SP_A21, SP_A22, SP_B, SP_B1,
    SP_B2, SP_DELAY, SP_FILTER, SP_Q1, SP_Q2, SP_STD1, SP_STD2, SP_STDS, SS_F, SS_F1, SS_F1_RATE, SS_F2,
    SS_F2_RATE, SS_FILTERS, SS_INDEX, SS_RING, SS_RINGS, XP_PSI, XP_PSI_DOT, XP_THETA, XP_THETA_DOT,
)
from .quantiser import quantise
VELOCITY_MODES = ("exact", "filter")


def filter_matrices(cutoff_hz: float, damping: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation ``(A_d, B_d)`` of ``f' = [[0, 1], [-w^2, -2 zeta w]] f + [0, w^2] y``."""
    from scipy.linalg import expm

    w = 2.0 * math.pi * cutoff_hz
    m = np.zeros((3, 3))
    m[0, 1] = 1.0
    m[1, 0] = -w * w
    m[1, 1] = -2.0 * damping * w
    m[1, 2] = w * w
    e = expm(m * h)
    return e[:2, :2], e[:2, 2]


def parameters(sensor, h: float) -> np.ndarray:
    """The vector the kernel reads, from a :class:`~heli2dof.scenario.config.Sensor` and the period ``h``."""
    sp = np.zeros(N_SP)
    for slot, c in zip((SP_Q1, SP_Q2), sensor.counts_per_rev):
        sp[slot] = 2.0 * math.pi / c if c > 0 else 0.0
    sp[SP_STDS] = sensor.noise_std
    if sensor.velocity == "filter":
        a, b = filter_matrices(sensor.velocity_cutoff, sensor.velocity_damping, h)
        sp[SP_FILTER] = 1.0
        sp[SP_A] = a.ravel()
        sp[SP_B] = b
    sp[SP_DELAY] = sensor.delay
    return sp


def initial_state(sp: np.ndarray, xp0: np.ndarray) -> np.ndarray:
    """Sensor state at t = 0 (filters at ``[y_0, x2(0)]``, ring full of the first sample)."""
    delay = int(sp[SP_DELAY])
    ss = np.zeros(SS_RING + N_MEAS * (delay + 1))
    y1, y2 = quantise(xp0[XP_THETA], sp[SP_Q1]), quantise(xp0[XP_PSI], sp[SP_Q2])
    sample = np.zeros(N_MEAS)
    sample[[MEAS_Y1, MEAS_Y2, MEAS_Y1_DOT, MEAS_Y2_DOT]] = y1, y2, xp0[XP_THETA_DOT], xp0[XP_PSI_DOT]
    ss[[SS_F1, SS_F1_RATE, SS_F2, SS_F2_RATE]] = y1, xp0[XP_THETA_DOT], y2, xp0[XP_PSI_DOT]
    ss[SS_RINGS] = np.tile(sample, delay + 1)
    return ss


def noise_block(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` samples of the standard-normal noise of both axes, shape ``(n, 2)``, in the order
    the sampling instants use them (a run's stream does not depend on how it is chunked)."""
    return rng.standard_normal((n, 2))


@inlined_kernel
def sense(xp, sp, ss, noise, meas):
    """One sampling instant: writes ``meas = [y1, y2, y1_dot, y2_dot]`` seen by the controller
    and advances the sensor state ``ss``; ``xp`` the true plant state, ``noise`` 2 standard normals."""
    y1 = quantise(xp[XP_THETA], sp[SP_Q1]) + sp[SP_STD1] * noise[0]
    y2 = quantise(xp[XP_PSI], sp[SP_Q2]) + sp[SP_STD2] * noise[1]
    if sp[SP_FILTER] != 0.0:
        v1 = ss[SS_F1_RATE]
        v2 = ss[SS_F2_RATE]
        a11, a12, a21, a22 = sp[SP_A11], sp[SP_A12], sp[SP_A21], sp[SP_A22]
        f0, f1 = ss[SS_F1], ss[SS_F1_RATE]
        ss[SS_F1] = a11 * f0 + a12 * f1 + sp[SP_B1] * y1
        ss[SS_F1_RATE] = a21 * f0 + a22 * f1 + sp[SP_B2] * y1
        f0, f1 = ss[SS_F2], ss[SS_F2_RATE]
        ss[SS_F2] = a11 * f0 + a12 * f1 + sp[SP_B1] * y2
        ss[SS_F2_RATE] = a21 * f0 + a22 * f1 + sp[SP_B2] * y2
    else:
        v1 = xp[XP_THETA_DOT]
        v2 = xp[XP_PSI_DOT]
    delay = int(sp[SP_DELAY])
    if delay == 0:
        meas[MEAS_Y1] = y1
        meas[MEAS_Y2] = y2
        meas[MEAS_Y1_DOT] = v1
        meas[MEAS_Y2_DOT] = v2
        return
    n = delay + 1
    k = int(ss[SS_INDEX])
    base = SS_RING + N_MEAS * (k % n)
    ss[base + MEAS_Y1] = y1
    ss[base + MEAS_Y2] = y2
    ss[base + MEAS_Y1_DOT] = v1
    ss[base + MEAS_Y2_DOT] = v2
    old = SS_RING + N_MEAS * ((k + 1) % n)  # the slot written delay samples ago
    meas[MEAS_Y1] = ss[old + MEAS_Y1]
    meas[MEAS_Y2] = ss[old + MEAS_Y2]
    meas[MEAS_Y1_DOT] = ss[old + MEAS_Y1_DOT]
    meas[MEAS_Y2_DOT] = ss[old + MEAS_Y2_DOT]
    ss[SS_INDEX] = float((k + 1) % n)
