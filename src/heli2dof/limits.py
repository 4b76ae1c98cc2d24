"""Deprecated alias of :mod:`heli2dof.sim.limits` (the resource limits of a run), kept for one release."""

import sys

from .sim import limits as _limits

sys.modules[__name__] = _limits
