"""Barrier function (18): domain, reduction to z when omega = 0, derived partials (33)."""

import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from heli2dof.model.barrier import barrier, barrier_margin, barrier_partials

bounds = st.floats(0.01, 1.0)
omegas = st.floats(0.0, 1.0)


@st.composite
def admissible(draw):
    qf, qg = draw(bounds), draw(bounds)
    om = draw(st.one_of(st.just(0.0), st.floats(1e-3, 1.0)))
    frac = draw(st.floats(-0.98, 0.98))
    theta = frac * (qf if frac > 0 else qg)
    z = theta / om if om > 0 else draw(st.floats(-5, 5))
    return z, om, qf, qg


@given(st.floats(-10, 10), omegas, bounds, bounds)
def test_finite_exactly_on_domain(z, om, qf, qg):
    theta = om * z
    inside = -qg < theta < qf
    assert (barrier_margin(z, om, qf, qg) > 0) == inside
    if inside:
        assert math.isfinite(barrier(z, om, qf, qg))
        # sign of xi is the sign of z on the domain
        assert barrier(z, om, qf, qg) * z >= 0


def test_singular_at_both_ends():
    # NOTES 1.2: the admissible set is -Q_g < theta < Q_f.
    qf, qg = 0.08, 0.09
    assert barrier(qf - 1e-9, 1.0, qf, qg) > 1e6
    assert barrier(-qg + 1e-9, 1.0, qf, qg) < -1e6


@given(st.floats(-100, 100), bounds, bounds)
def test_equals_z_when_omega_zero(z, qf, qg):
    assert barrier(z, 0.0, qf, qg) == pytest.approx(z, rel=1e-14, abs=1e-300)
    beta, eps, psi, gam = barrier_partials(z, 0.0, qf, qg)
    assert beta == pytest.approx(1.0) and psi == 0.0 and gam == 0.0


def _fd(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h)


@given(admissible())
def test_partials_match_finite_differences(p):
    z, om, qf, qg = p
    beta, eps, psi, gam = barrier_partials(z, om, qf, qg)
    margin = barrier_margin(z, om, qf, qg)
    assume(margin > 1e-4 * min(qf, qg))
    xi = abs(barrier(z, om, qf, qg))
    # Steps small against the distance to the singularity in each variable;
    # tolerance = truncation (relative) + rounding (eps |xi| / h).
    steps = {
        "z": 1e-4 * margin / max(om, 1e-3),
        "omega": 1e-4 * margin / max(abs(z), 1e-3),
        "Qf": 1e-4 * margin,
        "Qg": 1e-4 * margin,
    }

    def check(analytic, f, x, name):
        h = steps[name]
        assert analytic == pytest.approx(_fd(f, x, h), rel=1e-5, abs=1e-13 * (1 + xi) / h), name

    check(beta, lambda v: barrier(v, om, qf, qg), z, "z")
    check(eps, lambda v: barrier(z, v, qf, qg), om, "omega")
    check(-psi, lambda v: barrier(z, om, v, qg), qf, "Qf")
    check(gam, lambda v: barrier(z, om, qf, v), qg, "Qg")


def test_printed_epsilon_differs_from_derived():
    # NOTES 1.3: the printed epsilon has Q_f^2; the derived one has Q_f (they differ unless Q_f = 1).
    z, om, qf, qg = 0.03, 1.0, 0.08, 0.09
    theta = om * z
    den2 = ((qg + theta) * (qf - theta)) ** 2
    printed = -qg * qf ** 2 * z ** 2 * (qf - qg - 2 * theta) / den2
    derived = barrier_partials(z, om, qf, qg)[1]
    fd = _fd(lambda v: barrier(z, v, qf, qg), om, 1e-7)
    assert derived == pytest.approx(fd, rel=1e-6)
    assert printed != pytest.approx(fd, rel=0.5)
