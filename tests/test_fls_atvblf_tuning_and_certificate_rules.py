"""The Wang FLS, the wide-bound ATVBLF, the matched-bandwidth tuning, the certificate's plant,
the sign convention of feasibility.json, the numerics column and the named controllers."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heli2dof import load_scenario, override, simulate
from heli2dof.controllers.approximators import fls_basis, fls_width, grid_centres
from heli2dof.controllers.atvblf import atvblf_bound
from heli2dof.analysis.named_controllers import CONTROLLERS, configure
from heli2dof.model.time_shift import constraint_bounds, time_shift

X = st.lists(st.floats(-3.0, 3.0), min_size=8, max_size=8)


def _direct_fls(x, per_input=2, low=-1.0, high=1.0):
    """The textbook definition, independently: memberships per input, product over inputs for
    every rule of the grid, divided by the sum."""
    v = np.linspace(low, high, per_input)
    s = fls_width(per_input, low, high)
    mu = np.exp(-(np.asarray(x)[:, None] - v[None, :]) ** 2 / (2 * s ** 2))  # (8, m)
    fire = np.empty(per_input ** 8)
    for q in range(per_input ** 8):
        digits = [(q // per_input ** i) % per_input for i in range(8)]
        fire[q] = np.prod([mu[i, d] for i, d in enumerate(digits)])
    return fire / fire.sum()


def test_grid_centres_enumerate_every_rule():
    c = grid_centres(2)
    assert c.shape == (256, 8)
    assert len({tuple(r) for r in c}) == 256 and set(np.unique(c)) == {-1.0, 1.0}
    assert grid_centres(3, -2, 2).shape == (6561, 8)
    with pytest.raises(ValueError):
        grid_centres(1)


@settings(max_examples=40, deadline=None)
@given(X)
def test_fls_basis_matches_direct_numpy_evaluation(x):
    x = np.array(x)
    h = np.empty(256)
    fls_basis(x, grid_centres(2), 2.0 * fls_width(2) ** 2, h)
    np.testing.assert_allclose(h, _direct_fls(x), rtol=1e-9, atol=1e-15)


@given(st.lists(st.floats(-1e3, 1e3), min_size=8, max_size=8))
def test_fls_firing_strengths_sum_to_one_even_far_from_every_centre(x):
    h = np.empty(256)
    fls_basis(np.array(x), grid_centres(2), 2.0, h)
    assert np.all(np.isfinite(h)) and np.all(h >= 0)
    assert h.sum() == pytest.approx(1.0, rel=1e-12)


def test_fls_controller_is_the_grid_fls():
    sc = configure(load_scenario("case1_fair"), "fls")
    assert sc.controller.basis == "fls" and sc.network.nodes == 256
    from heli2dof.controllers.backstepping import P_CENTRES, P_VARIANCE, parameters

    p = parameters(sc)
    np.testing.assert_array_equal(p[P_CENTRES:].reshape(256, 8), grid_centres(2))
    assert p[P_VARIANCE] == 2.0  # memberships of standard deviation 1 at -1 and +1
    with pytest.raises(Exception, match="network.nodes"):
        override(load_scenario("case1_fair"), {"controller.basis": "fls"})  # 32 rules is no 2^8 grid


@given(st.floats(0.0, 49.0), st.floats(0.0, 2.0))
def test_wide_atvblf_bound_derivative_by_finite_difference(t, wide):
    con = load_scenario("case1").constraint.vector()

    def k(s):
        om, om_dot = time_shift(s, con[0], con[1], con[2], con[3], con[4])
        b = constraint_bounds(s, con)
        return atvblf_bound(b[0], b[1], om, om_dot, wide), atvblf_bound(b[4], b[5], om, om_dot, wide)

    h = 1e-6
    for j in (0, 1):
        fd = (k(t + h)[j][0] - k(t - h)[j][0]) / (2 * h)
        assert k(t)[j][1] == pytest.approx(fd, rel=1e-4, abs=1e-5)
    (kb, _), (ka, _) = k(t)
    om = time_shift(t, con[0], con[1], con[2], con[3], con[4])[0]
    b = constraint_bounds(t, con)
    assert kb == pytest.approx(b[0] + wide * (1 - om)) and ka == pytest.approx(b[4] + wide * (1 - om))
    if 10.0 <= t <= 30.0:
        assert kb == pytest.approx(b[0]) and ka == pytest.approx(b[4])  # omega = 1: the bounds are Q


def test_wide_atvblf_starts_on_case1_where_the_active_bounds_cannot():
    from heli2dof.sim.simulate import InfeasibleInitialCondition

    sc = load_scenario("case1", ["duration=0.5"])
    with pytest.raises(InfeasibleInitialCondition):
        simulate(configure(sc, "atvblf"))
    r = simulate(configure(sc, "atvblf_wide"))
    assert r.end_time > 0.4


def test_matched_tuning_is_computed_from_the_scenario():
    from heli2dof.analysis.tuning import lqr_bandwidth, matched_lqr, matched_pid, pid_gains, with_lqr

    for case, w in (("case1_fair", 15.0), ("case2_fair", 60.0)):
        sc = load_scenario(case)
        assert max(max(sc.controller.k1), max(sc.controller.k2)) == w
        pid = configure(sc, "pid")
        assert pid.controller.law == "pid" and pid.pid == matched_pid(sc) == pid_gains([w, w])
        lqr = configure(sc, "lqr")
        assert lqr.lqr == matched_lqr(sc)
        q = lqr.lqr
        assert lqr_bandwidth(with_lqr(sc, [q.q_angle, q.q_rate, q.q_integral])) == pytest.approx(w, rel=1e-5)
        # the shape of the trained weights is kept: one common factor
        assert q.q_angle / sc.lqr.q_angle == pytest.approx(q.q_integral / sc.lqr.q_integral, rel=1e-12)
    assert configure(load_scenario("case1_fair"), "pid_trained").pid == load_scenario("case1_fair").pid


def test_no_bang_bang_claim_remains():
    import heli2dof.analysis.tuning as tuning
    from pathlib import Path

    assert "1e4" not in tuning.__doc__
    readme = Path(__file__).resolve().parents[1] / "README.md"
    assert "kp of about 1e4" not in readme.read_text()


def test_certificate_of_rule3_holds_for_the_default_uncertainty_only():
    from dataclasses import replace

    from heli2dof.analysis.feasibility import certificate
    from heli2dof.analysis.variants import applied_variant, fair_variant, nominal_plant

    sc = applied_variant(load_scenario("case2"))
    sc = replace(sc, reference=replace(sc.reference, steepness=0.75))
    cert, _ = certificate(sc)
    assert cert is not None and cert["earliest_violation_time"] == pytest.approx(0.0875)
    assert certificate(nominal_plant(sc))[0] is None
    _, changes = fair_variant(load_scenario("case2"))
    assert any("default uncertainty) only" in c for c in changes)


def test_feasibility_json_has_one_sign_convention(tmp_path, capsys):
    from heli2dof.cli import main

    assert main(["feasibility", "case3_fair", "--skip-optimal", "--out", str(tmp_path)]) == 0
    import json

    j = json.loads((tmp_path / "feasibility.json").read_text())
    assert "best_achievable_margin" not in j and "best_achievable_signed_violation" in j
    assert "margin" not in capsys.readouterr().out


def test_numerics_rows_say_when_the_state_was_sampled():
    from heli2dof.reports.reproduction import _numerics_text
    from heli2dof.analysis.study import numerics

    n = numerics(load_scenario("case2", ["duration=0.1"]), dts=(1e-3,), adaptive_until=0.02)
    row = n["rk4"][0]
    assert row["status"] == "barrier_singular" and row["state_time"] < 0.02
    text = "\n".join(_numerics_text("case2", n)[0])
    assert "t = 5 s (rad)" not in text and "sampled at t (s)" in text


def test_registry():
    assert {"fls", "atvblf", "atvblf_p2", "atvblf_wide", "atvblf_wide_p2", "pid", "lqr", "pid_trained",
            "lqr_trained"} <= set(CONTROLLERS)
    sc = configure(load_scenario("case1"), "atvblf_wide_p2")
    assert sc.controller.atvblf_p == 2.0 and sc.controller.atvblf_wide > 0


def test_fig7_starts_are_admissible_and_spread():
    from heli2dof.reports.comparison import starts
    from heli2dof.analysis.rules import START_FRACTIONS
    from heli2dof.sim.simulate import initial_state

    sc = load_scenario("case1_fair")
    ss = starts(sc)
    assert len(ss) == 2 * len(START_FRACTIONS)
    assert {s["axis"] for s in ss} == {0, 1} and min(s["z0"] for s in ss) < 0 < max(s["z0"] for s in ss)
    for s in ss:
        initial_state(configure(s["scenario"], "atvblf"))  # admissible for the bounds active at t = 0
        assert not math.isclose(s["z0"], 0.0)
