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

# Layout of the sensor parameter vector.
(SP_Q1, SP_Q2, SP_STD1, SP_STD2, SP_FILTER, SP_A11, SP_A12, SP_A21, SP_A22, SP_B1, SP_B2, SP_DELAY) = range(12)
N_SP = 12
# Layout of the sensor state: filter states of both axes, ring index, ring of (y1, y2, y1_dot, y2_dot).
SS_F, SS_INDEX, SS_RING = 0, 4, 5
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
    for i, c in enumerate(sensor.counts_per_rev):
        sp[SP_Q1 + i] = 2.0 * math.pi / c if c > 0 else 0.0
    sp[SP_STD1:SP_STD2 + 1] = sensor.noise_std
    if sensor.velocity == "filter":
        a, b = filter_matrices(sensor.velocity_cutoff, sensor.velocity_damping, h)
        sp[SP_FILTER] = 1.0
        sp[SP_A11:SP_A22 + 1] = a.ravel()
        sp[SP_B1:SP_B2 + 1] = b
    sp[SP_DELAY] = sensor.delay
    return sp


def initial_state(sp: np.ndarray, xp0: np.ndarray) -> np.ndarray:
    """Sensor state at t = 0 (filters at ``[y_0, x2(0)]``, ring full of the first sample)."""
    delay = int(sp[SP_DELAY])
    ss = np.zeros(SS_RING + 4 * (delay + 1))
    y = [_quantise(xp0[i], sp[SP_Q1 + i]) for i in range(2)]
    ss[SS_F:SS_F + 4] = [y[0], xp0[2], y[1], xp0[3]]
    ss[SS_RING:] = np.tile([y[0], y[1], xp0[2], xp0[3]], delay + 1)
    return ss


def noise_block(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` samples of the standard-normal noise of both axes, shape ``(n, 2)``, in the order
    the sampling instants use them (a run's stream does not depend on how it is chunked)."""
    return rng.standard_normal((n, 2))


@inlined_kernel
def _quantise(x, q):
    if q > 0.0:
        return q * math.floor(x / q + 0.5)
    return x


@inlined_kernel
def sense(xp, sp, ss, noise, meas):
    """One sampling instant: writes ``meas = [y1, y2, y1_dot, y2_dot]`` seen by the controller
    and advances the sensor state ``ss``; ``xp`` the true plant state, ``noise`` 2 standard normals."""
    y1 = _quantise(xp[0], sp[SP_Q1]) + sp[SP_STD1] * noise[0]
    y2 = _quantise(xp[1], sp[SP_Q2]) + sp[SP_STD2] * noise[1]
    if sp[SP_FILTER] != 0.0:
        v1 = ss[SS_F + 1]
        v2 = ss[SS_F + 3]
        a11, a12, a21, a22 = sp[SP_A11], sp[SP_A12], sp[SP_A21], sp[SP_A22]
        f0, f1 = ss[SS_F], ss[SS_F + 1]
        ss[SS_F] = a11 * f0 + a12 * f1 + sp[SP_B1] * y1
        ss[SS_F + 1] = a21 * f0 + a22 * f1 + sp[SP_B2] * y1
        f0, f1 = ss[SS_F + 2], ss[SS_F + 3]
        ss[SS_F + 2] = a11 * f0 + a12 * f1 + sp[SP_B1] * y2
        ss[SS_F + 3] = a21 * f0 + a22 * f1 + sp[SP_B2] * y2
    else:
        v1 = xp[2]
        v2 = xp[3]
    delay = int(sp[SP_DELAY])
    if delay == 0:
        meas[0] = y1
        meas[1] = y2
        meas[2] = v1
        meas[3] = v2
        return
    n = delay + 1
    k = int(ss[SS_INDEX])
    base = SS_RING + 4 * (k % n)
    ss[base] = y1
    ss[base + 1] = y2
    ss[base + 2] = v1
    ss[base + 3] = v2
    old = SS_RING + 4 * ((k + 1) % n)  # the slot written delay samples ago
    meas[0] = ss[old]
    meas[1] = ss[old + 1]
    meas[2] = ss[old + 2]
    meas[3] = ss[old + 3]
    ss[SS_INDEX] = float((k + 1) % n)
