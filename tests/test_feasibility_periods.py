"""Feasibility verdicts given separately for the prescribed period [T_x, T_y] and the full tube, each with
its basis and for a named plant."""

from dataclasses import replace

import pytest

from heli2dof import load_scenario
from heli2dof.analysis.feasibility import NOMINAL_PLANT, TRUE_PLANT, best_achievable, certificate, check


def _optimum(violation, fine=None, status="solved", worst_time=30.2, period=None):
    return {"violation": violation, "violation_fine": violation if fine is None else fine, "solver_status": status,
            "step": 0.02, "horizon": 32.0, "worst_time": worst_time, "worst_axis": "pitch", "period": period}


def _window(name, a, b, certified):
    return {"transition": name, "window": [a, b], "inside_period": 10.0 <= a and b <= 30.0, "certified": certified,
            "proved_violation": 0.04 if certified else None, "reason": None,
            "window_optimum": {"violation": 0.05 if certified else -0.03, "solver_status": "solved"}}


@pytest.fixture(scope="module")
def case1_bare():
    return check(load_scenario("case1"), skip_optimal=True)


def test_a_window_past_t_y_decides_the_full_tube_but_not_the_prescribed_period(case1_bare):
    rep = replace(case1_bare, windows=[_window("T_y", 29.0, 31.0, True), _window("before T_y", 28.0, 30.0, False)],
                  optimal=_optimum(0.052), optimal_period=_optimum(-0.02, worst_time=10.0, period=[10.0, 30.0]))
    per = rep.periods()
    assert per["full_tube"]["feasible"] is False and "window certificate on [29, 31] s" in per["full_tube"]["basis"]
    assert per["prescribed"]["window"] == [10.0, 30.0]
    assert per["prescribed"]["feasible"] is True
    assert per["prescribed"]["basis"] == "optimal control over [10, 30] s only (numerical evidence)"
    # the top-level verdict is the full tube's
    assert rep.feasible is False and rep.basis == per["full_tube"]["basis"]


def test_a_certified_window_inside_the_period_decides_the_period(case1_bare):
    rep = replace(case1_bare, windows=[_window("before T_y", 28.0, 30.0, True)], optimal=_optimum(0.052),
                  optimal_period=_optimum(-0.02, period=[10.0, 30.0]))
    p = rep.periods()["prescribed"]
    assert p["feasible"] is False and "window certificate on [28, 30] s" in p["basis"]


def test_a_feasible_full_tube_makes_the_period_feasible_without_a_second_solve(case1_bare):
    rep = replace(case1_bare, optimal=_optimum(-0.006), optimal_period=None)
    per = rep.periods()
    assert per["full_tube"]["feasible"] is True and per["prescribed"]["feasible"] is True
    assert per["prescribed"]["basis"] == "optimal control over the full tube (numerical evidence)"


def test_an_infeasible_full_tube_says_nothing_about_the_period_on_its_own(case1_bare):
    rep = replace(case1_bare, optimal=_optimum(0.052), optimal_period=None)
    per = rep.periods()
    assert per["full_tube"]["feasible"] is False and per["prescribed"]["feasible"] is None
    bad = replace(case1_bare, optimal=_optimum(0.052), optimal_period=_optimum(0.01, fine=0.011, period=[10, 30]))
    assert bad.periods()["prescribed"]["feasible"] is False
    # a violation on the fine replay alone is a violation
    fine = replace(case1_bare, optimal=_optimum(0.052), optimal_period=_optimum(-0.01, fine=0.002, period=[10, 30]))
    assert fine.periods()["prescribed"]["feasible"] is False


def test_no_prescribed_period_when_t_x_equals_t_y():
    rep = check(load_scenario("case3"), skip_optimal=True)
    p = rep.periods()["prescribed"]
    assert p["window"] is None and p["feasible"] is None and "no prescribed period" in p["basis"]


def test_certificate_time_in_the_decay_is_not_one_in_the_period():
    # case 2's certificate falls at 0.0146 s; with T_y = 0.005 that time lies in the decay of omega
    inside, _ = certificate(load_scenario("case2", ["duration=0.5"]))
    assert inside["earliest_in_period"] == inside["earliest_violation_time"]
    sc = load_scenario("case2", ["duration=0.5", "constraint.T_y=0.005"])
    cert, _ = certificate(sc)
    assert cert is not None and cert["earliest_violation_time"] > 0.005 and cert["earliest_in_period"] is None
    rep = check(sc, skip_optimal=True)
    assert rep.periods()["full_tube"]["feasible"] is False
    assert rep.periods()["prescribed"]["feasible"] is None


def test_optimal_control_over_the_period_constrains_only_the_period():
    sc = load_scenario("case1", ["duration=4", "constraint.T_x=1", "constraint.T_y=2", "reference.T_x=1",
                                 "reference.T_y=2", "constraint.mu_1=0.3", "constraint.mu_2=0.3"])
    full = best_achievable(sc, step=0.05)
    per = best_achievable(sc, step=0.05, period=(1.0, 2.0))
    assert per["period"] == [1.0, 2.0] and per["horizon"] <= 2.0 + 1e-12
    assert 1.0 - 1e-9 <= per["worst_time"] <= 2.0 + 1e-9
    assert full["horizon"] > 2.0
    assert per["violation"] <= full["violation"] + 1e-6  # fewer constraints: never worse


def test_the_nominal_plant_is_checked_beside_the_true_one():
    sc = load_scenario("case2", ["duration=0.5"])
    rep = check(sc, skip_optimal=True, nominal=True)
    assert rep.plant == TRUE_PLANT and rep.nominal.plant == NOMINAL_PLANT
    assert all(getattr(rep.nominal.scenario.plant.uncertainty, f) == 0.0
               for f in ("T_pp", "T_yy", "l_a", "D_pp", "D_yy", "L_ff", "L_fd", "L_df", "L_dd"))
    j = rep.to_json()
    assert j["plant"] == TRUE_PLANT and j["nominal"]["plant"] == NOMINAL_PLANT
    assert set(j["nominal"]["periods"]) == {"prescribed", "full_tube"}
    assert check(sc, skip_optimal=True).to_json().get("nominal") is None


def test_a_reachability_certificate_is_called_a_numerical_certificate_not_a_proof():
    rep = check(load_scenario("case2", ["duration=0.5"]), skip_optimal=True)
    assert rep.feasible is False
    assert rep.basis == "reachability certificate (numerical certificate: floating-point interval bounds)"
    assert "proof" not in rep.basis and "proof" not in rep.periods()["prescribed"]["basis"]
