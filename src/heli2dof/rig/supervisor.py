"""The safety supervisor between the controller and the rig (the ``[rig]`` table).

Per period, before anything is written: a measured angle beyond ``rig.angle_limit`` or a rate
beyond ``rig.rate_limit`` (absolute, per axis) trips; a non-finite command trips; a finite one
is clipped to ``+-rig.voltage_limit`` (a clip is not a trip: the amplifier would saturate too).
After the period: ``rig.watchdog`` missed deadlines in a row trip. A trip is a
:class:`SafetyTrip` with its reason; the runner then writes zero volts, disables the motors and
ends the run with status ``safety_stop``.
"""

from __future__ import annotations

import math

from ..codes import AXES
from ..errors import SafetyTrip  # noqa: F401 - re-exported


class Supervisor:
    """Checks of one run; ``rig`` a :class:`~heli2dof.scenario.config.Rig`."""

    def __init__(self, rig):
        self.rig = rig
        self.misses_in_a_row = 0

    def measurement(self, t: float, y, y_dot) -> None:
        """SafetyTrip if an angle of ``y`` is beyond ``rig.angle_limit`` or a rate of ``y_dot`` beyond
        ``rig.rate_limit`` (absolute, per axis; a non-finite value trips too)."""
        r = self.rig
        for i in range(2):
            if not (abs(y[i]) <= r.angle_limit[i]):
                raise SafetyTrip(f"{AXES[i]} angle {y[i]:.4g} rad at t = {t:.4g} s beyond rig.angle_limit "
                                 f"{r.angle_limit[i]:g} rad")
            if not (abs(y_dot[i]) <= r.rate_limit[i]):
                raise SafetyTrip(f"{AXES[i]} rate {y_dot[i]:.4g} rad/s at t = {t:.4g} s beyond rig.rate_limit "
                                 f"{r.rate_limit[i]:g} rad/s")

    def command(self, t: float, u1: float, u2: float) -> tuple[float, float]:
        """The voltages to write: ``(u1, u2)`` clipped to the limit; SafetyTrip if not finite."""
        if not (math.isfinite(u1) and math.isfinite(u2)):
            raise SafetyTrip(f"non-finite command [{u1!r}, {u2!r}] at t = {t:.4g} s")
        lim = self.rig.voltage_limit
        return min(max(u1, -lim[0]), lim[0]), min(max(u2, -lim[1]), lim[1])

    def period(self, t: float, missed: bool) -> None:
        """Count the deadlines missed in a row (``missed``: this period's; a met one resets the count);
        SafetyTrip when the count reaches ``rig.watchdog``."""
        self.misses_in_a_row = self.misses_in_a_row + 1 if missed else 0
        if self.misses_in_a_row >= self.rig.watchdog:
            raise SafetyTrip(f"watchdog: {self.misses_in_a_row} deadlines missed in a row at t = {t:.4g} s "
                             f"(rig.watchdog = {self.rig.watchdog})")
