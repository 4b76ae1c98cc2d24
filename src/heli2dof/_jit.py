"""The one compilation setting every kernel uses (:data:`OPTIONS`).

``cache=True`` keeps compiled code on disk (``NUMBA_CACHE_DIR``); ``error_model="numpy"``
lets a division by zero give inf/NaN, as in numpy, instead of raising: the simulator
detects non-finite values itself and reports them as divergence, and the hot loop is
spared a branch per division. ``_nrt=False`` compiles without numba's runtime: no kernel
allocates (the callers pass every buffer), so no array argument or view is reference
counted; those atomic counts were a third of the closed loop's time (measured with perf:
benchmarks/closed_loop.py went from 456 to 864 times real time). ``NUMBA_DISABLE_JIT=1``
runs every kernel as Python.
"""

from numba import njit

#: Options of every compiled kernel (the loop and the laws add their explicit signatures).
OPTIONS = {"cache": True, "error_model": "numpy", "_nrt": False}

kernel = njit(**OPTIONS)

#: The same, inlined into its callers at numba's level: for the closed-loop right-hand side
#: and the controller it calls, which take a dozen array arguments each; measured
#: ~10 % faster (benchmarks/closed_loop.py).
inlined_kernel = njit(inline="always", **OPTIONS)
