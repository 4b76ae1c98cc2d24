"""Time-shift function (16) and bounds: values, properties and derivatives."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from heli2dof.model.time_shift import sinusoidal_bound, time_shift

M = 2.0
times = st.floats(0.0, 60.0, allow_nan=False)
mus = st.floats(0.05, 3.0)
windows = st.tuples(st.floats(0.5, 20.0), st.floats(0.0, 20.0)).map(lambda p: (p[0], p[0] + p[1]))


def omega(t, tx, ty, mu1, mu2):
    return time_shift(t, tx, ty, mu1, mu2, M)[0]


def test_reading_of_first_branch_closed_form():
    # NOTES 1.1: exp(-tan(pi (Tx - t) / (2 Tx))^(2m) / (2 mu^(2m)))
    tx, ty, mu = 10.0, 30.0, 0.7
    for t in (0.5, 3.0, 7.0, 9.9):
        expected = math.exp(-math.tan(math.pi * (tx - t) / (2 * tx)) ** 4 / (2 * mu ** 4))
        assert omega(t, tx, ty, mu, mu) == pytest.approx(expected, rel=1e-14)
    t = 33.0
    assert omega(t, tx, ty, mu, mu) == pytest.approx(math.exp(-(t - ty) ** 4 / (2 * mu ** 4)), rel=1e-14)


def test_endpoints():
    assert time_shift(0.0, 10.0, 30.0, 0.7, 0.7, M) == (0.0, 0.0)
    assert omega(10.0 - 1e-9, 10.0, 30.0, 0.7, 0.7) == pytest.approx(1.0, abs=1e-12)
    assert time_shift(10.0, 10.0, 30.0, 0.7, 0.7, M) == (1.0, 0.0)
    assert time_shift(30.0, 10.0, 30.0, 0.7, 0.7, M) == (1.0, 0.0)
    # T_x = T_y = 0: only the third branch; omega(0) = 1 and gone within about 2 mu.
    assert time_shift(0.0, 0.0, 0.0, 0.03, 0.03, M) == (1.0, 0.0)
    assert omega(0.06, 0.0, 0.0, 0.03, 0.03) < 1e-3
    # T_x = 0 < T_y: constrained from the start.
    assert time_shift(0.0, 0.0, 30.0, 0.7, 0.7, M) == (1.0, 0.0)


@given(windows, mus, mus, times, times)
def test_monotone_on_each_branch(win, mu1, mu2, a, b):
    tx, ty = win
    t1, t2 = sorted((a, b))
    w1, w2 = omega(t1, tx, ty, mu1, mu2), omega(t2, tx, ty, mu1, mu2)
    if t2 < tx:
        assert w1 <= w2
    elif t1 >= ty:
        assert w1 >= w2
    assert 0.0 <= w1 <= 1.0 and 0.0 <= w2 <= 1.0


@given(windows, mus, mus, st.floats(0.0, 1.0, exclude_max=True))
def test_one_on_the_constrained_window(win, mu1, mu2, frac):
    tx, ty = win
    t = tx + frac * (ty - tx)
    assume(t < ty)
    assert time_shift(t, tx, ty, mu1, mu2, M) == (1.0, 0.0)


@given(windows, mus, mus, times)
def test_derivative_matches_finite_difference(win, mu1, mu2, t):
    tx, ty = win
    h = 1e-6
    assume(t > 2 * h and abs(t - tx) > 2 * h and abs(t - ty) > 2 * h)
    fd = (omega(t + h, tx, ty, mu1, mu2) - omega(t - h, tx, ty, mu1, mu2)) / (2 * h)
    d = time_shift(t, tx, ty, mu1, mu2, M)[1]
    assert d == pytest.approx(fd, rel=1e-4, abs=1e-6 * max(1.0, 1.0 / mu1, 1.0 / mu2) ** 4)


@given(windows, mus, mus)
def test_derivative_continuous_at_switching_times(win, mu1, mu2):
    tx, ty = win
    for ts in (tx, ty):
        left = time_shift(ts - 1e-7, tx, ty, mu1, mu2, M)[1]
        right = time_shift(ts + 1e-7, tx, ty, mu1, mu2, M)[1]
        assert abs(left) < 1e-6 and abs(right) < 1e-6  # both sides tend to 0


def _transition_width(mu, branch):
    t = np.linspace(0, 10, 200001) if branch == 1 else np.linspace(30, 40, 200001)
    w = np.array([omega(float(ti), 10.0, 30.0, mu, mu) for ti in t])
    mid = (w > 0.01) & (w < 0.99)
    return t[mid].max() - t[mid].min()


def test_smaller_mu_gives_swifter_transition():
    # Remark 1: smaller mu_1, mu_2 make omega switch between ~0 and 1 in less time.
    for branch in (1, 2):
        assert _transition_width(0.3, branch) < _transition_width(0.7, branch) < _transition_width(1.5, branch)


def test_no_nan_near_start():
    for t in np.linspace(0, 1e-3, 50):
        w, d = time_shift(float(t), 10.0, 30.0, 0.05, 0.05, M)
        assert math.isfinite(w) and math.isfinite(d)


@given(st.floats(0, 100), st.floats(0.01, 1), st.floats(-0.009, 0.009), st.floats(0.1, 3))
def test_sinusoidal_bound_derivative(t, a, b, f):
    h = 1e-6
    q, dq = sinusoidal_bound(t, a, b, f)
    fd = (sinusoidal_bound(t + h, a, b, f)[0] - sinusoidal_bound(t - h, a, b, f)[0]) / (2 * h)
    assert q == pytest.approx(a + b * math.sin(f * t))
    assert dq == pytest.approx(fd, abs=1e-7)


@given(st.floats(0, 100), st.floats(-0.009, 0.009), st.floats(-0.009, 0.009), st.floats(0.1, 3))
def test_constraint_bounds_equal_single_bounds(t, b1, b2, f):
    from heli2dof.scenario.config import Constraint
    from heli2dof.model.time_shift import constraint_bounds

    c = Constraint(Qf_a=(0.08, 0.07), Qf_b=(b1, b2), Qg_a=(0.09, 0.1), Qg_b=(b2, b1), frequency=f)
    got = constraint_bounds(t, c.vector())
    want = (*sinusoidal_bound(t, 0.08, b1, f), *sinusoidal_bound(t, 0.07, b2, f),
            *sinusoidal_bound(t, 0.09, b2, f), *sinusoidal_bound(t, 0.1, b1, f))
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-17)


@given(st.floats(0.0, 40.0), st.sampled_from([1.0, 1.5, 2.0, 3.0]))
def test_general_order_matches_formula(t, m):
    tx, ty, mu = 10.0, 30.0, 0.7
    w = time_shift(t, tx, ty, mu, mu, m)[0]
    if t < tx:
        expected = math.exp(-math.tan(math.pi * (tx - t) / (2 * tx)) ** (2 * m) / (2 * mu ** (2 * m))) if t > 0 else 0.0
    elif t < ty:
        expected = 1.0
    else:
        expected = math.exp(-(t - ty) ** (2 * m) / (2 * mu ** (2 * m)))
    assert w == pytest.approx(expected, rel=1e-12, abs=1e-300)


def _branchy_time_shift(t, t_x, t_y, mu_1, mu_2, m):
    """(16) as three branches, each computed only where it applies: the form time_shift had
    before it was written with selects for the lane loops (the same operations per branch)."""
    from heli2dof import vmath
    from heli2dof.model.time_shift import _powers

    n = 2.0 * m
    if t < t_x:
        tn = vmath.tan(math.pi * (t_x - t) / (2.0 * t_x))
        if tn > 1e15:
            return 0.0, 0.0
        rn, rn1 = _powers(tn / mu_1, n)
        w = vmath.exp(-0.5 * rn)
        if w == 0.0:
            return 0.0, 0.0
        dtan = -(1.0 + tn * tn) * math.pi / (2.0 * t_x)
        return w, -w * 0.5 * n * rn1 / mu_1 * dtan
    if t < t_y:
        return 1.0, 0.0
    rn, rn1 = _powers((t - t_y) / mu_2, n)
    w = vmath.exp(-0.5 * rn)
    if w == 0.0:
        return 0.0, 0.0
    return w, -w * 0.5 * n * rn1 / mu_2


@given(st.tuples(st.floats(0.0, 20.0), st.floats(0.0, 20.0)).map(lambda p: (p[0], p[0] + p[1])), mus, mus,
       st.floats(0.0, 60.0), st.sampled_from([2.0, 1.0, 1.5, 3.0]))
def test_the_select_form_equals_the_three_branches_bit_for_bit(win, mu1, mu2, t, m):
    tx, ty = win
    got = time_shift(t, tx, ty, mu1, mu2, m)
    want = _branchy_time_shift(t, tx, ty, mu1, mu2, m)
    assert [x.hex() for x in got] == [x.hex() for x in want]


@pytest.mark.parametrize("t", [0.0, 1e-12, 2.5, 9.999999, 10.0, 29.9, 30.0, 30.1, 32.0, 45.0])
def test_the_select_form_equals_the_three_branches_at_the_switching_times(t):
    for m in (2.0, 1.5):
        got = time_shift(t, 10.0, 30.0, 0.7, 0.7, m)
        assert [x.hex() for x in got] == [x.hex() for x in _branchy_time_shift(t, 10.0, 30.0, 0.7, 0.7, m)]
