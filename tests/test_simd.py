"""heli2dof._simd: four doubles in one register compute what the scalar code computes, bit for bit."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numba import njit
from numba.core import config
from numba.core.errors import TypingError

from heli2dof._simd import WIDTH, add4, load4, mul4, sqrt4, store4, sub4

JIT = not config.DISABLE_JIT
doubles = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True, width=64)
quads = st.lists(doubles, min_size=WIDTH, max_size=WIDTH)


@njit(error_model="numpy")
def _vector(a, out):
    u = load4(a, 0, 0)
    v = load4(a, 1, 0)
    store4(out, 0, 0, mul4(u, v))
    store4(out, 1, 0, add4(u, v))
    store4(out, 2, 0, sub4(u, v))
    store4(out, 3, 0, sqrt4(u))
    store4(out, 4, 0, mul4(u, sub4(mul4(v, u), mul4(v, v))))  # a chain, as in the adaptive law


@njit(error_model="numpy")
def _scalar(a, out):
    for k in range(WIDTH):
        u = a[0, k]
        v = a[1, k]
        out[0, k] = u * v
        out[1, k] = u + v
        out[2, k] = u - v
        out[3, k] = math.sqrt(u)
        out[4, k] = u * (v * u - v * v)


def _same(x, y):
    """Equal bits, NaN matching any NaN (the sign and payload of a NaN are not part of IEEE's result)."""
    both_nan = np.isnan(x) & np.isnan(y)
    return bool(np.all(both_nan | (x.view(np.uint64) == y.view(np.uint64))))


@settings(max_examples=300, deadline=None)
@given(quads, quads)
def test_double4_operations_are_the_scalar_ieee_operations_bit_for_bit(u, v):
    a = np.array([u, v])
    vec, sca = np.full((5, WIDTH), 7.0), np.full((5, WIDTH), 7.0)
    with np.errstate(all="ignore"):
        _vector(a, vec)
        _scalar(a, sca)
        ref = np.array([a[0] * a[1], a[0] + a[1], a[0] - a[1], np.sqrt(a[0]), a[0] * (a[1] * a[0] - a[1] * a[1])])
    assert _same(vec, sca)
    assert _same(vec, ref)


@njit
def _copy_block(a, out, row, col):
    store4(out, row, col, load4(a, row, col))


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 6), st.integers(1, 5), st.data())
def test_load_and_store_address_one_row_and_four_columns(rows, blocks, data):
    width = WIDTH * blocks
    row = data.draw(st.integers(0, rows - 1))
    col = data.draw(st.integers(0, width - WIDTH))
    a = np.arange(rows * width, dtype=np.float64).reshape(rows, width)
    out = np.full_like(a, -1.0)
    _copy_block(a, out, row, col)
    expected = np.full_like(a, -1.0)
    expected[row, col:col + WIDTH] = a[row, col:col + WIDTH]
    np.testing.assert_array_equal(out, expected)


@pytest.mark.skipif(not JIT, reason="typing errors are the compiled path's")
@pytest.mark.parametrize("bad", [np.zeros(8), np.zeros((2, 8), dtype=np.float32), np.zeros((8, 2)).T])
def test_load4_refuses_arrays_that_are_not_two_dimensional_c_float64(bad):
    @njit
    def first(a):
        return load4(a, 0, 0)

    with pytest.raises(TypingError):
        first(bad)


@pytest.mark.skipif(not JIT, reason="typing errors are the compiled path's")
@pytest.mark.parametrize("op,name", [(add4, "add4"), (sub4, "sub4"), (mul4, "mul4")], ids=["add4", "sub4", "mul4"])
def test_arithmetic_refuses_a_plain_float_naming_the_operation(op, name):
    @njit
    def mixed(a):
        return op(load4(a, 0, 0), 1.0)

    with pytest.raises(TypingError, match=name):
        mixed(np.zeros((1, 4)))
