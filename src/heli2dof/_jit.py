"""The one compilation setting every kernel uses.

``cache=True`` keeps compiled code on disk (``NUMBA_CACHE_DIR``); ``error_model="numpy"``
lets a division by zero give inf/NaN, as in numpy, instead of raising: the simulator
detects non-finite values itself and reports them as divergence, and the hot loop is
spared a branch per division. ``NUMBA_DISABLE_JIT=1`` runs every kernel as Python.
"""

from numba import njit

kernel = njit(cache=True, error_model="numpy")

#: The same, inlined into its callers at numba's level: for the closed-loop right-hand side
#: and the controller it calls, which take a dozen array arguments each; measured
#: ~10 % faster (benchmarks/closed_loop.py).
inlined_kernel = njit(cache=True, error_model="numpy", inline="always")
