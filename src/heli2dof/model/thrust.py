"""The thrust a rotor makes against the voltage that drives it (the true plant only).

The model (1)-(2) is linear in the voltage: the torque about an axis is ``L v`` (``L_ff`` ...
``L_dd``). A real rotor's thrust grows with the square of its speed, and its speed with the
voltage, so the torque grows about as ``v^2``; and a rotor below a few volts moves nothing
(the friction of the pivots holds the body). :func:`thrust` maps the voltage ``v`` that
drives the rotor (after saturation, DAC and lag, :mod:`heli2dof.components.actuator`) to the
*effective* voltage ``f(v)`` that multiplies the torque constants, per channel::

    linear     f(v) = v                                           (the paper; dead_zone = 0)
               f(v) = sign(v) max(|v| - v0, 0)                    (dead_zone = v0 > 0)
    quadratic  f(v) = sign(v) k_q max(|v| - v0, 0)^2              (sign kept: a reversed rotor pushes back)

so the torque ``L f(v)`` is continuous, odd in ``v`` and zero on ``|v| <= v0``. The controllers
keep the linear nominal model: the mismatch is what the quadratic mode is for.

Identification (``k_q``, the default :data:`QUADRATIC_GAIN`), from published AERO data:

* ``YangZhu-uestc/Quanser-AERO-2-DOF-helicopter-Model-Identification``,
  ``curve_fitting_data.m``: 25 pairs (pitch torque, pitch voltage) from 0 to 23.5 V measured on
  an AERO in half-quadrotor mode. A least-squares fit of ``tau = c max(V - v0, 0)^2`` gives
  ``c = 7.30e-5 N m/V^2`` (standard error 1.1e-6), ``v0 = 0.44 V`` (standard error 0.13),
  residual 3.1e-4 N m rms; a free power law gives ``V^2.05``. With the paper's
  ``L_ff = 0.0011 N m/V`` the pitch torque ``L_ff k_q v^2`` equals ``c v^2`` for
  ``k_q = c / L_ff = 0.0664 /V``: the linear constant is the quadratic's slope at
  ``v = 1 / (2 k_q) = 7.5 V``.
* ``finnferdinand/orbital-stabilization-quanser-aero`` (NTNU thesis), ``Thrust
  Coefficients/coefficient_estimation.m``: rotor speed about linear in the voltage
  (17.4 rad/s per V), sin(pitch) proportional to speed squared (R^2 0.995 and 0.997), and no
  measurable pitch deflection at 1 and 2 V on the main rotor (the first at 3 V): the dead zone
  :data:`AERO_DEAD_ZONE` = 2 V of the ``quanser_aero2`` scenarios.

Both are rigs of the AERO family, not the plant of the paper; the numbers are figures to build
realism on, not a calibration of any particular unit.
"""

from __future__ import annotations

import math

from .._jit import kernel

#: Thrust modes of ``plant.thrust`` and their codes in the compiled plant.
THRUST_MODES = ("linear", "quadratic")
THRUST_LINEAR, THRUST_QUADRATIC = 0, 1

#: Measured quadratic coefficient of the AERO's pitch torque, N m / V^2 (YangZhu-uestc data, fitted above).
AERO_TORQUE_PER_V2 = 7.30e-5
#: ``k_q`` that makes the paper's ``L_ff`` times ``k_q v^2`` the measured torque, 1/V.
QUADRATIC_GAIN = AERO_TORQUE_PER_V2 / 0.0011
#: Voltage below which the AERO's body does not move (NTNU data), V.
AERO_DEAD_ZONE = 2.0


@kernel
def thrust(v, mode, gain, dead_zone):
    """Effective voltage ``f(v)`` of one channel (module docstring); ``mode`` a ``THRUST_*`` code.

    ``mode = THRUST_LINEAR`` with ``dead_zone = 0`` returns ``v`` itself (bit for bit).
    """
    if mode == THRUST_LINEAR and dead_zone == 0.0:
        return v
    a = abs(v) - dead_zone
    if a <= 0.0:
        return 0.0
    if mode == THRUST_QUADRATIC:
        a = gain * a * a
    return math.copysign(a, v)


@kernel
def thrust_slope(v, mode, gain, dead_zone):
    """``df/dv`` of :func:`thrust` (0 inside the dead zone; at its edge the right-hand value of
    the quadratic, 0, and of the linear map, 1)."""
    if mode == THRUST_LINEAR and dead_zone == 0.0:
        return 1.0
    a = abs(v) - dead_zone
    if a < 0.0 or (a == 0.0 and mode == THRUST_QUADRATIC):
        return 0.0
    if mode == THRUST_QUADRATIC:
        return 2.0 * gain * a
    return 1.0


def require_linear(plant, what: str) -> None:
    """Refuse a true plant whose thrust is not linear in the voltage, for an analysis (``what``)
    whose model of the plant is (the feasibility certificates and optimal-control bound, the
    conditions of Theorem 1): :class:`~heli2dof.errors.InputError` naming the keys."""
    from ..errors import InputError

    if plant.thrust != "linear" or any(v != 0.0 for v in plant.dead_zone):
        raise InputError(f"plant.thrust = {plant.thrust!r}, plant.dead_zone = {list(plant.dead_zone)}: {what} "
                         "models the true plant's torque as linear in the voltage; it needs plant.thrust = \"linear\" "
                         "and plant.dead_zone = 0 (--set plant.thrust=linear --set plant.dead_zone=0)")
