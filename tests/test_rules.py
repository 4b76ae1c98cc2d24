"""Every branch of the claim rules C1-C5 and of the comparison rules, at its thresholds.

The results are synthetic: :func:`synthetic` is the ONE place that builds a
SimulationResult here (adapt it alone when SimulationResult changes). Samples are on a
grid of 0.125 s, exact in binary, so that a sample can sit exactly on a threshold time.
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from heli2dof import load_scenario, override
from heli2dof.sim.loop import LOOP_SIGNALS as OUTPUT_NAMES
from heli2dof.analysis.rules import (
    COMPARISON_RULES, BOUNDED_RAD, CONVERGED_RAD, INERT, MATERIAL, TRANSITION_WINDOW, better, claims, dominance, fig6_verdict,
    fig7_start, fig7_verdict, is_inert,
)
from heli2dof.sim.simulate import SimulationResult

STEP = 0.125


def synthetic(sc, e1=0.0, e2=0.0, *, status="completed", event=None, axis=None, u1=0.0, u2=0.0):
    """A result of scenario ``sc`` with tracking errors ``e1``, ``e2`` and commands ``u1``, ``u2``
    (constants or functions of the time array); everything else benign. ``event``: the stop time
    of a run with ``status`` other than ok (samples strictly before it)."""
    end = sc.duration if event is None else event
    n = int(math.floor(end / STEP + 1e-9)) + (1 if event is None else 0)
    if event is not None and n * STEP >= event:
        n -= 1
    t = np.arange(max(n, 1)) * STEP
    col = {name: i for i, name in enumerate(OUTPUT_NAMES)}
    sig = np.zeros((t.size, len(OUTPUT_NAMES)))

    def val(v):
        return np.broadcast_to(v(t) if callable(v) else v, t.shape)

    c = sc.constraint
    for ax in (0, 1):
        sig[:, col[f"Qf{ax + 1}"]] = c.Qf_a[ax] + c.Qf_b[ax] * np.sin(c.frequency * t)
        sig[:, col[f"Qg{ax + 1}"]] = c.Qg_a[ax] + c.Qg_b[ax] * np.sin(c.frequency * t)
        sig[:, col[f"margin{ax + 1}"]] = 1.0
    sig[:, col["e11"]], sig[:, col["e12"]] = val(e1), val(e2)
    sig[:, col["u1"]], sig[:, col["u2"]] = val(u1), val(u2)
    sig[:, col["su1"]] = np.clip(sig[:, col["u1"]], sc.plant.u_min[0], sc.plant.u_max[0])
    sig[:, col["su2"]] = np.clip(sig[:, col["u2"]], sc.plant.u_min[1], sc.plant.u_max[1])
    # What the kernels accumulate at every plant step, here at the samples: the true constraint
    # -Q_g < z1 < Q_f over [T_x, T_y) (omega = 1 there).
    win = (t >= c.T_x) & (t < c.T_y)
    worst, first = [None, None], [None, None]
    if win.any():
        for ax in (0, 1):
            z = sig[win, col[f"e1{ax + 1}"]]
            v = np.maximum(z - sig[win, col[f"Qf{ax + 1}"]], -sig[win, col[f"Qg{ax + 1}"]] - z)  # -margin
            worst[ax] = float(max(0.0, v.max()))
            hit = np.flatnonzero(v >= 0)
            first[ax] = float(t[win][hit[0]]) if hit.size else None
    amount = 1e-3 if status == "barrier_singular" else None
    return SimulationResult(sc, t, sig, status, event, axis, amount, window_violation=tuple(worst),
                            window_first_violation=tuple(first))


CASE1 = load_scenario("case1")  # T_x = 10, T_y = 30, duration 50, Q_f = 0.08 + 0.02 sin t, Q_g = 0.09 + 0.025 sin t
CASE3 = load_scenario("case3")  # T_x = T_y = 0
FLAT = override(CASE1, {"constraint.Qf_b": [0.0, 0.0], "constraint.Qg_b": [0.0, 0.0]})  # constant bounds
QMIN = min(0.08 - 0.02, 0.09 - 0.025)


def verdicts(r):
    return {k: v["verdict"] for k, v in claims(r).items()}


def spike(t0, value, width=0.0):
    """Error ``value`` on the samples with t0 <= t <= t0 + width, zero elsewhere."""
    return lambda t: np.where((t >= t0) & (t <= t0 + width), value, 0.0)


# ----------------------------------------------------------------- C1
def test_c1_is_na_without_constrained_period_even_with_huge_error():
    sc = override(CASE1, {"constraint.T_x": 20.0, "constraint.T_y": 20.0})  # T_y == T_x: the boundary of <=
    assert verdicts(synthetic(sc, 76.0, 0.0))["C1"] == "n/a"
    assert verdicts(synthetic(CASE3, 76.0, 0.0))["C1"] == "n/a"


def test_c1_is_judged_when_the_period_is_one_sample_long():
    sc = override(CASE1, {"constraint.T_x": 20.0, "constraint.T_y": 20.125})
    assert verdicts(synthetic(sc))["C1"] == "holds"
    assert verdicts(synthetic(sc, spike(20.0, 0.5)))["C1"] == "fails"


def test_c1_a_singular_barrier_before_T_x_is_undecided_not_a_failure():
    # the barrier became singular at 4.5 s, before the constrained period [10, 30): nothing was tested
    r = synthetic(CASE1, status="barrier_singular", event=4.5, axis="yaw")
    assert r.constraint_met is None
    assert verdicts(r)["C1"] == "undecided"
    assert "before the constrained period" in claims(r)["C1"]["evidence"]


def test_c1_is_decided_from_the_true_constraint_not_from_the_stop():
    # stopped inside the period with the constraint kept until then: undecided
    assert verdicts(synthetic(CASE1, status="barrier_singular", event=12.0, axis="yaw"))["C1"] == "undecided"
    assert verdicts(synthetic(CASE1, status="diverged", event=12.0))["C1"] == "undecided"
    # a true violation before the stop fails, whatever the status
    r = synthetic(CASE1, spike(11.0, 0.5), status="barrier_singular", event=12.0, axis="pitch")
    assert r.constraint_met is False and verdicts(r)["C1"] == "fails"
    assert "t = 11 s (pitch)" in claims(r)["C1"]["evidence"]
    # a completed run without a barrier that leaves the constraint fails C1 like any other
    pid_like = synthetic(CASE1, spike(15.0, 0.6, width=1.0))
    assert pid_like.status == "completed" and pid_like.constraint_met is False
    assert verdicts(pid_like)["C1"] == "fails"


def test_c1_undecided_when_the_run_ends_before_the_period():
    assert verdicts(synthetic(override(CASE1, {"duration": 9.875})))["C1"] == "undecided"
    assert verdicts(synthetic(override(CASE1, {"duration": 10.0})))["C1"] == "holds"  # t = T_x is in the window


@pytest.mark.parametrize("axis", [0, 1])
def test_c1_bounds_are_strict_on_each_axis(axis):
    below = 0.08 * (1 - 1e-9)
    for value, state in ((below, "holds"), (0.08, "fails"), (-0.09 * (1 - 1e-9), "holds"), (-0.09, "fails")):
        e = [0.0, 0.0]
        e[axis] = spike(15.0, value)
        assert verdicts(synthetic(FLAT, *e))["C1"] == state, (value, state)


def test_c1_window_is_closed_at_T_x_and_open_at_T_y():
    assert verdicts(synthetic(FLAT, spike(10.0 - STEP, 0.5)))["C1"] == "holds"
    assert verdicts(synthetic(FLAT, spike(10.0, 0.5)))["C1"] == "fails"
    assert verdicts(synthetic(FLAT, spike(30.0 - STEP, 0.5)))["C1"] == "fails"
    assert verdicts(synthetic(FLAT, spike(30.0, 0.5)))["C1"] == "holds"


# ----------------------------------------------------------------- C2
@pytest.mark.parametrize("axis", [0, 1])
def test_c2_threshold_is_inclusive_on_either_axis(axis):
    e = [0.0, 0.0]
    e[axis] = spike(40.0, BOUNDED_RAD)
    assert verdicts(synthetic(CASE3, *e))["C2"] == "holds"
    e[axis] = spike(40.0, -BOUNDED_RAD * (1 + 1e-9))
    assert verdicts(synthetic(CASE3, *e))["C2"] == "fails"


def test_c2_fails_for_any_stopped_run():
    assert verdicts(synthetic(CASE1, status="barrier_singular", event=4.5, axis="yaw"))["C2"] == "fails"
    assert verdicts(synthetic(CASE1, status="diverged", event=4.5))["C2"] == "fails"


# ----------------------------------------------------------------- C3
@pytest.mark.parametrize("axis", [0, 1])
def test_c3_threshold_is_inclusive_on_either_axis(axis):
    e = [0.0, 0.0]
    e[axis] = spike(48.0, CONVERGED_RAD)
    assert verdicts(synthetic(CASE3, *e))["C3"] == "holds"
    e[axis] = spike(48.0, -CONVERGED_RAD * (1 + 1e-9))
    assert verdicts(synthetic(CASE3, *e))["C3"] == "fails"


def test_c3_looks_at_the_last_five_seconds_only():
    assert verdicts(synthetic(CASE3, spike(45.0 - STEP, 0.5)))["C3"] == "holds"
    assert verdicts(synthetic(CASE3, spike(45.0, 0.5)))["C3"] == "fails"


def test_c3_undecided_for_a_stopped_run():
    assert verdicts(synthetic(CASE1, status="barrier_singular", event=4.5, axis="yaw"))["C3"] == "undecided"


# ----------------------------------------------------------------- C4
def test_c4_na_without_transition_inside_the_run():
    assert verdicts(synthetic(CASE3))["C4"] == "n/a"
    sc = override(CASE1, {"duration": 10.0, "constraint.T_x": 10.0, "constraint.T_y": 10.0,
                          "reference.T_x": 10.0, "reference.T_y": 10.0})  # T = duration is not inside
    assert verdicts(synthetic(sc))["C4"] == "n/a"


@pytest.mark.parametrize("T", [10.0, 30.0])
def test_c4_peak_must_stay_strictly_below_the_tightest_bound(T):
    assert verdicts(synthetic(CASE1, spike(T, QMIN * (1 - 1e-9))))["C4"] == "holds"
    assert verdicts(synthetic(CASE1, 0.0, spike(T, -QMIN)))["C4"] == "fails"


@pytest.mark.parametrize("T", [10.0, 30.0])
def test_c4_window_is_closed_at_both_ends(T):
    big = 0.5 * QMIN + 0.5 * 0.08  # above QMIN, inside the C1 bound Q_f >= 0.06 ... only outside the window
    for t0, state in ((T - TRANSITION_WINDOW - STEP, "holds"), (T - TRANSITION_WINDOW, "fails"),
                      (T + TRANSITION_WINDOW, "fails"), (T + TRANSITION_WINDOW + STEP, "holds")):
        assert verdicts(synthetic(CASE1, spike(t0, big)))["C4"] == state, (t0, state)


def test_c4_run_ending_before_the_window_closes():
    stop = dict(status="barrier_singular", axis="yaw")
    # stopped by a violation at or after T_x - 2 s: fails; earlier: undecided
    assert verdicts(synthetic(CASE1, event=10.0 - TRANSITION_WINDOW, **stop))["C4"] == "fails"
    assert verdicts(synthetic(CASE1, event=8.0 - STEP, **stop))["C4"] == "undecided"
    assert verdicts(synthetic(CASE1, status="diverged", event=11.0))["C4"] == "undecided"
    # the run must pass T + 2 s: ending exactly there is enough
    sc = override(CASE1, {"duration": 12.0})
    assert verdicts(synthetic(sc))["C4"] == "holds"
    assert verdicts(synthetic(override(CASE1, {"duration": 12.0 - STEP})))["C4"] == "undecided"


def test_c4_combines_transitions_fails_first_then_undecided():
    assert verdicts(synthetic(CASE1, spike(30.0, 0.07)))["C4"] == "fails"  # T_x holds, T_y fails
    short = override(CASE1, {"duration": 31.0})  # T_x judged (holds), T_y not reached
    assert verdicts(synthetic(short))["C4"] == "undecided"
    assert verdicts(synthetic(short, spike(10.0, 0.07)))["C4"] == "fails"


# ----------------------------------------------------------------- C5
SAT = 24.0 * (1 + 1e-9)


def test_c5_needs_a_saturated_sample():
    assert verdicts(synthetic(CASE1, u1=24.0, u2=-24.0))["C5"] == "undecided"  # at the bound, not beyond
    assert verdicts(synthetic(CASE1, u1=spike(20.0, SAT)))["C5"] == "holds"
    assert verdicts(synthetic(CASE1, u2=spike(20.0, -SAT)))["C5"] == "holds"


@pytest.mark.parametrize("bad", ["C1", "C2", "C3"])
def test_c5_fails_when_any_of_c1_to_c3_fails(bad):
    e = {"C1": spike(15.0, 0.085), "C2": spike(40.0, 1.5), "C3": spike(48.0, 0.02)}[bad]
    v = verdicts(synthetic(FLAT, e, u1=spike(20.0, SAT)))
    assert v[bad] == "fails"
    assert [k for k in ("C1", "C2", "C3") if v[k] != "holds"] == [bad]
    assert v["C5"] == "fails"


def test_c5_undecided_when_none_fails_but_one_is_undecided():
    v = verdicts(synthetic(override(CASE1, {"duration": 9.0}), u1=spike(2.0, SAT)))
    assert (v["C1"], v["C2"], v["C3"]) == ("undecided", "holds", "holds")
    assert v["C5"] == "undecided"


def test_c5_judges_the_claims_that_apply():
    v = verdicts(synthetic(CASE3, u1=spike(2.0, SAT)))
    assert v["C1"] == "n/a" and v["C5"] == "holds"
    v = verdicts(synthetic(CASE3, spike(40.0, 76.0), u1=spike(2.0, SAT)))  # case 3 as printed, in miniature
    assert (v["C1"], v["C2"], v["C5"]) == ("n/a", "fails", "fails")


def test_c5_stopped_run():
    v = verdicts(synthetic(CASE1, status="barrier_singular", event=4.5, axis="yaw", u1=SAT))
    assert [v[k] for k in ("C1", "C2", "C3", "C4", "C5")] == ["undecided", "fails", "undecided", "undecided", "fails"]


# ----------------------------------------------------------------- comparison rules
def test_better_threshold_and_axes():
    assert better([1.0, 1.0], [2.0, 2.0]) == "both"
    edge = 1.0 / (1 - MATERIAL)
    assert better([1.0, 1.0], [edge * (1 + 1e-9)] * 2) == "both"
    assert better([1.0, 1.0], [edge * (1 - 1e-9)] * 2) == "neither"
    assert better([1.0, 3.0], [2.0, 2.0]) == "mixed"
    assert better([3.0, 1.0], [2.0, 2.0]) == "mixed"
    assert better(None, [1.0, 1.0]) == "n/a" and better([1.0, None], [1.0, 1.0]) == "n/a"


def test_inert_threshold_on_both_axes():
    assert is_inert([1.0, 1.0], [1.0, 1.0])
    assert is_inert([1.0 + 0.999 * INERT, 1.0 - 0.999 * INERT], [1.0, 1.0])
    assert not is_inert([1.0 + INERT * 1.001, 1.0], [1.0, 1.0])
    assert not is_inert([1.0, 1.0 - INERT * 1.001], [1.0, 1.0])


def _m(iae, mx=None, **kw):
    m = {"iae": list(iae), "max_abs_error": list(mx if mx is not None else iae),
         "max_abs_error_constrained": list(mx if mx is not None else iae), "control_energy": [1.0, 1.0],
         "total_variation_u": [1.0, 1.0], "violation_steps": 0}
    m.update(kw)
    return m


def test_fig6_untestable_only_when_both_approximators_are_inert():
    nonet = _m([1.0, 1.0])
    assert fig6_verdict(_m([1.0, 1.0]), _m([1.01, 1.0]), nonet)[0] == "untestable"
    assert fig6_verdict(_m([0.5, 0.5]), _m([1.0, 1.0]), nonet)[0] == "confirmed"  # RBF active, FLS inert
    assert fig6_verdict(_m([1.0, 1.0]), _m([0.5, 0.5]), nonet)[0] == "refuted"  # FLS active and better
    assert fig6_verdict(_m([0.5, 0.5], [1.0, 1.0]), _m([1.0, 1.0]), nonet)[0] == "undecided"  # IAE only
    assert fig6_verdict(None, _m([1.0, 1.0]), nonet)[0] == "undecided"
    assert fig6_verdict(_m([1.0, 1.0]), _m([1.0, 1.0]), None)[0] == "refuted"  # without a no-network run


def _s(ts, early, tv):
    return {"settling_time": list(ts), "iae_early": list(early), "error_total_variation": list(tv)}


def test_fig7_start_needs_both_convergence_measures():
    a = _s([1.0, 1.0], [1.0, 1.0], [1.0, 1.0])
    assert fig7_start(_s([0.5, 9], [0.5, 9], [0.5, 9]), a, 0) == {"faster": True, "calmer": True, "inert": False}
    assert fig7_start(_s([0.5, 9], [0.5, 9], [0.5, 9]), a, 1) == {"faster": False, "calmer": False, "inert": False}
    assert fig7_start(_s([0.5, 1], [1.0, 1], [1.0, 1]), a, 0)["faster"] is False  # settling only
    assert fig7_start(_s([1.0, 1], [0.5, 1], [1.0, 1]), a, 0)["faster"] is False  # early IAE only
    edge = 1 - MATERIAL
    assert fig7_start(_s([edge * 0.999] * 2, [edge * 0.999] * 2, [edge * 0.999] * 2), a, 0) == \
        {"faster": True, "calmer": True, "inert": False}
    assert fig7_start(_s([edge * 1.001] * 2, [0.1] * 2, [edge * 1.001] * 2), a, 0) == {"faster": False, "calmer": False, "inert": False}
    never = _s([None, None], [1.0, 1.0], [1.0, 1.0])
    assert fig7_start(_s([5.0, 5.0], [0.5, 0.5], [1, 1]), never, 0)["faster"] is True
    assert fig7_start(never, never, 0)["faster"] is False


def test_fig7_verdict_parts():
    T, F = True, False
    st_ = lambda f, c: {"faster": f, "calmer": c}  # noqa: E731
    assert fig7_verdict([st_(T, T), st_(T, T)])[0] == "confirmed"
    assert fig7_verdict([st_(T, T), st_(F, T)])[0] == "undecided"  # faster mixed, calmer confirmed
    assert fig7_verdict([st_(F, T), st_(F, T)])[0] == "refuted"  # never faster
    assert fig7_verdict([st_(T, F), st_(T, F)])[0] == "refuted"  # never calmer
    assert fig7_verdict([st_(T, F), st_(F, T)])[0] == "undecided"
    assert fig7_verdict([st_(T, T), None])[0] == "undecided"
    assert fig7_verdict([])[0] == "undecided"


def test_dominance():
    base = _m([1.0, 1.0])
    assert dominance(_m([0.5, 0.5]), base) == "a"
    assert dominance(base, _m([0.5, 0.5])) == "b"
    assert dominance(_m([0.5, 0.5], control_energy=[2.0, 2.0]), base) == "trade-off"
    assert dominance(_m([0.5, 0.5], total_variation_u=[2.0, 2.0]), base) == "trade-off"
    assert dominance(_m([0.5, 0.5], violation_steps=3), base) == "trade-off"
    assert dominance(_m([1.0, 1.0], control_energy=[0.5, 0.5]), base) == "a"
    assert dominance(base, base) == "trade-off"


@given(st.lists(st.floats(0.01, 10.0), min_size=2, max_size=2), st.lists(st.floats(0.01, 10.0), min_size=2, max_size=2))
def test_better_is_antisymmetric(a, b):
    assert not (better(a, b) == "both" and better(b, a) in ("both", "mixed"))


def test_material_threshold_is_five_percent_and_strict():
    """Literal numbers, not MATERIAL, so that a changed threshold fails here."""
    assert MATERIAL == 0.05 and INERT == 0.05
    assert better([0.95, 0.95], [1.0, 1.0]) == "neither"  # exactly 5 % lower: not material
    assert better([0.9499, 0.9499], [1.0, 1.0]) == "both"
    assert better([0.961, 0.961], [1.0, 1.0]) == "neither"  # 3.9 %
    a = _s([1.0, 1.0], [1.0, 1.0], [1.0, 1.0])
    assert fig7_start(_s([0.95] * 2, [0.95] * 2, [0.95] * 2), a, 0) == {"faster": False, "calmer": False, "inert": False}
    assert fig7_start(_s([0.9499] * 2, [0.9499] * 2, [0.9499] * 2), a, 0) == {"faster": True, "calmer": True, "inert": False}
    assert is_inert([1.0499, 0.9501], [1.0, 1.0]) and not is_inert([1.0501, 1.0], [1.0, 1.0])


def _mc(iae, **kw):
    """Metrics with the constrained-period max |e| equal to the IAE unless given."""
    return _m(iae, **kw)


def test_fig6_judges_max_error_over_the_constrained_period_not_the_initial_error():
    nonet = _mc([2.0, 2.0])
    # whole-run max |e| equal (the initial error), constrained-period max |e| and IAE better: confirmed
    p = _mc([0.5, 0.5], mx=[0.2, 0.2], max_abs_error_constrained=[0.01, 0.01])
    f = _mc([1.0, 1.0], mx=[0.2, 0.2], max_abs_error_constrained=[0.02, 0.02])
    assert fig6_verdict(p, f, nonet)[0] == "confirmed"
    # whole-run max |e| better, constrained-period max |e| not: not confirmed
    p2 = _mc([0.5, 0.5], mx=[0.1, 0.1], max_abs_error_constrained=[0.02, 0.02])
    f2 = _mc([1.0, 1.0], mx=[0.2, 0.2], max_abs_error_constrained=[0.02, 0.02])
    assert fig6_verdict(p2, f2, nonet)[0] == "undecided"
    # without a constrained period that part is n/a: undecided, never confirmed
    p3 = _mc([0.5, 0.5], max_abs_error_constrained=None)
    f3 = _mc([1.0, 1.0], max_abs_error_constrained=None)
    assert fig6_verdict(p3, f3, nonet)[0] == "undecided"
    assert "[T_x, T_y)" in COMPARISON_RULES["fig6"] and "initial error" in COMPARISON_RULES["fig6"]


def _s7(ts, early, tv, iae):
    return {**_s(ts, early, tv), "iae": list(iae)}


def test_fig7_is_untestable_when_both_barriers_are_inert():
    nb = _s7([1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0])
    # both within 1 % of the barrier-free law: the laws agree, the comparison is no test
    p, a = _s7([1.0] * 2, [1.0] * 2, [1.0] * 2, [1.0, 1.0]), _s7([1.0] * 2, [1.0] * 2, [1.0] * 2, [1.01, 1.0])
    st_ = fig7_start(p, a, 0, nb)
    assert st_["inert"] is True
    assert fig7_verdict([st_, fig7_start(p, a, 1, nb)])[0] == "untestable"
    # one barrier active: judged, here refuted (never faster)
    a2 = _s7([1.0] * 2, [1.0] * 2, [1.0] * 2, [0.5, 0.5])
    st2 = fig7_start(p, a2, 0, nb)
    assert st2["inert"] is False and fig7_verdict([st2, st2])[0] == "refuted"
    # one inert start among active ones does not make the claim untestable
    assert fig7_verdict([st_, st2])[0] != "untestable"
    # without the barrier-free run nothing is called inert
    assert fig7_start(p, a, 0)["inert"] is False
    # the inertness threshold is the rule INERT, on both axes
    a3 = _s7([1.0] * 2, [1.0] * 2, [1.0] * 2, [1.0, 1.0 + 1.001 * INERT])
    assert fig7_start(p, a3, 0, nb)["inert"] is False
    assert "untestable" in COMPARISON_RULES["fig7"]


def _dm(iae, energy=1.0, tv=1.0, viol=0):
    return {"iae": [iae / 2, iae / 2], "control_energy": [energy / 2, energy / 2],
            "total_variation_u": [tv / 2, tv / 2], "violation_steps": viol}


def test_dominance_over_runs_uses_paired_tests():
    from heli2dof.analysis.rules import ALPHA, DOMINANCE_DRAWS, dominance_draws, dominance_runs

    assert DOMINANCE_DRAWS >= 8 and ALPHA == 0.05
    d = dominance_draws()
    assert len(d) == DOMINANCE_DRAWS and len({x["phase"] for x in d}) == DOMINANCE_DRAWS
    assert len({x["fractions"] for x in d}) >= 4
    n = 8
    a = [_dm(1.0 + 0.01 * k) for k in range(n)]
    b = [_dm(2.0 + 0.01 * k) for k in range(n)]
    out, det = dominance_runs(a, b)
    assert out == "a" and det["metrics"]["iae"]["n"] == n and det["metrics"]["iae"]["p_value"] < ALPHA
    assert det["single_run_wins"]["a"] == n
    assert dominance_runs(b, a)[0] == "b"
    # lower IAE but more energy, both significant: a trade-off
    a2 = [_dm(1.0 + 0.01 * k, energy=3.0 + 0.01 * k) for k in range(n)]
    assert dominance_runs(a2, b)[0] == "trade-off"
    # A wins 7 of 8 draws but loses one by far: the signed ranks still decide; 4-4: no difference
    mixed = [_dm(1.0 if k % 2 else 3.0) for k in range(n)]
    assert dominance_runs(mixed, [_dm(2.0)] * n)[0] == "no difference"
    # a stopped run is a failure: B fails on every draw, A succeeds: McNemar 8-0, p = 0.0078
    out3, det3 = dominance_runs([_dm(2.0)] * n, [None] * n)
    assert det3["success"]["a_only"] == n and out3 == "a"
    # violation steps make a draw a failure too; 3 discordant draws are not significant
    out4, det4 = dominance_runs([_dm(2.0)] * n, [_dm(2.0, viol=5)] * 3 + [_dm(2.0)] * 5)
    assert det4["success"]["a_only"] == 3 and det4["success"]["p_value"] > ALPHA and out4 == "no difference"
    # both fail on every draw: no evidence either way, undecided (not "no difference")
    assert dominance_runs([None] * n, [None] * n)[0] == "undecided"
    assert dominance_runs([None] * n, [_dm(2.0, viol=4)] * n)[0] == "undecided"


def test_dominance_over_runs_needs_material_differences():
    from heli2dof.analysis.rules import dominance_runs

    n = 8
    # 1 % lower IAE on every draw: significant but not material, like the single-run rule
    a = [_dm(0.99 * (1.0 + 0.01 * k)) for k in range(n)]
    b = [_dm(1.0 + 0.01 * k) for k in range(n)]
    out, det = dominance_runs(a, b)
    assert det["metrics"]["iae"]["p_value"] < 0.05 and det["metrics"]["iae"]["median_ratio"] == pytest.approx(0.99)
    assert out == "no difference"
    a6 = [_dm(0.94 * (1.0 + 0.01 * k)) for k in range(n)]
    assert dominance_runs(a6, b)[0] == "a" and dominance_runs(b, a6)[0] == "b"


def test_fig6_says_when_one_approximator_is_inert():
    nonet = _m([1.0, 1.0])
    v, ev = fig6_verdict(_m([0.5, 0.5]), _m([1.0, 1.0]), nonet)
    assert v == "confirmed" and "FLS inert" in ev
