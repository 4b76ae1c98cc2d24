"""The window (convexity) certificate: closed-form cases of its two steps, the invariant
velocity box, and soundness against admissible input histories, including a strong tracker."""

import math

import numpy as np
import pytest

from heli2dof import load_scenario
from heli2dof.analysis.convexity import (
    _convexity_test, _velocity_bounds, invariant_velocity_box, window_certificate,
)
from heli2dof.analysis.feasibility import _constraint_arrays, _reference_arrays
from heli2dof.model.plant import disturbance, plant_terms, solve2


@pytest.mark.parametrize("c", [1.0, 3.0, 8.0])
def test_convexity_closed_form(c):
    # z'' = c on [0, L] in the band [-w, w]: the best a convex function can do is touch the top at both ends;
    # at the middle it is then cL^2/8 below it, so the margin (how far below the bottom) is cL^2/8 - 2w.
    h, L, w = 1e-3, 1.0, 0.1
    t = np.arange(0, L + h / 2, h)
    lo, up = -w * np.ones(t.size), w * np.ones(t.size)
    g = c * np.ones(t.size - 1)
    marg, triple, side = _convexity_test(t, lo, up, g, g, h, stride=10)
    assert marg == pytest.approx(c * L ** 2 / 8 - 2 * w, abs=1e-9)
    assert triple == pytest.approx((0.0, 0.5, 1.0)) and side == "below"
    assert (marg > 0) == (c * L ** 2 > 16 * w)


def test_velocity_bounds_closed_form():
    # z'' = 0 (g_lo = g_hi = 0) in [-w, w] on [0, L]: z is affine, so |z'(t)| <= 2w / max(t, L - t)
    h, L, w = 1e-2, 1.0, 0.05
    t = np.arange(0, L + h / 2, h)
    zu, zl = _velocity_bounds(t, -w * np.ones(t.size), w * np.ones(t.size), np.zeros(t.size - 1),
                              np.zeros(t.size - 1), h)
    expect = 2 * w / np.maximum(t, L - t)
    assert np.allclose(zu, expect) and np.allclose(zl, -expect)


def test_invariant_velocity_box_holds_under_bang_bang():
    sc = load_scenario("case1")
    vp, vy = invariant_velocity_box(sc)
    x, t_end, dt = _simulate(sc, 0.0, np.array([*sc.initial.x1, *sc.initial.x2]), 20.0, _bang_bang(sc, 3), 2e-3)
    assert np.abs(x[:, 2]).max() < vp and np.abs(x[:, 3]).max() < vy


def _bang_bang(sc, seed):
    rng = np.random.default_rng(seed)
    lo, hi = np.array(sc.plant.u_min), np.array(sc.plant.u_max)
    state = {"u": rng.uniform(lo, hi)}

    def policy(t, x):
        if rng.random() < 0.02:
            state["u"] = np.where(rng.random(2) < 0.7, np.where(rng.random(2) < 0.5, lo, hi), rng.uniform(lo, hi))
        return state["u"]
    return policy


def _tracker(sc, kp, kd, preview=0.0):
    """The best reactive input we know: exact feed-forward of the (previewed) reference plus PD, clipped."""
    p = sc.plant.true.vector()
    ref = sc.reference.vector()
    from heli2dof.model.reference import reference

    lo, hi = np.array(sc.plant.u_min), np.array(sc.plant.u_max)

    def policy(t, x):
        r = reference(t + preview, ref)
        b1, b2, n11, n12, n21, n22 = plant_terms(p, *x)
        d1, d2 = disturbance(t, sc.disturbance.scale, sc.disturbance.phase)
        a1 = r[4] - kp * (x[0] - r[0]) - kd * (x[2] - r[2]) - b1 - d1
        a2 = r[5] - kp * (x[1] - r[1]) - kd * (x[3] - r[3]) - b2 - d2
        return np.clip(np.array(solve2(n11, n12, n21, n22, a1, a2)), lo, hi)
    return policy


def _simulate(sc, t0, x0, T, policy, dt=1e-3):
    p = sc.plant.true.vector()

    def f(x, t, u):
        b1, b2, n11, n12, n21, n22 = plant_terms(p, *x)
        d1, d2 = disturbance(t, sc.disturbance.scale, sc.disturbance.phase)
        return np.array([x[2], x[3], b1 + n11 * u[0] + n12 * u[1] + d1, b2 + n21 * u[0] + n22 * u[1] + d2])

    n = int(round(T / dt))
    xs = np.empty((n + 1, 4))
    xs[0] = x = np.array(x0, float)
    for k in range(n):
        t = t0 + k * dt
        u = policy(t, x)  # held over the step (admissible: inside the box)
        k1 = f(x, t, u)
        k2 = f(x + dt / 2 * k1, t + dt / 2, u)
        k3 = f(x + dt / 2 * k2, t + dt / 2, u)
        k4 = f(x + dt * k3, t + dt, u)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        xs[k + 1] = x
    return xs, t0 + n * dt, dt


def _worst_violation(sc, t0, xs, dt):
    t = t0 + dt * np.arange(xs.shape[0])
    xd = _reference_arrays(sc, t)[:, :2]
    om, qf, qg = _constraint_arrays(sc, t)
    th = om[:, None] * (xs[:, :2] - xd)
    return float(np.max(np.maximum(th - qf, -qg - th)))


def test_window_certificate_sound_on_case1():
    sc = load_scenario("case1")
    t_a, t_b, widen = 29.5, 30.8, 0.03
    cert = window_certificate(sc, t_a, t_b, widen=widen)
    assert cert["certified"]  # every admissible input violates by more than 0.03 rad somewhere in the window
    rng = np.random.default_rng(7)
    r0 = _reference_arrays(sc, np.array([t_a]))[0]
    om, qf, qg = _constraint_arrays(sc, np.array([t_a]))
    policies = [_tracker(sc, 400.0, 40.0), _tracker(sc, 100.0, 20.0, preview=0.1), _tracker(sc, 900.0, 60.0),
                *[_bang_bang(sc, s) for s in range(4)]]
    worst = []
    for k, pol in enumerate(policies):
        z0 = rng.uniform(-0.5, 0.5, 2) * np.minimum(qf[0], qg[0]) / om[0]  # start inside the tube
        x0 = [r0[0] + z0[0], r0[1] + z0[1], r0[2] + rng.normal(0, 0.05), r0[3] + rng.normal(0, 0.05)]
        xs, _, dt = _simulate(sc, t_a, x0, t_b - t_a, pol, dt=2e-3)
        worst.append(_worst_violation(sc, t_a, xs, dt))
    assert min(worst) > widen, worst
    # the trackers are not straw men: on the fair variant (feasible) the first one stays inside the tube
    fair = load_scenario("case1_fair")
    rf = _reference_arrays(fair, np.array([t_a]))[0]
    xs, _, dt = _simulate(fair, t_a, rf[:4], t_b - t_a, _tracker(fair, 400.0, 40.0), dt=2e-3)
    assert _worst_violation(fair, t_a, xs, dt) < 0


def test_window_certificate_silent_where_feasible():
    assert not window_certificate(load_scenario("case1_fair"), 29.5, 30.8)["certified"]


def test_certified_violation_below_the_window_optimum():
    # sound means: never more than the smallest violation an admissible trajectory achieves on the window
    from heli2dof.analysis.convexity import window_optimum

    sc = load_scenario("case1")
    assert window_certificate(sc, 29.9, 30.4, widen=0.009)["certified"]
    opt = window_optimum(sc, 29.9, 30.4, step=0.01)
    assert opt["solver_status"] == "solved" and opt["violation"] > 0.009


def test_feasibility_report_rests_on_a_window_certificate_when_there_is_one():
    from dataclasses import replace

    from heli2dof.analysis.feasibility import check

    rep = check(load_scenario("case1"), skip_optimal=True)
    assert rep.windows is None and rep.certificate is None and rep.feasible is None
    window = {"transition": "T_y", "window": [29.0, 31.0], "inside_period": False, "certified": True,
              "proved_violation": 0.04, "reason": None, "window_optimum": {"violation": 0.05, "solver_status": "solved"}}
    proved = replace(rep, windows=[{**window, "transition": "T_x", "certified": False, "proved_violation": None},
                                   window])
    assert proved.feasible is False and proved.basis.startswith("window certificate on [29, 31] s (numerical certificate")
    assert "proof" not in proved.basis  # the known functions of time are enclosed from a finer grid: not a proof
    j = proved.to_json()
    assert j["windows"][1] == {"transition": "T_y", "window": [29.0, 31.0], "inside_period": False, "certified": True,
                               "proved_violation": 0.04,
                               "reason": None, "window_optimum_violation": 0.05,
                               "window_optimum_solver_status": "solved"}
    unproved = replace(rep, windows=[{**window, "certified": False, "proved_violation": None}])
    assert unproved.feasible is None and unproved.basis is None


def test_feasibility_command_proves_case1_infeasible_with_windows(tmp_path, capsys):
    import json

    from heli2dof.cli import main

    assert main(["feasibility", "case1", "--skip-optimal", "--windows", "--out", str(tmp_path / "f")]) == 0
    out = capsys.readouterr().out
    assert "case1, for the scenario's true plant (nominal model times 1 + plant.uncertainty):" in out
    # the certified window reaches into the decay after T_y: it decides the full tube, not [T_x, T_y]
    assert ("full tube [0, 32.11] s (with the rise before T_x and the decay after T_y): feasible = False (window "
            "certificate on [29, 31] s (numerical certificate") in out
    assert ("prescribed period [10, 30] s: feasible = undecided (no certificate, and the optimal-control bound was "
            "skipped)") in out
    assert ("window [29, 31] s (T_y): every admissible input violates the constraint by more than 0.039") in out
    assert "window [28, 30] s (before T_y): no certificate" in out
    j = json.loads((tmp_path / "f" / "feasibility.json").read_text())
    assert j["feasible"] is False and [w["certified"] for w in j["windows"]] == [False, True, False]
    assert [w["inside_period"] for w in j["windows"]] == [False, False, True]
    assert j["periods"]["full_tube"]["feasible"] is False and j["periods"]["prescribed"]["feasible"] is None


def test_feasibility_command_says_undecided_and_why(tmp_path, capsys):
    from heli2dof.cli import main

    assert main(["feasibility", "case1", "--skip-optimal", "--windows", "--set", "duration=1",
                 "--out", str(tmp_path / "f")]) == 0
    out = capsys.readouterr().out
    assert "full tube [0, 1] s (with the rise before T_x and the decay after T_y): feasible = undecided" not in out
    assert "prescribed period: none" not in out
    assert ("full tube (with the rise before T_x and the decay after T_y): feasible = undecided (no certificate, and "
            "the optimal-control bound was skipped)") in out
    assert "note: no transition window [T - 1, T + 1] lies inside (0, duration)" in out
