"""Feasibility checks: feed-forward exactness, certificate soundness and a closed-form case,
and the optimal-control bound on a case whose optimum is known."""


import numpy as np
import pytest

from heli2dof import load_scenario
from heli2dof.analysis.feasibility import (
    acceleration_bounds, best_achievable, certificate, check, feedforward, reachable, true_intervals,
)
from heli2dof.analysis.interval_bounds import _cos_range
from heli2dof.model.plant import disturbance, plant_terms


def test_cos_range_exact():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        a = rng.uniform(-10, 10)
        b = a + rng.uniform(0, 7)
        lo, hi = _cos_range(a, b)
        x = np.linspace(a, b, 20001)
        assert lo <= np.cos(x).min() + 1e-12 and hi >= np.cos(x).max() - 1e-12
        assert lo >= np.cos(x).min() - 1e-3 and hi <= np.cos(x).max() + 1e-3


def test_true_intervals():
    t = np.arange(10.0)
    m = np.array([0, 1, 1, 0, 0, 1, 0, 0, 1, 1], bool)
    assert true_intervals(m, t) == [[1.0, 2.0], [5.0, 5.0], [8.0, 9.0]]


def test_feedforward_reproduces_reference_acceleration():
    sc = load_scenario("case1", ["duration=2"])
    ff = feedforward(sc, dt=0.05)
    p = sc.plant.true.vector()
    from heli2dof.analysis.feasibility import _reference_arrays

    xd = _reference_arrays(sc, ff["t"])
    for k in range(0, ff["t"].size, 7):
        b1, b2, n11, n12, n21, n22 = plant_terms(p, *xd[k, :4])
        d1, d2 = disturbance(ff["t"][k], 1.0, 0.0)
        u1, u2 = ff["u"][k]
        assert b1 + n11 * u1 + n12 * u2 + d1 == pytest.approx(xd[k, 4], abs=1e-9)
        assert b2 + n21 * u1 + n22 * u2 + d2 == pytest.approx(xd[k, 5], abs=1e-9)


def _random_admissible_run(sc, rng, T, dt=1e-4):
    """Simulate the true plant open loop under a random admissible input (bang-bang segments)."""
    p = sc.plant.true.vector()
    lo, hi = np.array(sc.plant.u_min), np.array(sc.plant.u_max)
    x = np.array([*sc.initial.x1, *sc.initial.x2], float)
    n = int(round(T / dt))
    traj = np.empty((n + 1, 2))
    traj[0] = x[:2]
    u = rng.uniform(lo, hi)
    for k in range(n):
        if rng.random() < 0.01:
            u = np.where(rng.random(2) < 0.7, np.where(rng.random(2) < 0.5, lo, hi), rng.uniform(lo, hi))

        def f(xx, tt):
            b1, b2, n11, n12, n21, n22 = plant_terms(p, *xx)
            d1, d2 = disturbance(tt, sc.disturbance.scale, sc.disturbance.phase)
            return np.array([xx[2], xx[3], b1 + n11 * u[0] + n12 * u[1] + d1, b2 + n21 * u[0] + n22 * u[1] + d2])

        t = k * dt
        k1 = f(x, t)
        k2 = f(x + dt / 2 * k1, t + dt / 2)
        k3 = f(x + dt / 2 * k2, t + dt / 2)
        k4 = f(x + dt * k3, t + dt)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        traj[k + 1] = x[:2]
    return traj


@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_reachable_intervals_contain_random_admissible_trajectories(case):
    sc = load_scenario(case)
    T = 0.5
    t, lo, hi, _ = reachable(sc, T, dt=1e-4)
    rng = np.random.default_rng(42)
    for _ in range(6):
        traj = _random_admissible_run(sc, rng, T)
        assert np.all(traj >= lo - 1e-9) and np.all(traj <= hi + 1e-9)


def test_acceleration_bounds_contain_sampled_accelerations():
    sc = load_scenario("case1")
    box = ((-0.5, 0.8), (-2.0, 3.0), (-4.0, 1.0))
    a1, a2 = acceleration_bounds(sc, *box)
    p = sc.plant.true.vector()
    rng = np.random.default_rng(1)
    for _ in range(20000):
        th, thd, psd = (rng.uniform(*b) for b in box)
        u = rng.uniform(sc.plant.u_min, sc.plant.u_max)
        b1, b2, n11, n12, n21, n22 = plant_terms(p, th, 0.0, thd, psd)
        d1, d2 = disturbance(rng.uniform(0, 100), 1.0, rng.uniform(0, 7))
        assert a1[0] <= b1 + n11 * u[0] + n12 * u[1] + d1 <= a1[1]
        assert a2[0] <= b2 + n21 * u[0] + n22 * u[1] + d2 <= a2[1]


def test_certificate_closed_form_double_integrator():
    """No gravity, damping, coupling or disturbance: each axis is x'' = (L/J) u, |u| <= 24.

    Yaw starts at rest with error -0.05 while x_d moves off at speed v; the reachable
    yaw is x0 + A t^2 / 2, so every input violates -Q_g = -0.09 at the root of
    x0 + A t^2/2 - psi_d(t) = -0.09, solved here independently.
    """
    sc = load_scenario("case2", [
        "plant.nominal.g_v=0", "plant.nominal.D_pp=0", "plant.nominal.D_yy=0", "plant.nominal.L_fd=0",
        "plant.nominal.L_df=0", "plant.nominal.l_a=0", "disturbance.scale=0",
        "constraint.Qf_b=0", "constraint.Qg_b=0",
    ])
    cert, reach = certificate(sc)
    assert cert is not None and cert["axis"] == "yaw"
    p = sc.plant.true
    A = p.L_dd / p.T_yy * 24.0
    from scipy.optimize import brentq

    from heli2dof.analysis.feasibility import _reference_arrays

    def gap(t):
        psi_d = _reference_arrays(sc, np.array([t]))[0, 1]
        return sc.initial.x1[1] + 0.5 * A * t * t - psi_d + 0.09

    t_star = brentq(gap, 1e-6, 0.2)
    assert cert["earliest_violation_time"] == pytest.approx(t_star, abs=1.5e-4)  # grid 1e-4


def test_certificate_agrees_with_simulated_case2_violation():
    sc = load_scenario("case2")
    cert, _ = certificate(sc)
    assert cert == {"earliest_violation_time": pytest.approx(0.0146, abs=2e-4), "axis": "yaw",
                    "earliest_in_period": pytest.approx(0.0146, abs=2e-4), "axis_in_period": "yaw"}


def test_no_certificate_without_saturation():
    sc = load_scenario("case2", ["plant.u_max=inf", "plant.u_min=-inf"])
    cert, reach = certificate(sc)
    assert cert is None and reach is None


def test_optimal_bound_known_optimum():
    """x_d = 0, constant bounds Q_f = 0.08, Q_g = 0.09, constrained throughout, no disturbance,
    start at the centre line z = -0.005 at rest. Holding z on the centre line is possible
    (constant input against gravity), and s >= max(z - Q_f, -Q_g - z) >= -(Q_f + Q_g)/2 at
    every node, so the optimum is s* = -0.085 exactly."""
    sc = load_scenario("case2", [
        "duration=2", "reference.amplitude=0", "reference.offset=0", "disturbance.scale=0",
        "constraint.Qf_b=0", "constraint.Qg_b=0", "constraint.T_y=2", "reference.T_y=2",
        "initial.x1=-0.005", "initial.x2=0",
    ])
    opt = best_achievable(sc, step=0.05)
    assert opt["solver_status"] == "solved"
    assert opt["violation"] == pytest.approx(-0.085, abs=1e-6)
    assert opt["violation_fine"] == pytest.approx(-0.085, abs=1e-4)
    assert np.all(np.abs(opt["u"]) <= 24 + 1e-6)


def test_optimal_bound_consistent_with_certificate():
    """Where the certificate proves infeasibility, the optimiser cannot find a margin."""
    sc = load_scenario("case2", ["duration=1", "constraint.T_y=1", "reference.T_y=1"])
    rep = check(sc, ocp_step=0.01)
    assert rep.certificate is not None
    assert rep.optimal["violation"] > 0 and rep.feasible is False
    # physics cannot beat the certificate: the optimal trajectory violates no later than it says
    assert rep.to_json()["best_achievable_violation"] > 0


@pytest.mark.parametrize("name", ["case1", "case1_applied", "case1_fair", "case1_tight", "case2", "case2_applied", "case2_fair",
                                  "case3", "case3_applied", "case3_fair", "quanser_case1_fair",
                                  "train"])
def test_feasibility_runs_on_every_shipped_scenario(name, tmp_path):
    from heli2dof import scenario as scenario_mod
    from heli2dof.cli import main

    assert name in scenario_mod.shipped()
    out = tmp_path / name
    assert main(["feasibility", name, "--set", "duration=2", "--ocp-step", "0.05", "--out", str(out)]) == 0
    import json

    j = json.loads((out / "feasibility.json").read_text())
    assert j["feasible"] in (True, False, None)
    assert j["basis"] is None or isinstance(j["basis"], str)
    text = (out / "feasibility.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
