"""Four doubles in one vector register, for the lane kernels (:mod:`heli2dof.controllers.lanes`).

A value of type :data:`double4` is LLVM's ``<4 x double>``: four runs' copies of one quantity,
kept in a register across the iterations of a loop, where the loop vectoriser could only keep
them in memory. The lane kernels' loops over the network's nodes carry a recurrence and running
sums per run; written with the run index innermost, each node stores and reloads them, and the
pass was bound by those stores (36 ns a run, measured). LLVM's SLP vectoriser, which would pack
four scalar copies into a register by itself, is off in numba since numba#8852 (miscompilations),
and turning it on would change the code of every numba function in the process; this module
writes the four-wide operations out instead (15 ns a run for the same pass, measured).

The operations are LLVM's element-wise ``fmul``, ``fadd``, ``fsub`` and ``llvm.sqrt`` without
fast-math flags: each lane is the IEEE operation on its double, bit for bit what the scalar code
computes (tested in tests/test_simd.py). Under ``NUMBA_DISABLE_JIT=1`` the same functions act on
numpy arrays of four.

* :func:`load4` ``(a, row, col)``: ``a[row, col:col + 4]`` of a 2-D C array of float64, with no
  bounds or negative-index check (the caller keeps ``0 <= col <= a.shape[1] - 4``).
* :func:`store4` ``(a, row, col, v)``: ``a[row, col:col + 4] = v``.
* :func:`mul4`, :func:`add4`, :func:`sub4` ``(u, v)``, :func:`sqrt4` ``(u)``: element-wise.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import config
from numba.extending import models, register_model

#: Lanes of a :data:`double4`.
WIDTH = 4
_VECTOR = ir.VectorType(ir.DoubleType(), WIDTH)


class Double4(types.Type):
    """Numba's type of four float64 in one ``<4 x double>`` value.

    A module-level class: numba's cache pickles the types of a cached kernel's callees, and a
    class pickled by reference comes back as this class, with its data model (a class defined in
    a function would be pickled by value and come back as a class numba has no model for).
    """

    def __init__(self):
        super().__init__(name="double4")


@register_model(Double4)
class _Double4Model(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _VECTOR)


def _compiled():
    from numba.core import cgutils
    from numba.extending import intrinsic
    from numba.np.arrayobj import make_array

    double4 = Double4()
    vector = _VECTOR

    def is_row_array(a):
        return isinstance(a, types.Array) and a.ndim == 2 and a.layout == "C" and a.dtype == types.float64

    def address(context, builder, aty, ary, row, col):
        arr = make_array(aty)(context, builder, ary)
        item = cgutils.get_item_pointer2(context, builder, data=arr.data, shape=cgutils.unpack_tuple(builder, arr.shape),
                                         strides=cgutils.unpack_tuple(builder, arr.strides), layout=aty.layout,
                                         inds=[row, col], wraparound=False, boundscheck=False)
        return builder.bitcast(item, vector.as_pointer())

    @intrinsic
    def load4(typingctx, a, row, col):
        """``a[row, col:col + 4]`` as one :data:`double4`."""
        if not (is_row_array(a) and isinstance(row, types.Integer) and isinstance(col, types.Integer)):
            return None

        def codegen(context, builder, sig, args):
            return builder.load(address(context, builder, sig.args[0], *args), align=8)

        return double4(a, row, col), codegen

    @intrinsic
    def store4(typingctx, a, row, col, v):
        """``a[row, col:col + 4] = v``."""
        if not (is_row_array(a) and isinstance(row, types.Integer) and isinstance(col, types.Integer) and v == double4):
            return None

        def codegen(context, builder, sig, args):
            builder.store(args[3], address(context, builder, sig.args[0], *args[:3]), align=8)
            return context.get_dummy_value()

        return types.void(a, row, col, v), codegen

    def binary(op, name):
        def elementwise(typingctx, u, v):
            if not (u == double4 and v == double4):
                return None

            def codegen(context, builder, sig, args):
                return getattr(builder, op)(*args)

            return double4(u, v), codegen

        # its own name in numba's messages and dumps (one factory, three operations)
        elementwise.__name__ = elementwise.__qualname__ = name
        elementwise.__doc__ = f"Element-wise ``{op}`` of two :data:`double4` (IEEE, no fast-math flags)."
        return intrinsic(elementwise)

    @intrinsic
    def sqrt4(typingctx, u):
        """Element-wise square root (``llvm.sqrt``, correctly rounded as ``math.sqrt``)."""
        if u != double4:
            return None

        def codegen(context, builder, sig, args):
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vector, [vector]), "llvm.sqrt.v4f64")
            return builder.call(fn, args)

        return double4(u), codegen

    return double4, load4, store4, binary("fmul", "mul4"), binary("fadd", "add4"), binary("fsub", "sub4"), sqrt4


def _interpreted():
    """The same operations on numpy arrays of four, for ``NUMBA_DISABLE_JIT=1``."""

    def load4(a, row, col):
        return np.array(a[row, col:col + WIDTH])

    def store4(a, row, col, v):
        a[row, col:col + WIDTH] = v

    return (None, load4, store4, np.multiply, np.add, np.subtract, np.sqrt)


double4, load4, store4, mul4, add4, sub4, sqrt4 = _interpreted() if config.DISABLE_JIT else _compiled()
