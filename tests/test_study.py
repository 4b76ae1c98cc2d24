"""Reproduction study: claim rules, the observer windup, fair-variant rules, adaptive check."""

from dataclasses import replace

import numpy as np
import pytest

from heli2dof import load_scenario, simulate
from heli2dof.sim.loop import LOOP_SIGNALS as OUTPUT_NAMES
from heli2dof.sim.simulate import SimulationResult
from heli2dof.analysis.study import adaptive_check, claims
from heli2dof.analysis.variants import STEEPNESS_LADDER, applied_variant, fair_steepness, fair_variant, feedforward_fits


def _fake(scenario, e1, e2, status="completed", event=None, axis=None, u=(0.0, 0.0)):
    """A result with given tracking errors (everything else benign), to test the claim rules alone."""
    t = np.linspace(0, scenario.duration if event is None else event - 0.01, e1.size)
    sig = np.zeros((t.size, len(OUTPUT_NAMES)))
    col = {n: i for i, n in enumerate(OUTPUT_NAMES)}
    sig[:, col["e11"]], sig[:, col["e12"]] = e1, e2
    for k in ("Qf1", "Qf2"):
        sig[:, col[k]] = 0.08
    for k in ("Qg1", "Qg2"):
        sig[:, col[k]] = 0.09
    sig[:, col["u1"]], sig[:, col["u2"]] = u
    sig[:, col["su1"]], sig[:, col["su2"]] = np.clip(u, -24, 24)
    # the kernels' constraint fields, here from the samples: -Q_g < z1 < Q_f over [T_x, T_y)
    c = scenario.constraint
    win = (t >= c.T_x) & (t < c.T_y)
    worst, first = [None, None], [None, None]
    for ax, z in enumerate((e1, e2)):
        if win.any():
            v = np.maximum(z[win] - 0.08, -0.09 - z[win])
            worst[ax] = float(max(0.0, v.max()))
            first[ax] = float(t[win][np.argmax(v >= 0)]) if (v >= 0).any() else None
    return SimulationResult(scenario, t, sig, status, event, axis, 1e-3 if axis else None,
                            window_violation=tuple(worst), window_first_violation=tuple(first))


SC = load_scenario("case1")


def test_claims_all_hold_for_small_converging_errors():
    e = 0.05 * np.exp(-np.linspace(0, 50, 5001))
    c = claims(_fake(SC, e, -e, u=(30.0, 0.0)))
    assert {k: v["verdict"] for k, v in c.items()} == dict(C1="holds", C2="holds", C3="holds", C4="holds", C5="holds")


def test_claims_violation_stops_judgement():
    e = np.zeros(451)
    c = claims(_fake(SC, e, e, status="barrier_singular", event=4.51, axis="yaw", u=(30.0, 0.0)))
    # a singular barrier before T_x: C1 undecided (nothing was tested), C2 fails (the run stopped)
    assert [c[k]["verdict"] for k in ("C1", "C2", "C3", "C4", "C5")] == ["undecided", "fails", "undecided", "undecided",
                                                                        "fails"]


def test_claims_large_error_is_unbounded_and_not_converged():
    e = np.linspace(0, 3.0, 5001)
    c = claims(_fake(SC, e, e))
    assert c["C2"]["verdict"] == "fails" and c["C3"]["verdict"] == "fails"
    assert c["C5"]["verdict"] == "undecided"  # never saturated


def test_claims_error_outside_band_in_window_fails_c1_and_c4():
    e = np.zeros(5001)
    e[1050:1060] = 0.085  # t ~ 10.5 s, beyond Q_f = 0.08
    c = claims(_fake(SC, e, np.zeros(5001)))
    assert c["C1"]["verdict"] == "fails" and c["C4"]["verdict"] == "fails"


def test_claim_c1_undecided_when_the_run_ends_before_the_window():
    from heli2dof import override

    sc = override(SC, {"duration": 5.0})
    e = np.zeros(501)
    c = claims(_fake(sc, e, e))
    assert c["C1"]["verdict"] == "undecided" and "before the constrained period" in c["C1"]["evidence"]
    assert c["C4"]["verdict"] == "n/a"


def test_claim_c4_not_applicable_without_transitions():
    sc = load_scenario("case3")
    e = np.zeros(5001)
    assert claims(_fake(sc, e, e))["C4"]["verdict"] == "n/a"


def test_commanded_observer_winds_up_under_saturation():
    """The finding behind case 3: with the commanded input, D_hat integrates N (S(u) - u) while
    saturated and the command runs away; with the applied input it does not."""
    # the mechanism, without the rig's range (case 3's pitch passes vertical at 2.34 s and the run stops there)
    base = load_scenario("case3", ["duration=10", "plant.pitch_range=[-inf, inf]", "plant.yaw_range=[-inf, inf]"])
    com = simulate(base)
    app = simulate(applied_variant(base))
    assert np.abs(com["u1"]).max() > 1e3 * np.abs(app["u1"]).max() / 10
    assert np.abs(com["Dhat1"]).max() > 1e4 and np.abs(app["Dhat1"]).max() < 10
    assert np.abs(com["e11"][-100:]).max() > 1.0 > np.abs(app["e11"][-100:]).max()


@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_shipped_variants_are_what_the_rules_give(case):
    base = load_scenario(case)
    fair, changes = fair_variant(base)
    assert load_scenario(f"{case}_fair") == fair
    assert load_scenario(f"{case}_applied") == applied_variant(base)
    assert any("rule 1" in ch for ch in changes)


@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_steepness_rule_picks_largest_fitting(case):
    sc = applied_variant(load_scenario(case))
    k = fair_steepness(sc)
    assert feedforward_fits(replace(sc, reference=replace(sc.reference, steepness=k)))
    larger = [s for s in STEEPNESS_LADDER if s > k]
    assert larger and not any(feedforward_fits(replace(sc, reference=replace(sc.reference, steepness=s)))
                              for s in larger)


def test_adaptive_check_agrees_with_rk4_on_case1_event():
    sc = load_scenario("case1", ["plant.pitch_range=[-inf, inf]"])  # the barrier's event (the range: test_statuses)
    r = simulate(replace(sc, dt=1e-4, record_every=100))
    a = adaptive_check(sc, 5.0)
    assert a["status"] == r.status == "barrier_singular" and a["axis"] == r.event_axis
    assert a["event_time"] == pytest.approx(r.event_time, abs=1e-3)


def test_adaptive_check_budget_reports_progress():
    a = adaptive_check(load_scenario("case2"), 0.1, max_nfev=2000)
    assert a["status"] in ("budget_exhausted", "barrier_singular")
    assert 0 < a["t_reached"] <= 0.1 and a["nfev"] <= 2001
