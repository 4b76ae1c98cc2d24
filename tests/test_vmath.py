"""heli2dof.vmath: each function within its stated ulp bound of ``math``, the special values, the same
numbers as plain Python, and a lane loop over them that LLVM vectorises (no libm call left in it)."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba import njit
from numba.core import config

from heli2dof import vmath

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
JIT = not config.DISABLE_JIT


def ulps(got: float, want: float) -> float:
    """|got - want| in units of the spacing of the doubles at ``want`` (0 for matching specials)."""
    if math.isnan(want) or math.isinf(want) or want == 0.0:
        same = (math.isnan(got) and math.isnan(want)) or got == want
        return 0.0 if same else math.inf
    return abs(got - want) / math.ulp(want)


# name: (vmath function, math reference, bound in ulp as the docstring states it)
ONE_ARG = {
    "exp": (vmath.exp, math.exp, 1),
    "expm1": (vmath.expm1, math.expm1, 1),
    "tanh": (vmath.tanh, math.tanh, 4),
    "log": (vmath.log, math.log, 1),
    "log1p": (vmath.log1p, math.log1p, 1),
    "sin": (vmath.sin, math.sin, 1),
    "cos": (vmath.cos, math.cos, 1),
    "tan": (vmath.tan, math.tan, 3),
}


def _reference(g, x):
    try:
        return g(x)
    except OverflowError:
        return math.inf
    except ValueError:  # math raises where C returns -inf or NaN
        return -math.inf if x == 0.0 or (g is math.log1p and x == -1.0) else math.nan


def _check(name, x):
    f, g, bound = ONE_ARG[name]
    assert ulps(f(x), _reference(g, x)) <= bound, (name, x, f(x), _reference(g, x))


def _doubles(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


TRIG_RANGE = _doubles(-vmath.TRIG_FULL_ACCURACY, vmath.TRIG_FULL_ACCURACY)


@given(_doubles(-746.0, 709.78))
def test_exp_is_within_1_ulp_of_math(x):
    _check("exp", x)


@given(st.floats(allow_nan=False))
def test_exp_expm1_tanh_are_within_their_bounds_over_every_double(x):
    for name in ("exp", "expm1", "tanh"):
        _check(name, x)


@given(_doubles(-60.0, 60.0))
def test_expm1_and_tanh_are_within_their_bounds_where_the_kernels_use_them(x):
    _check("expm1", x)
    _check("tanh", x)
    _check("tanh", x * 1e-6)


@given(st.floats(min_value=0.0, allow_nan=False))
def test_log_is_within_1_ulp_over_the_positive_doubles_subnormals_included(x):
    _check("log", x)


@given(st.floats(min_value=-1.0, allow_nan=False))
def test_log1p_is_within_1_ulp_over_its_domain(x):
    _check("log1p", x)


@given(_doubles(-1.0, 0.0))
def test_log1p_is_within_1_ulp_where_the_barrier_uses_it(x):
    _check("log1p", x)  # atvblf_value: log1p(-(z/k)^n) with |z| < k


@given(TRIG_RANGE)
def test_sin_cos_tan_are_within_their_bounds_in_the_full_accuracy_range(x):
    for name in ("sin", "cos", "tan"):
        _check(name, x)


@given(_doubles(-200.0, 200.0))
def test_sin_cos_tan_are_within_their_bounds_over_the_kernels_arguments(x):
    for name in ("sin", "cos", "tan"):
        _check(name, x)
    s, c = vmath.sincos(x)
    assert (s, c) == (vmath.sin(x), vmath.cos(x))


def test_trig_is_accurate_at_the_doubles_nearest_multiples_of_half_pi():
    """Where the reduced argument cancels most (x next to k pi/2), the result is still within 1 ulp
    (relative): the reduction keeps pi/2 to 152 bits."""
    for k in [1, 2, 3, 4, 5, 100, 1000, 12345, 2**19, 2**20 - 1]:
        x0 = k * math.pi / 2
        for x in (math.nextafter(x0, -math.inf), x0, math.nextafter(x0, math.inf)):
            for name in ("sin", "cos"):
                _check(name, x)


def test_trig_beyond_its_range_gives_nan_and_in_between_an_error_of_the_argument_spacing():
    assert math.isnan(vmath.sin(2.0**51)) and math.isnan(vmath.cos(-1e300)) and math.isnan(vmath.tan(1e20))
    rng = np.random.default_rng(3)
    for x in rng.uniform(vmath.TRIG_FULL_ACCURACY, vmath.TRIG_LIMIT, 2000) * rng.choice([-1, 1], 2000):
        x = float(x)
        assert abs(vmath.sin(x) - math.sin(x)) <= 4 * math.ulp(x)
        assert abs(vmath.cos(x) - math.cos(x)) <= 4 * math.ulp(x)


def _pow_reference(x, y):
    try:
        return math.pow(x, y)
    except (OverflowError, ValueError):  # C gives inf (overflow, and 0 to a negative power)
        return math.inf


@given(_doubles(0.0, 1e6), _doubles(-8.0, 8.0))
def test_pow_of_a_positive_base_with_a_moderate_exponent_is_within_2_ulp(x, y):
    want = _pow_reference(x, y)
    if want == 0.0 or want >= 2.2250738585072014e-308 or math.isinf(want):  # not subnormal
        assert ulps(vmath.pow(x, y), want) <= 2, (x, y)


@given(_doubles(1e-5, 1e5), _doubles(-64.0, 64.0))
def test_pow_of_a_positive_base_with_a_large_exponent_is_within_6_ulp(x, y):
    want = _pow_reference(x, y)
    if want == 0.0 or want >= 2.2250738585072014e-308 or math.isinf(want):
        assert ulps(vmath.pow(x, y), want) <= 6, (x, y)


@given(_doubles(-1e3, 1e3), st.integers(-12, 12))
def test_pow_of_a_negative_base_with_integer_exponent_keeps_the_sign_of_the_parity(x, n):
    y = float(n)
    try:
        want = math.pow(x, y)
    except (OverflowError, ZeroDivisionError, ValueError):
        return
    if want == 0.0 or abs(want) < 2.2250738585072014e-308:
        return
    assert ulps(vmath.pow(x, y), want) <= 2, (x, y)


def test_pow_of_the_kernels_uses_matches_math():
    """time_shift: r^n and r^(n-1) of r >= 0; atvblf: (z/k)^n, z^(n-1) (z of either sign), k^n."""
    for r in (0.0, 1e-300, 0.3, 1.0, 2.5, 1e16 / 0.3):
        for n in (2.0, 4.0, 6.0, 3.5):
            assert ulps(vmath.pow(r, n), math.pow(r, n)) <= 3
            assert ulps(vmath.pow(r, n - 1.0), math.pow(r, n - 1.0)) <= 3
    for z in (-0.7, -1e-3, 1e-3, 0.7):
        for n in (2.0, 4.0, 6.0):
            assert ulps(vmath.pow(z, n - 1.0), math.pow(z, n - 1.0)) <= 3
            assert ulps(vmath.pow(z, n), math.pow(z, n)) <= 3


INF, NAN = math.inf, math.nan

SPECIALS = [
    (vmath.exp, [(INF, INF), (-INF, 0.0), (NAN, NAN), (709.79, INF), (-745.2, 0.0), (0.0, 1.0), (-0.0, 1.0)]),
    (vmath.expm1, [(INF, INF), (-INF, -1.0), (NAN, NAN), (709.79, INF), (0.0, 0.0), (-0.0, -0.0)]),
    (vmath.tanh, [(INF, 1.0), (-INF, -1.0), (NAN, NAN), (0.0, 0.0), (-0.0, -0.0), (30.0, 1.0)]),
    (vmath.log, [(0.0, -INF), (-0.0, -INF), (-1.0, NAN), (INF, INF), (-INF, NAN), (NAN, NAN), (1.0, 0.0),
                 (5e-324, math.log(5e-324))]),
    (vmath.log1p, [(-1.0, -INF), (-2.0, NAN), (INF, INF), (-INF, NAN), (NAN, NAN), (0.0, 0.0), (-0.0, -0.0)]),
    (vmath.sin, [(INF, NAN), (-INF, NAN), (NAN, NAN), (0.0, 0.0), (-0.0, -0.0)]),
    (vmath.cos, [(INF, NAN), (-INF, NAN), (NAN, NAN), (0.0, 1.0), (-0.0, 1.0)]),
    (vmath.tan, [(INF, NAN), (-INF, NAN), (NAN, NAN), (0.0, 0.0), (-0.0, -0.0)]),
]


def _same(a, b):
    return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))


@pytest.mark.parametrize("f, cases", SPECIALS, ids=lambda v: getattr(v, "__name__", ""))
def test_special_values_overflow_underflow_and_signed_zeros(f, cases):
    for x, want in cases:
        assert _same(f(x), want), (f, x, f(x), want)


def test_exp_underflows_through_the_subnormals():
    for x in (-708.5, -720.0, -740.0, -744.5):
        assert ulps(vmath.exp(x), math.exp(x)) <= 1 and 0.0 < vmath.exp(x) < 2.3e-308


POW_SPECIALS = [
    ((NAN, 0.0), 1.0), ((1.0, NAN), 1.0), ((NAN, 1.0), NAN), ((2.0, NAN), NAN), ((-2.0, 0.5), NAN),
    ((0.0, 3.0), 0.0), ((-0.0, 3.0), -0.0), ((-0.0, 2.0), 0.0), ((0.0, -1.0), INF), ((-0.0, -3.0), -INF),
    ((INF, 2.0), INF), ((INF, -2.0), 0.0), ((-INF, 3.0), -INF), ((-INF, -3.0), -0.0), ((-1.0, INF), 1.0),
    ((0.5, INF), 0.0), ((2.0, INF), INF), ((2.0, -INF), 0.0), ((2.0, 1024.0), INF), ((2.0, -1080.0), 0.0),
    ((-2.0, 3.0), -8.0), ((-2.0, -3.0), -0.125), ((-3.0, 2.0), 9.0),
]


def test_pow_special_values_follow_c99():
    for (x, y), want in POW_SPECIALS:
        assert _same(vmath.pow(x, y), want), (x, y, vmath.pow(x, y), want)


def _lane_loop():
    @njit(cache=False, error_model="numpy", _nrt=False)
    def lanes(x, y, out):
        for i in range(x.size):
            s, c = vmath.sincos(x[i])
            out[i] = (vmath.exp(x[i]) + vmath.log(y[i]) + vmath.log1p(y[i]) + vmath.tanh(x[i]) + s * c
                      + vmath.sin(y[i]) + vmath.cos(x[i]) + vmath.tan(x[i]) + vmath.expm1(x[i]) + vmath.pow(y[i], x[i]))
    return lanes


@pytest.mark.skipif(not JIT, reason="inspects compiled code")
def test_a_lane_loop_over_the_functions_vectorises_and_calls_no_libm():
    lanes = _lane_loop()
    x = np.linspace(-3.0, 3.0, 64)
    y = np.linspace(0.1, 5.0, 64)
    out = np.empty(64)
    lanes(x, y, out)
    ir_text = lanes.inspect_llvm(lanes.signatures[0])
    assert re.search(r"<(4|8) x double>", ir_text), "the loop over lanes was not vectorised"
    called = set(re.findall(r"call [^@]*@([\w.$]+)\(", ir_text))
    libm = {c for c in called if re.search(r"(^|\.)(sin|cos|tan|exp|expm1|log|log1p|tanh|pow)(\.|$|f64|v\d)", c)}
    assert not libm, f"scalar or vector libm calls left in the lane loop: {sorted(libm)}"
    want = [vmath.exp(a) + vmath.log(b) + vmath.log1p(b) + vmath.tanh(a) + vmath.sin(a) * vmath.cos(a)
            + vmath.sin(b) + vmath.cos(a) + vmath.tan(a) + vmath.expm1(a) + vmath.pow(b, a) for a, b in zip(x, y)]
    np.testing.assert_array_equal(out, want)  # the vector lanes compute what the scalar calls do


@pytest.mark.skipif(not JIT, reason="compares compiled with plain Python")
def test_plain_python_gives_the_same_bits_as_compiled():
    """NUMBA_DISABLE_JIT=1 (the debugging path) runs the same arithmetic through struct bit casts."""
    rng = np.random.default_rng(7)
    xs = [float(v) for v in np.concatenate([rng.uniform(-30, 30, 300), rng.uniform(-800, 800, 100),
                                            [0.0, -0.0, 1e-310, math.inf, -math.inf, math.nan]])]
    code = (
        "import json, math, sys; from heli2dof import vmath; xs = json.loads(sys.stdin.read());"
        "names = ['exp', 'expm1', 'tanh', 'log', 'log1p', 'sin', 'cos', 'tan'];"
        "out = {n: [repr(getattr(vmath, n)(x)) for x in xs] for n in names};"
        "out['pow'] = [repr(vmath.pow(abs(x) * 0.1, x * 0.05)) for x in xs];"
        "print(json.dumps(out))"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=os.path.join(ROOT, "src"))
    run = subprocess.run([sys.executable, "-c", code], input=json.dumps(xs), env=env, cwd=ROOT,
                         capture_output=True, text=True, check=True)
    pure = json.loads(run.stdout)
    for name, values in pure.items():
        f = getattr(vmath, name)
        got = [repr(f(abs(x) * 0.1, x * 0.05)) if name == "pow" else repr(f(x)) for x in xs]
        assert got == values, name


@given(_doubles(20.0, 1e300))
def test_tanhs_shortcut_beyond_20_returns_what_its_formula_gives(a):
    u = vmath.expm1(2.0 * min(a, 40.0))
    assert u / (u + 2.0) == 1.0 == vmath.tanh(a) == -vmath.tanh(-a)
