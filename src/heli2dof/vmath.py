"""Transcendental functions of float64 scalars in plain arithmetic, so that a loop over runs vectorises.

Why this module exists: the batched loop (issue 23) keeps N runs in the vector lanes of one core,
and LLVM vectorises a loop over the lanes only if every operation in it has a vector form. This
numba build (0.68.1, llvmlite 0.50, LLVM 22) has no Intel SVML, and LLVM's mapping of
``llvm.sin.v8f64`` and friends to glibc's libmvec could not be switched on: a lane loop calling
``math.sin`` or ``math.exp`` is vectorised into ``llvm.sin.v8f64`` and then scalarised back into
eight libm calls (measured; no speed-up). The functions here use only multiply, add, divide,
compare, select and bit casts between float64 and int64, which all have vector forms, and no
branch on a value (conditional expressions, which LLVM turns into selects), so each lane runs the
same instructions. The one-run loop calls the same functions, so both paths compute the same
arithmetic and can agree bit for bit.

Method (each function's docstring states its measured accuracy against CPython's ``math``, i.e.
glibc, whose own error is below 1 ulp: a difference of one ulp is the two roundings of
the exact result; an ulp is the spacing ``math.ulp`` of the doubles at ``math``'s value):

* ``exp``, ``expm1``: Cody-Waite reduction ``x = k ln2 + r`` with ``|r| <= ln2/2`` (fdlibm's
  two-part ln2), ``expm1(r)`` by its Taylor polynomial to degree 13 (truncation below 2^-56
  relative) in Estrin's scheme, and ``2^k`` built in the exponent bits, as two factors so that
  the results between 709.09 and the overflow threshold 709.78 and the subnormal results are
  exact scalings.
* ``log``, ``log1p``: ``x = 2^k (1 + f)`` from the bits, ``sqrt(2)/2 <= 1 + f < sqrt(2)``,
  and fdlibm's ``e_log.c`` kernel (the Remez polynomial ``Lg1..Lg7`` in ``s = f / (2 + f)``);
  ``log1p`` adds fdlibm's correction ``c / u`` for the rounding of ``u = 1 + x``.
* ``sin``, ``cos``, ``sincos``, ``tan``: ``x = k pi/2 + r`` with ``|r| <= pi/4`` by fdlibm's
  medium-size reduction (``__ieee754_rem_pio2``: pi/2 in three 33-bit parts and a 53-bit tail,
  the rounding of each step kept as a tail ``y``), always run to its third level (a branch-free
  path), then fdlibm's ``__kernel_sin``/``__kernel_cos`` (``S1..S6``, ``C1..C6``, with the
  tail); ``tan = sin / cos`` of the reduced argument. Full accuracy for ``|x| < 2^20 pi/2``
  (``k*pio2_1`` exact); see :func:`sin` for what happens beyond.
* ``tanh``: ``u / (u + 2)`` with ``u = expm1(2|x|)``, sign restored (+-1 for ``|x| > 20``).
* ``pow``: ``exp(y log|x|)`` with ``log|x|`` carried as a pair ``hi + lo`` and the product
  ``y * hi`` made exact (Veltkamp/Dekker), so the error does not grow with ``|y log x|``;
  negative ``x`` with integer ``y`` gives the sign of the parity of ``y``.

Coefficients: fdlibm 5.3 (Sun Microsystems, 1993), files ``e_log.c``, ``e_rem_pio2.c``,
``k_sin.c``, ``k_cos.c``; the exp polynomial is Taylor's (1/n!).
"""

from __future__ import annotations

import math
import struct

from llvmlite import ir
from numba import types
from numba.extending import intrinsic, overload

from ._jit import inlined_kernel

# --------------------------------------------------------------------------------------------
# float64 <-> int64 bit casts: an LLVM bitcast when compiled, struct when run as Python
# (NUMBA_DISABLE_JIT=1); the compiled kernels see the overloads, Python the functions.


def float_bits(x):
    """The IEEE-754 bits of a float64 as a (signed) int64."""
    return struct.unpack("<q", struct.pack("<d", x))[0]


def bits_float(i):
    """The float64 whose IEEE-754 bits are the int64 ``i`` (only its low 64 bits count)."""
    return struct.unpack("<d", struct.pack("<Q", i & 0xFFFFFFFFFFFFFFFF))[0]


@intrinsic
def _bitcast_to_int64(typingctx, x):
    if not isinstance(x, types.Float) or x.bitwidth != 64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _bitcast_to_float64(typingctx, i):
    if not isinstance(i, types.Integer) or i.bitwidth != 64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(i), codegen


@overload(float_bits, inline="always")
def _float_bits_compiled(x):
    def impl(x):
        return _bitcast_to_int64(x)
    return impl


@overload(bits_float, inline="always")
def _bits_float_compiled(i):
    def impl(i):
        return _bitcast_to_float64(i)
    return impl


# --------------------------------------------------------------------------------------------
# constants

#: 1.5 * 2^52: ``(v + SHIFT) - SHIFT`` rounds ``|v| < 2^51`` to the nearest integer (ties to
#: even), and the low bits of ``v + SHIFT`` hold that integer (two's complement).
_SHIFT = 6755399441055744.0
_SHIFT_BITS = 0x4338000000000000
_TWO52 = 4503599627370496.0
_TWO54 = 18014398509481984.0
_MIN_NORMAL = 2.2250738585072014e-308
_INF = math.inf
_NAN = math.nan

_INV_LN2 = 1.44269504088896338700e00
_LN2_HI = 6.93147180369123816490e-01  # fdlibm: ln2 in 32 bits, so k * _LN2_HI is exact for |k| < 2^21
_LN2_LO = 1.90821492927058770002e-10
#: Beyond these, exp overflows (709.78) or underflows to 0 (-745.13): clamping there keeps 2^k finite.
_EXP_CLAMP_HI = 710.0
_EXP_CLAMP_LO = -746.0
#: expm1(x) for x < -40 is -1 to double precision.
_EXPM1_CLAMP_LO = -40.0
#: Above this, u = expm1(2|x|) > 2^57 and u / (u + 2) is exactly 1 (tanh rounds to 1 from 19.06 on).
_TANH_ONE = 20.0

# 1/n! for the Taylor polynomial of expm1 on |r| <= ln2/2 (degree 13: the first omitted term,
# r^14/14!, is below 4.1e-18 relative there)
_E = [1.0 / math.factorial(n) for n in range(14)]
_E2, _E3, _E4, _E5, _E6, _E7, _E8, _E9, _E10, _E11, _E12, _E13 = _E[2:]

# fdlibm e_log.c
_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
#: bits of 1.0 minus bits of sqrt(2)/2: added to the bits of x, it moves the exponent's boundary
#: to sqrt(2)/2 (musl's log.c), so that the mantissa lands in [sqrt(2)/2, sqrt(2)).
_SQRT_HALF_BITS = 0x3FE6A09E667F3BCD
_LOG_OFFSET = 0x3FF0000000000000 - _SQRT_HALF_BITS
_MANTISSA_MASK = 0x000FFFFFFFFFFFFF

# fdlibm e_rem_pio2.c: pi/2 = pio2_1 + pio2_2 + pio2_3 + pio2_3t, the first three 33 bits each
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
_PIO2_3 = 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32
#: |x| up to which sin, cos and tan are computed (beyond, k * pi/2 cannot be told apart from x
#: within a unit of k, and the functions return NaN)
TRIG_LIMIT = 2.0 ** 50
#: |x| up to which the reduction is exact (k * pio2_1 exact: k below 2^20)
TRIG_FULL_ACCURACY = 2.0 ** 20 * (math.pi / 2)

# fdlibm k_sin.c, k_cos.c
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11

#: Veltkamp's splitter 2^27 + 1: a float64 into two halves of 26 bits whose products are exact.
_SPLITTER = 134217729.0


# --------------------------------------------------------------------------------------------
# exp family


@inlined_kernel
def _round_to_integer(v):
    """``v`` rounded to the nearest integer (ties to even), for ``|v| < 2^51``."""
    return (v + _SHIFT) - _SHIFT


@inlined_kernel
def _pow2(k):
    """``2^k`` for an integer-valued float ``-1022 <= k <= 1023``, built in the exponent bits."""
    return bits_float((float_bits(k + _SHIFT) - _SHIFT_BITS + 1023) << 52)


@inlined_kernel
def _exp_reduce(x):
    """``(k, r)`` with ``x = k ln2 + r``, ``k`` integer-valued, ``|r| <= ln2/2``, for ``|x| <= 746``."""
    k = _round_to_integer(x * _INV_LN2)
    return k, (x - k * _LN2_HI) - k * _LN2_LO


@inlined_kernel
def _expm1_tail(r):
    """``(expm1(r) - r) / r^2`` for ``|r| <= ln2/2``: the Taylor polynomial's coefficients 1/2! ..
    1/13!, evaluated by Estrin's scheme (pairs, then powers r^2, r^4, r^8), which shortens the
    chain of dependent operations from 12 to 5 (measured on the loaded machine: a scalar loop of
    exp from 11 to 7 ns a call; Horner's order of the same polynomial is no more accurate)."""
    r2 = r * r
    r4 = r2 * r2
    ab = (_E2 + _E3 * r) + (_E4 + _E5 * r) * r2
    cd = (_E6 + _E7 * r) + (_E8 + _E9 * r) * r2
    ef = (_E10 + _E11 * r) + (_E12 + _E13 * r) * r2
    return (ab + cd * r4) + ef * (r4 * r4)


@inlined_kernel
def _exp_scale(q, k):
    """``(1 + q) 2^k`` for ``-1076 <= k <= 1024``: two factors ``2^(k/2)``, so that neither
    overflows and the only rounding is of the final (possibly subnormal) product."""
    k1 = _round_to_integer(0.5 * k)
    return (1.0 + q) * _pow2(k1) * _pow2(k - k1)


@inlined_kernel
def exp(x):
    """``e^x``, branch-free (vectorises across lanes).

    At most 1 ulp from ``math.exp`` (glibc) over ``[-745, 709.78]``: tested with hypothesis
    (tests/test_vmath.py); the largest difference in 4e6 random arguments was 1 ulp. Overflow
    (``x > 709.78``) gives inf, underflow subnormals then 0, ``exp(-inf) = 0``,
    ``exp(inf) = inf``, NaN gives NaN.
    """
    xc = _EXP_CLAMP_HI if x > _EXP_CLAMP_HI else x  # NaN compares false and passes through
    xc = _EXP_CLAMP_LO if xc < _EXP_CLAMP_LO else xc
    k, r = _exp_reduce(xc)
    return _exp_scale(r + (r * r) * _expm1_tail(r), k)


@inlined_kernel
def expm1(x):
    """``e^x - 1`` without the cancellation near 0, branch-free.

    ``2^k expm1(r) + (2^k - 1)`` for ``k <= 56``, with the roundings of ``r`` and of
    ``expm1(r)`` carried as a correction (without it the error reached 2 ulp for ``k = +-1``),
    ``e^x`` beyond. At most 1 ulp from ``math.expm1`` (tested; 1 ulp the largest in 6e6 random
    arguments); -1 below -37.4, inf above
    709.78, ``expm1(+-0) = +-0``, NaN gives NaN.
    """
    xc = _EXP_CLAMP_HI if x > _EXP_CLAMP_HI else x
    xc = _EXPM1_CLAMP_LO if xc < _EXPM1_CLAMP_LO else xc
    k = _round_to_integer(xc * _INV_LN2)
    r_hi = xc - k * _LN2_HI  # exact
    r_lo = k * _LN2_LO
    r = r_hi - r_lo
    dr = (r_hi - r) - r_lo  # the rounding of r (Fast2Sum: |r_hi| >= |r_lo|)
    t = (r * r) * _expm1_tail(r)
    q = r + t
    dq = (r - q) + t  # the rounding of q (|r| >= |t|)
    s = _pow2(60.0 if k > 60.0 else k)
    small = ((s - 1.0) + s * q) + s * (dr + dq + dr * q)  # expm1(r + dr) = q + dq + dr (1 + q)
    out = _exp_scale(q, k) if k > 56.0 else small
    return x if x == 0.0 else out  # keeps the sign of a zero


@inlined_kernel
def tanh(x):
    """Hyperbolic tangent: ``u / (u + 2)`` with ``u = expm1(2|x|)``, sign of ``x``.

    For ``|x| > 20`` it returns +-1 at once: the formula gives exactly that there, so the branch
    changes no bit, and the one-run loop, whose reference asks for tanh mostly far from its
    transitions, skips expm1 (a lane loop is still vectorised: LLVM turns the branch into a
    select). At most 4 ulp from ``math.tanh`` over the doubles (tested; 4 ulp reached near
    ``|x| = 0.2``, from the roundings of ``u``, ``u + 2`` and the quotient; 3 ulp for ``|x| < 1e-3``);
    ``tanh(+-inf) = +-1``, ``tanh(+-0) = +-0``, NaN gives NaN.
    """
    a = abs(x)
    if a > _TANH_ONE:  # exactly what the formula gives (u + 2 rounds to u)
        return math.copysign(1.0, x)
    u = expm1(2.0 * a)
    return math.copysign(u / (u + 2.0), x)


# --------------------------------------------------------------------------------------------
# log family


@inlined_kernel
def _log_terms(x):
    """For a positive finite ``x`` (subnormal too): ``(k, f, hfsq, s (hfsq + R))`` of fdlibm's
    e_log.c, ``x = 2^k (1 + f)``, ``log(1 + f) = f - hfsq + s (hfsq + R)``."""
    subnormal = x < _MIN_NORMAL
    xs = x * _TWO54 if subnormal else x
    ix = float_bits(xs) + _LOG_OFFSET
    k_bits = (ix >> 52) - 1023
    k = bits_float(k_bits + _SHIFT_BITS) - _SHIFT  # the int64 as a float, through the mantissa
    k = k - 54.0 if subnormal else k
    m = bits_float((ix & _MANTISSA_MASK) + _SQRT_HALF_BITS)
    f = m - 1.0
    hfsq = 0.5 * f * f
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    return k, f, hfsq, s * (hfsq + t2 + t1)


@inlined_kernel
def _log_specials(x, value):
    """``value`` where ``x`` is positive and finite; ``log``'s result elsewhere."""
    out = -_INF if x == 0.0 else value
    out = _NAN if x < 0.0 else out
    return x if not (x < _INF) else out  # +inf -> inf, NaN -> NaN


@inlined_kernel
def log(x):
    """Natural logarithm, branch-free (fdlibm's e_log.c kernel).

    At most 1 ulp from ``math.log`` over the positive doubles, subnormals included (tested; the
    largest difference in 4e6 random arguments was 1 ulp). ``log(+-0) = -inf``,
    ``log(x < 0) = NaN``, ``log(inf) = inf``, NaN gives NaN.
    """
    k, f, hfsq, sr = _log_terms(x)
    value = k * _LN2_HI - ((hfsq - (sr + k * _LN2_LO)) - f)
    return _log_specials(x, value)


@inlined_kernel
def log1p(x):
    """``log(1 + x)`` without the loss near 0, branch-free (fdlibm's log1p correction).

    ``u = 1 + x`` is rounded; its exact error ``c`` (Fast2Sum) enters as ``c / u``. At most 1 ulp
    from ``math.log1p`` over ``x > -1`` (tested; 1 ulp the largest in 6e6 random arguments).
    ``log1p(-1) = -inf``, below -1 NaN, ``log1p(inf) = inf``, ``log1p(+-0) = +-0``, NaN gives NaN.
    """
    u = 1.0 + x
    c = (x - (u - 1.0)) if x < 1.0 else (1.0 - (u - x))
    c = c / u if u != 0.0 else 0.0  # u = 0 (x = -1) is a special value; Python would raise
    k, f, hfsq, sr = _log_terms(u)
    value = k * _LN2_HI - ((hfsq - (sr + (k * _LN2_LO + c))) - f)
    out = _log_specials(u, value)
    return x if x == 0.0 else out


# --------------------------------------------------------------------------------------------
# trigonometric family


@inlined_kernel
def _reduce_half_pi(x):
    """``(n mod 4, y0, y1)`` with ``x = n pi/2 + y0 + y1``, ``|y0| <= ~pi/4``: fdlibm's medium
    reduction run to its third level for every x (each level's rounding kept in ``w``)."""
    n = _round_to_integer(x * _TWO_OVER_PI)
    r = x - n * _PIO2_1  # exact for |n| < 2^20
    t = r
    w = n * _PIO2_2
    r = t - w
    w = n * _PIO2_2T - ((t - r) - w)
    t = r
    w = n * _PIO2_3
    r = t - w
    w = n * _PIO2_3T - ((t - r) - w)
    y0 = r - w
    y1 = (r - y0) - w
    return float_bits(n + _SHIFT) & 3, y0, y1


@inlined_kernel
def _kernel_sin(x, y):
    """fdlibm __kernel_sin(x, y, 1) on ``|x| <= ~pi/4``."""
    z = x * x
    w = z * z
    r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    v = z * x
    return x - ((z * (0.5 * y - v * r) - y) - v * _S1)


@inlined_kernel
def _kernel_cos(x, y):
    """fdlibm __kernel_cos(x, y) on ``|x| <= ~pi/4`` (musl's form)."""
    z = x * x
    w = z * z
    r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


@inlined_kernel
def _reduced_sincos(x):
    """``(quadrant, sin(r), cos(r))`` of the reduced argument, NaN for ``|x| > TRIG_LIMIT``."""
    xc = _NAN if abs(x) > TRIG_LIMIT else x
    q, y0, y1 = _reduce_half_pi(xc)
    return q, _kernel_sin(y0, y1), _kernel_cos(y0, y1)


@inlined_kernel
def sincos(x):
    """``(sin x, cos x)`` sharing one reduction, branch-free: the values of :func:`sin` and
    :func:`cos` (tested)."""
    q, s, c = _reduced_sincos(x)
    odd = (q & 1) == 1
    sv = c if odd else s
    cv = s if odd else c
    sv = -sv if (q & 2) == 2 else sv
    cv = -cv if ((q + 1) & 2) == 2 else cv  # quadrants 1 and 2
    return (x if x == 0.0 else sv), cv


@inlined_kernel
def sin(x):
    """Sine, branch-free (fdlibm's reduction and kernel).

    At most 1 ulp from ``math.sin`` for ``|x| < 2^20 pi/2`` (1.6e6), including the doubles
    nearest to multiples of pi/2 (tested; 1 ulp the largest in 6e6 random arguments). Beyond,
    ``k pi/2`` is no longer exact and the absolute error grows with ``|x|``: at most 4 times the
    spacing of the doubles near x (``4 math.ulp(x)``, tested up to 2^50), the size of the
    argument's own rounding; for ``|x| > 2^50`` the result is NaN (the reduction cannot place x
    within one period), as it is for inf and NaN. ``sin(+-0) = +-0``.
    """
    return sincos(x)[0]


@inlined_kernel
def cos(x):
    """Cosine, branch-free; accuracy and range as :func:`sin` (at most 1 ulp from ``math.cos``)."""
    return sincos(x)[1]


@inlined_kernel
def tan(x):
    """Tangent, branch-free: ``sin r / cos r`` of the reduced argument (``-cos r / sin r`` in the
    odd quadrants). At most 3 ulp from ``math.tan`` for ``|x| < 2^20 pi/2`` (tested; 3 ulp
    reached: two kernels' and the division's roundings); range as :func:`sin`.
    ``tan(+-0) = +-0``.
    """
    q, s, c = _reduced_sincos(x)
    odd = (q & 1) == 1
    t = (-c / s) if odd else (s / c)
    return x if x == 0.0 else t


# --------------------------------------------------------------------------------------------
# pow


@inlined_kernel
def _is_integer(v):
    """Whether ``v >= 0`` is an integer (every double from 2^52 up is)."""
    return (v >= _TWO52) | (((v + _TWO52) - _TWO52) == v)


@inlined_kernel
def _two_product(a, b):
    """``(p, e)`` with ``p = fl(a b)`` and ``a b = p + e`` exactly (Dekker, Veltkamp's split)."""
    p = a * b
    c = _SPLITTER * a
    ah = c - (c - a)
    al = a - ah
    c = _SPLITTER * b
    bh = c - (c - b)
    bl = b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@inlined_kernel
def pow(x, y):
    """``x^y`` (C99 special values), branch-free.

    ``exp(y log|x|)`` with ``log|x| = hi + lo`` (``hi = k ln2_hi + f``-part, Fast2Sum) and
    ``y * hi`` exact (Dekker), so the error grows only as about ``|y| 2^-56`` relative (the
    rounding left in the small terms of ``log``), not with ``|y log x|``. Against ``math.pow``
    over results in the normal range (tested; largest in 2e6 random pairs in brackets): at most
    2 ulp (1) for ``0 < x <= 1e6``, ``|y| <= 8``; at most 6 ulp (5) for ``1e-5 <= x <= 1e5``,
    ``|y| <= 64``; at most 2 ulp (1) for negative ``x`` with integer ``|y| <= 12``. Negative ``x``
    with non-integer ``y`` gives NaN; ``pow(x, 0) = pow(1, y) = 1``, zeros and infinities as C99.
    """
    ax = abs(x)
    ay = abs(y)
    k, f, _, sr = _log_terms(ax)
    # log|x| = k ln2_hi + f - f^2/2 + (sr + k ln2_lo) as hi + lo, every rounding of the large
    # terms kept: f^2 exactly (Dekker), each sum by Fast2Sum (the first term is the larger)
    ff, ff_lo = _two_product(f, f)
    hfsq = 0.5 * ff
    b1 = f - hfsq
    b1_lo = (f - b1) - hfsq
    rest = ((sr + k * _LN2_LO) - 0.5 * ff_lo) + b1_lo
    b = b1 + rest
    b_lo = (b1 - b) + rest
    a = k * _LN2_HI  # exact
    hi = a + b
    lo = ((a - hi) + b) + b_lo  # |a| >= |b| or a = 0
    l_hi = _log_specials(ax, hi)
    p, e = _two_product(y, hi)
    e = e + y * lo
    small = abs(p) < 1000.0  # beyond, e^p overflows or underflows anyway (and the split may overflow)
    p = p if small else y * l_hi
    p = _EXP_CLAMP_LO if p < _EXP_CLAMP_LO else p
    p = _EXP_CLAMP_HI if p > _EXP_CLAMP_HI else p
    kk, r = _exp_reduce(p)
    r = r + e if small else r
    value = _exp_scale(r + (r * r) * _expm1_tail(r), kk)
    # zeros and infinities of x: y log|x| is then +-inf (or NaN for y = 0, handled below)
    value = (0.0 if y * l_hi < 0.0 else _INF) if not (ax > 0.0 and ax < _INF) else value
    integer = _is_integer(ay)
    # & and | on booleans rather than and/or: no short-circuit branches in the lanes
    odd = integer & (not _is_integer(0.5 * ay))
    negative = math.copysign(1.0, x) < 0.0  # -0 too
    value = -value if (negative & odd) else value
    value = _NAN if ((x < 0.0) & (not integer)) else value
    value = _NAN if ((x != x) | (y != y)) else value
    value = 1.0 if ((ax == 1.0) & (ay == _INF)) else value
    return 1.0 if ((y == 0.0) | (x == 1.0)) else value
