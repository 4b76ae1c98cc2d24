"""Rounding to a grid, shared by the encoder (angles) and the DAC (voltages)."""

from __future__ import annotations

import math

from .._jit import inlined_kernel


@inlined_kernel
def quantise(x, step):
    """``x`` rounded to the nearest multiple of ``step`` (``step = 0``: unchanged)."""
    if step > 0.0:
        return step * math.floor(x / step + 0.5)
    return x
