"""The tight variants: the paper's reference, a constraint that binds, a decay mu_2 chosen by a stated rule."""

from dataclasses import replace

import pytest

from heli2dof import load_scenario
from heli2dof.scenario.variants import (MU2_LADDER, TIGHT_MARGIN, applied_variant, tight_mu2, tight_variant)


def _fake_optimum(feasible_below: float, fine_shift: float = 0.0, status: str = "solved"):
    """An optimal-control stand-in: margin 2 TIGHT_MARGIN for mu_2 <= feasible_below, else a violation.
    Records the mu_2 values it was asked about."""
    asked = []

    def optimum(sc):
        asked.append(sc.constraint.mu_2)
        v = -2 * TIGHT_MARGIN if sc.constraint.mu_2 <= feasible_below else 0.01
        return {"violation": v, "violation_fine": v + fine_shift, "solver_status": status}

    optimum.asked = asked
    return optimum


@pytest.mark.parametrize("limit", [0.7, 0.36, 0.2, 0.03])
def test_tight_mu2_is_the_largest_ladder_value_that_keeps_the_margin(limit):
    opt = _fake_optimum(limit)
    mu = tight_mu2(load_scenario("case1"), opt)
    expected = max(m for m in MU2_LADDER if m <= limit)
    assert mu == expected
    # searched from the top and stopped at the first success: every larger value was tried and failed
    assert opt.asked == [m for m in MU2_LADDER if m >= expected]


def test_tight_mu2_needs_the_margin_on_both_grids_and_a_converged_solve():
    sc = load_scenario("case1")
    assert tight_mu2(sc, _fake_optimum(0.7, fine_shift=1.5 * TIGHT_MARGIN)) is None  # fine replay keeps < margin
    assert tight_mu2(sc, _fake_optimum(0.7, status="Maximum_Iterations_Exceeded")) is None

    def just_inside(s):
        return {"violation": -0.5 * TIGHT_MARGIN, "violation_fine": -0.5 * TIGHT_MARGIN, "solver_status": "solved"}

    assert tight_mu2(sc, just_inside) is None  # feasible, but without the stated margin


def test_tight_mu2_never_lengthens_the_decay():
    sc = load_scenario("case1", ["constraint.mu_2=0.2"])
    opt = _fake_optimum(0.7)
    assert tight_mu2(sc, opt) == 0.15 and max(opt.asked) <= 0.2


def test_no_tight_variant_without_a_prescribed_period():
    def never(sc):
        raise AssertionError("no optimal-control solve is needed when T_x = T_y")

    assert tight_variant(load_scenario("case3"), never) is None


def test_tight_variant_changes_only_the_observer_input_and_mu2():
    base = load_scenario("case1")
    v, changes = tight_variant(base, _fake_optimum(0.35))
    assert v.name == "case1_tight" and v.constraint.mu_2 == 0.35
    assert replace(v, name=base.name, description=base.description, constraint=base.constraint,
                   controller=base.controller) == base
    assert replace(v.constraint, mu_2=base.constraint.mu_2) == base.constraint
    assert v.controller == applied_variant(base).controller
    assert v.reference == base.reference and v.initial == base.initial  # the paper's reference and start
    assert any("rule 1" in c for c in changes) and any("rule 4" in c for c in changes)


def test_shipped_case1_tight_is_the_rule_applied_to_the_shipped_optimum_values():
    """The shipped file is what the rule gives when the optimal-control check says what it said
    when the file was generated (0.7 and 0.5 infeasible, 0.35 feasible); the full check is slow below."""
    shipped = load_scenario("case1_tight")
    v, _ = tight_variant(load_scenario("case1"), _fake_optimum(0.35))
    assert shipped == v


@pytest.mark.slow
def test_shipped_case1_tight_is_what_the_rule_gives():
    from heli2dof.analysis.feasibility import best_achievable

    v, _ = tight_variant(load_scenario("case1"), best_achievable)
    assert load_scenario("case1_tight") == v
    # the constraint binds: the best any input can do keeps less than 10 TIGHT_MARGIN
    opt = best_achievable(v)
    assert -10 * TIGHT_MARGIN < opt["violation"] <= -TIGHT_MARGIN
