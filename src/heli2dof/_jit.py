"""The one compilation setting every kernel uses (:data:`OPTIONS`).

``cache=True`` keeps compiled code on disk (``NUMBA_CACHE_DIR``); ``error_model="numpy"``
lets a division by zero give inf/NaN, as in numpy, instead of raising: the simulator
detects non-finite values itself and reports them as divergence, and the hot loop is
spared a branch per division. ``_nrt=False`` compiles without numba's runtime: no kernel
allocates (the callers pass every buffer), so no array argument or view is reference
counted; those atomic counts were a third of the closed loop's time (measured with perf:
benchmarks/closed_loop.py went from 456 to 864 times real time). ``NUMBA_DISABLE_JIT=1``
runs every kernel as Python.

The cache lives in a folder named after a hash of heli2dof's sources
(``NUMBA_CACHE_DIR/src-<hash>``, or ``~/.cache/heli2dof/numba/src-<hash>`` when the variable is
unset). Numba checks a cached kernel against its own file only, but the kernels read constants
from other modules at compile time (the named slots of :mod:`heli2dof.layout`, the codes of
:mod:`heli2dof.codes`): a kernel cached before such a constant changed would run with the old
value. Any change to any source file now selects a fresh folder.
"""

import hashlib
import os
import sys
from pathlib import Path

import llvmlite.binding as _llvm
from numba import njit
from numba.core import config as _numba_config

# LLVM's inliner leaves the model's functions (plant terms, reference, time shift, bounds) as calls
# inside a loop over runs at its default threshold, and a loop with a call is not vectorised
# (measured per function: the lane loops vectorise 3-20x with the threshold raised).
_llvm.set_option("", "-inline-threshold=3000")


def source_key(package: Path = Path(__file__).resolve().parent) -> str:
    """A hash of every ``.py`` file of the package (names and contents): the cache folder's name."""
    h = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        h.update(path.relative_to(package).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _keyed_cache_dir() -> str:
    base = _numba_config.CACHE_DIR or os.path.join(os.path.expanduser("~"), ".cache", "heli2dof", "numba")
    if os.path.basename(base).startswith("src-"):  # set already (a process that imported this twice)
        return base
    return os.path.join(base, f"src-{source_key()}")


def first_use_notice(folder: str, stream=None) -> bool:
    """Say on ``stream`` (default stderr) that the kernels are about to be compiled, when the cache
    ``folder`` holds none yet; only on a terminal and in the main process (not a sweep's workers),
    so that pipes, logs and tests stay as they were. Returns whether it said so.

    Without it a first ``heli2dof run`` waits minutes in silence (docs/science/speed.md measures
    the compile: ``benchmarks/compile_time.py``)."""
    import multiprocessing

    from .progress import on_terminal

    stream = sys.stderr if stream is None else stream
    if not on_terminal(stream) or multiprocessing.parent_process() is not None:
        return False
    if os.path.isdir(folder) and os.listdir(folder):  # numba's index files sit in subfolders of it
        return False
    stream.write(f"heli2dof: compiling the simulation kernels for these sources, once (a few minutes); "
                 f"cached in {folder}\n")
    stream.flush()
    return True


# before any kernel is decorated: numba reads the folder when a cached function is created
_numba_config.CACHE_DIR = _keyed_cache_dir()
first_use_notice(_numba_config.CACHE_DIR)

#: Options of every compiled kernel (the loop and the laws add their explicit signatures).
OPTIONS = {"cache": True, "error_model": "numpy", "_nrt": False}

kernel = njit(**OPTIONS)

#: The same, inlined into its callers at numba's level: for the closed-loop right-hand side
#: and the controller it calls, which take a dozen array arguments each; measured
#: ~10 % faster (benchmarks/closed_loop.py).
inlined_kernel = njit(inline="always", **OPTIONS)


#: Columns of every ``(fields, runs)`` array of the lane kernels (:mod:`heli2dof.sim.ensemble_loop`):
#: a compile-time constant, so that LLVM sees the distance between two fields of a run and can
#: vectorise across runs (with the width read from the array it cannot prove a field's store does
#: not overlap another field's load: measured, the lane loops stayed scalar).
LANE_WIDTH = 16


def _fixed_width_intrinsic():
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic
    from numba.np.arrayobj import make_array

    @intrinsic
    def fixed_width(typingctx, a):
        """``a`` (a 2-D C array of ``LANE_WIDTH`` columns) with its width and strides as constants."""
        if not (isinstance(a, types.Array) and a.ndim == 2 and a.layout == "C"):
            return None

        def codegen(context, builder, signature, args):
            ary = make_array(a)(context, builder, args[0])
            out = make_array(a)(context, builder)
            item = context.get_abi_sizeof(context.get_data_type(a.dtype))
            rows = cgutils.unpack_tuple(builder, ary.shape)[0]
            const = context.get_constant
            context.populate_array(out, data=ary.data, shape=[rows, const(types.intp, LANE_WIDTH)],
                                   strides=[const(types.intp, LANE_WIDTH * item), const(types.intp, item)],
                                   itemsize=const(types.intp, item), meminfo=ary.meminfo, parent=ary.parent)
            return out._getvalue()

        return a(a), codegen

    return fixed_width


fixed_width = _fixed_width_intrinsic()
