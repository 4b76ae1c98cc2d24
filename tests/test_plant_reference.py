"""Plant (1)-(8), disturbance and reference: formulas and analytic derivatives."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from heli2dof.model.plant import PAPER, DEFAULT_UNCERTAINTY, disturbance, perturbed, plant_terms, saturation, solve2
from heli2dof.model.reference import reference

angles = st.floats(-1.5, 1.5)
rates = st.floats(-5, 5)


@given(angles, angles, rates, rates, st.floats(-24, 24), st.floats(-24, 24))
def test_terms_reproduce_lagrange_equations(th, ps, thd, psd, v1, v2):
    """B + N V solves (1)-(2) for the accelerations."""
    p = PAPER
    b1, b2, n11, n12, n21, n22 = plant_terms(p.vector(), th, ps, thd, psd)
    thdd = b1 + n11 * v1 + n12 * v2
    psdd = b2 + n21 * v1 + n22 * v2
    ml2 = p.m_v * p.l_a ** 2
    lhs1 = (p.T_pp + ml2) * thdd
    rhs1 = (p.L_ff * v1 + p.L_fd * v2 - p.m_v * p.g_v * p.l_a * math.cos(th) - p.D_pp * thd
            - ml2 * psd ** 2 * math.cos(th) * math.sin(th))
    lhs2 = (p.T_yy + ml2 * math.cos(th) ** 2) * psdd
    rhs2 = p.L_df * v1 + p.L_dd * v2 - p.D_yy * psd + 2 * ml2 * thd * psd * math.cos(th) * math.sin(th)
    assert lhs1 == pytest.approx(rhs1, abs=1e-12)
    assert lhs2 == pytest.approx(rhs2, abs=1e-12)


@given(st.floats(-1e6, 1e6), st.floats(-100, 0), st.floats(0, 100))
def test_saturation_within_bounds_and_identity_inside(u, lo, hi):
    s = saturation(u, lo, hi)
    assert lo <= s <= hi
    if lo <= u <= hi:
        assert s == u
    assert saturation(u, -math.inf, math.inf) == u


@given(st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10),
       st.floats(-10, 10), st.floats(-10, 10))
def test_solve2(a, b, c, d, r1, r2):
    if abs(a * d - b * c) < 1e-3:
        return
    v1, v2 = solve2(a, b, c, d, r1, r2)
    assert a * v1 + b * v2 == pytest.approx(r1, abs=1e-6)
    assert c * v1 + d * v2 == pytest.approx(r2, abs=1e-6)


def test_nominal_input_matrix_invertible_everywhere():
    # Assumption 2 holds for the paper's constants: det N = (L_ff L_dd - L_fd L_df) / (J_p J_y) > 0.
    for th in np.linspace(-math.pi / 2, math.pi / 2, 101):
        _, _, a, b, c, d = plant_terms(PAPER.vector(), th, 0.0, 0.0, 0.0)
        assert a * d - b * c > 0.01


def test_disturbance_formula():
    t = 1.7
    d1, d2 = disturbance(t, 1.0, 0.0)
    assert d1 == pytest.approx(-0.2 * math.sin(0.6 * t + 0.4))
    assert d2 == pytest.approx(-0.2 * math.sin(0.6 * t + 0.2) + 0.1 * math.cos(0.4 * t))
    assert disturbance(t, 0.0, 0.3) == (0.0, 0.0)
    # the phase enters every sinusoid's argument; a full turn is no change
    ph = 0.9
    d1, d2 = disturbance(t, 2.0, ph)
    assert d1 == pytest.approx(-0.4 * math.sin(0.6 * t + 0.4 + ph))
    assert d2 == pytest.approx(2.0 * (-0.2 * math.sin(0.6 * t + 0.2 + ph) + 0.1 * math.cos(0.4 * t + ph)))
    assert disturbance(t, 1.0, 2 * math.pi) == pytest.approx(disturbance(t, 1.0, 0.0), abs=1e-12)


def test_disturbance_phase_reaches_the_simulated_plant():
    from heli2dof import override, scenario
    from heli2dof.sim.simulate import evaluate, initial_state

    sc = scenario.load("case1_fair")
    shifted = override(sc, {"disturbance.phase": 1.0})
    y = initial_state(sc)
    (_, _, row0), (_, _, row1) = evaluate(sc, 2.0, y), evaluate(shifted, 2.0, y)
    names = list(__import__("heli2dof").sim.loop.LOOP_SIGNALS)
    i1, i2 = names.index("d1"), names.index("d2")
    assert (row0[i1], row0[i2]) == pytest.approx(disturbance(2.0, 1.0, 0.0))
    assert (row1[i1], row1[i2]) == pytest.approx(disturbance(2.0, 1.0, 1.0))


def test_perturbed_default_uncertainty():
    true = perturbed(PAPER, DEFAULT_UNCERTAINTY)
    assert true.T_pp == pytest.approx(PAPER.T_pp * 1.1)
    assert true.L_df == pytest.approx(PAPER.L_df * 0.9)
    assert true.m_v == PAPER.m_v
    with pytest.raises(ValueError, match="unknown plant parameter"):
        perturbed(PAPER, {"mass": 0.1})


REF = np.array([10.0, 30.0, 5.0, 0.5, 0.3])


def test_reference_formula():
    t = 12.3
    s = 0.5 * (math.tanh(5 * (t - 10)) + math.tanh(5 * (t - 30)))
    th, ps = reference(t, REF)[:2]
    assert th == pytest.approx(s * math.sin(t) + 0.3 * math.cos(t))
    assert ps == pytest.approx(s * math.cos(t) + 0.3 * math.sin(t))


@given(st.floats(0, 50), st.floats(0.5, 20))
def test_reference_derivatives_match_finite_differences(t, k):
    p = REF.copy()
    p[2] = k
    h = 1e-5 / k
    plus, minus = np.array(reference(t + h, p)), np.array(reference(t - h, p))
    here = np.array(reference(t, p))
    fd = (plus - minus) / (2 * h)
    scale = k * k
    np.testing.assert_allclose(here[2:4], fd[0:2], atol=1e-7 * scale)
    np.testing.assert_allclose(here[4:6], fd[2:4], atol=1e-5 * scale * k)
