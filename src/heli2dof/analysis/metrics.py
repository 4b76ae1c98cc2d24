"""Deprecated alias of :mod:`heli2dof.sim.metrics`, kept for one release.

The run metrics moved into the sim layer, where the loop computes them while a run goes
(and the result files need them). This name is the same module object, private names included.
"""

import sys

from ..sim import metrics as _metrics

sys.modules[__name__] = _metrics
