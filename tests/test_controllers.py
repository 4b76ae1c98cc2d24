"""Comparison controllers: ATVBLF derivatives and Lyapunov inequality, FLS basis, PID and
LQR laws, anti-windup, and every controller on every shipped scenario."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from heli2dof import load_scenario, scenario as scenario_mod
from heli2dof.controllers.atvblf import atvblf_cross, atvblf_value, atvblf_virtual_control
from heli2dof.controllers.backstepping import XC_ALPHA_M, XC_VARRHO, XC_W
from heli2dof.sim.loop import N_PLANT_STATE
from heli2dof.sim.simulate import evaluate

Y_X2 = 2
Y_VARRHO = N_PLANT_STATE + XC_VARRHO  # also the PID/LQR integrators
Y_W = N_PLANT_STATE + XC_W
from heli2dof.analysis.compare import run_all
from heli2dof.analysis.named_controllers import CONTROLLERS, configure
from heli2dof.controllers.linear import linearise, lqr_gain
from heli2dof.controllers.rl import has_policy
from heli2dof.model.plant import PAPER, plant_terms
from heli2dof.sim.simulate import initial_state, output_at

bounds = st.floats(0.02, 1.0)


@given(bounds, bounds, st.floats(-0.97, 0.97), st.sampled_from([1.0, 2.0]))
def test_atvblf_cross_is_dV1_dz(ka, kb, frac, p):
    z = frac * (kb if frac > 0 else ka)
    assume(abs(z) > 1e-3)
    margin = min(kb - z, z + ka)
    h = 1e-4 * min(margin, abs(z))  # V1 ~ z^2p near 0: the step must be small against |z| too
    fd = (atvblf_value(z + h, ka, kb, p) - atvblf_value(z - h, ka, kb, p)) / (2 * h)
    c = atvblf_cross(z, ka, kb, p)
    assert c == pytest.approx(fd, rel=1e-5, abs=1e-9)
    assert c * z >= 0


@given(st.floats(0, 30), st.floats(-0.95, 0.95), st.floats(-2, 2), st.floats(1, 40), st.sampled_from([1.0, 2.0]))
def test_atvblf_lyapunov_inequality(t, frac, e2, k1, p):
    """Along x2 = alpha + e2 with time-varying k_a, k_b: V1' <= -k1 z c + c e2 (the step the design rests on)."""
    ka = lambda s: 0.09 + 0.025 * math.sin(s)  # noqa: E731
    kb = lambda s: 0.08 + 0.02 * math.sin(s)  # noqa: E731
    dka, dkb = 0.025 * math.cos(t), 0.02 * math.cos(t)
    z = frac * (kb(t) if frac > 0 else ka(t))
    xd_dot = 0.7
    alpha = atvblf_virtual_control(z, ka(t), kb(t), dka, dkb, k1, 0.01, xd_dot)
    z_dot = alpha + e2 - xd_dot
    h = 1e-7
    v = lambda s: atvblf_value(z + z_dot * (s - t), ka(s), kb(s), p)  # noqa: E731
    # at z = 0 the central difference straddles the switch between k_b and k_a; V1' = 0 there
    assume(abs(z) > 1e-3)
    dv = (v(t + h) - v(t - h)) / (2 * h)
    c = atvblf_cross(z, ka(t), kb(t), p)
    assert dv <= -k1 * z * c + c * e2 + 1e-6 * (1 + abs(c))


IDEAL = ["plant.uncertainty.T_pp=0", "plant.uncertainty.T_yy=0", "plant.uncertainty.l_a=0",
         "plant.uncertainty.D_pp=0", "plant.uncertainty.D_yy=0", "plant.uncertainty.L_ff=0",
         "plant.uncertainty.L_fd=0", "plant.uncertainty.L_df=0", "plant.uncertainty.L_dd=0",
         "disturbance.scale=0", "plant.u_max=inf", "plant.u_min=-inf"]


def _state_near_reference(sc, t, seed):
    rng = np.random.default_rng(seed)
    y = initial_state(replace(sc, initial=replace(sc.initial, x1=(0.3, -0.5)))) if sc.controller.barrier == "atvblf" \
        else initial_state(sc)
    o = output_at(sc, t, y)
    y[:4] = [o["theta_d"] + 0.01, o["psi_d"] - 0.015, o["theta_d_dot"] + 0.1, o["psi_d_dot"] - 0.05]
    if sc.controller.law == "backstepping":
        y[Y_W:] = rng.normal(0, 0.3, y.size - Y_W)
        y[Y_VARRHO:Y_VARRHO + 2] += rng.normal(0, 0.3, 2)
    else:
        y[Y_VARRHO:Y_VARRHO + 2] = rng.normal(0, 0.01, 2)
    return y


def test_atvblf_control_law_cancels_its_cross_term():
    """Ideal plant: x2' = -dV1/dz - D_hat + alpha_M' - k2 e2 - M^-1 W^T H (the (45) analogue)."""
    sc = load_scenario("case2", IDEAL + ["controller.barrier=atvblf", "initial.x1=[0.3, -0.5]"])
    t = 12.0
    y = _state_near_reference(sc, t, 0)
    ev, dy, out = evaluate(sc, t, y)
    assert ev == 0
    o = output_at(sc, t, y)
    from heli2dof.controllers.approximators import rbf_basis

    x_in = np.array([o[k] for k in ("theta", "psi", "theta_dot", "psi_dot", "theta_d", "psi_d",
                                      "theta_d_dot", "psi_d_dot")])
    hv = np.empty(32)
    rbf_basis(x_in, sc.network.centres(), 16.0, hv)
    wh = y[Y_W:].reshape(-1, 2).T @ hv
    md = np.array(sc.observer.M_D)
    for i, ax in enumerate((1, 2)):
        c = atvblf_cross(o[f"e1{ax}"], o[f"Qg{ax}"], o[f"Qf{ax}"], 1.0)
        assert o[f"xi{ax}"] == pytest.approx(c)
        expect = -c - o[f"Dhat{ax}"] + dy[N_PLANT_STATE + XC_ALPHA_M + i] - sc.controller.k2[i] * o[f"e2{ax}"] - wh[i] / md[i]
        assert dy[Y_X2 + i] == pytest.approx(expect, rel=1e-9, abs=1e-9)


def test_pid_gives_the_designed_error_dynamics_on_the_ideal_plant():
    sc = load_scenario("case1_fair", IDEAL + ["controller.law=pid"])
    t = 20.0
    y = _state_near_reference(sc, t, 1)
    ev, dy, _ = evaluate(sc, t, y)
    o = output_at(sc, t, y)
    # gravity is fed forward; the rest of the drift B (damping, Coriolis) stays in the loop
    p = sc.plant.nominal
    b = plant_terms(p.vector(), *y[:4])[:2]
    ml2 = p.m_v * p.l_a ** 2
    drift = (b[0] + p.m_v * p.g_v * p.l_a * math.cos(y[0]) / (p.T_pp + ml2), b[1])
    for i, ax in enumerate((1, 2)):
        z = o[f"e1{ax}"]
        dz = (o["theta_dot"] - o["theta_d_dot"]) if i == 0 else (o["psi_dot"] - o["psi_d_dot"])
        xdd = o["theta_d_ddot"] if i == 0 else o["psi_d_ddot"]
        want = -sc.pid.kp[i] * z - sc.pid.ki[i] * y[Y_VARRHO + i] - sc.pid.kd[i] * dz + drift[i]
        assert dy[Y_X2 + i] - xdd == pytest.approx(want, rel=1e-9, abs=1e-9)
        assert dy[Y_VARRHO + i] == pytest.approx(z)  # unsaturated: integrating


def test_integrators_hold_while_saturated():
    sc = load_scenario("case1_fair", ["controller.law=pid", "plant.u_max=1", "plant.u_min=-1"])
    t = 10.0
    y = _state_near_reference(sc, t, 2)
    y[2] += 3.0
    ev, dy, out = evaluate(sc, t, y)
    o = output_at(sc, t, y)
    assert abs(o["u1"]) > 1 or abs(o["u2"]) > 1
    assert dy[Y_VARRHO] == 0.0 and dy[Y_VARRHO + 1] == 0.0


@pytest.mark.parametrize("theta0", [0.0, 0.3, -0.5])
def test_linearisation_matches_analytic_jacobian(theta0):
    p = PAPER
    A, B = linearise(p.vector(), theta0)
    ml2 = p.m_v * p.l_a ** 2
    jp, jy = p.T_pp + ml2, p.T_yy + ml2 * math.cos(theta0) ** 2
    want = np.zeros((4, 4))
    want[0, 2] = want[1, 3] = 1.0
    want[2, 0] = p.m_v * p.g_v * p.l_a * math.sin(theta0) / jp
    want[2, 2] = -p.D_pp / jp
    want[3, 3] = -p.D_yy / jy
    np.testing.assert_allclose(A, want, atol=1e-7)
    _, _, n11, n12, n21, n22 = plant_terms(p.vector(), theta0, 0, 0, 0)
    # control.linearize (forward differences, step 1e-8): round-off of ~1e-8 V-scaled terms
    np.testing.assert_allclose(B[2:], [[n11, n12], [n21, n22]], rtol=1e-6)
    np.testing.assert_allclose(B[:2], 0, atol=1e-12)


def test_lqr_gain_stabilises_the_linearised_model():
    sc = load_scenario("case1")
    q = sc.lqr
    K = lqr_gain(sc.plant.nominal.vector(), q.q_angle, q.q_rate, q.q_integral, q.r)
    A, B = linearise(sc.plant.nominal.vector())
    Aa = np.zeros((6, 6))
    Aa[:4, :4], Aa[4:, :2] = A, np.eye(2)
    Ba = np.vstack([B, np.zeros((2, 2))])
    assert K.shape == (2, 6)
    assert np.linalg.eigvals(Aa - Ba @ K).real.max() < 0


def test_registry_covers_the_issue():
    assert set(CONTROLLERS) == {"proposed", "fls", "atvblf", "atvblf_p2", "atvblf_wide", "atvblf_wide_p2",
                                "no_observer", "no_network", "no_barrier", "commanded", "applied", "pid", "lqr",
                                "pid_trained", "lqr_trained", "mpc", "mpc_rti", "smc", "smc_trained", "fls_scaled",
                                "rl"}
    sc = load_scenario("case1")
    assert configure(sc, "proposed") == sc
    assert configure(sc, "no_observer").controller.observer is False
    with pytest.raises(Exception, match="unknown controller"):
        configure(sc, "nonexistent")


@pytest.mark.parametrize("name", sorted(scenario_mod.shipped()))
def test_every_controller_on_every_shipped_scenario(name):
    sc = load_scenario(name, ["duration=0.3"])
    names = [c for c in CONTROLLERS if c != "mpc"]  # the MPC builds an NLP per run: tests/test_mpc.py
    if not has_policy(sc):  # the RL policy is trained per scenario: tests/test_rl.py
        names.remove("rl")
    rows = run_all(sc, names, log=lambda s: None)
    assert [r["controller"] for r in rows] == names
    for r in rows:
        assert r["status"] in ("completed", "barrier_singular", "out_of_range", "diverged", "infeasible_initial_condition")
        if r["result"] is not None:
            assert np.all(np.isfinite(r["result"].signals))
        else:
            assert r["controller"] in ("atvblf", "atvblf_p2") and "ATVBLF" in r["message"]


def test_barrier_free_controllers_keep_running_and_count_violations():
    sc = load_scenario("case2", ["duration=2"])
    rows = {r["controller"]: r for r in run_all(sc, ["proposed", "pid", "no_barrier"], log=lambda s: None)}
    assert rows["proposed"]["status"] == "barrier_singular"
    for name in ("pid", "no_barrier"):
        m = rows[name]["metrics"]
        assert rows[name]["status"] == "completed" and m["violation_steps"] > 0
        assert m["first_violation_time"] is not None and m["first_violation_time"] < 0.1


def test_shipped_tuned_gains_are_a_local_minimum():
    from heli2dof.analysis.tuning import MAX_BANDWIDTH, is_local_minimum, lqr_bandwidth, pid_gains, with_lqr, with_pid

    train = load_scenario("train")
    w = [math.sqrt(k / 3.0) for k in train.pid.kp]
    assert train.pid == pid_gains(w) and max(w) <= MAX_BANDWIDTH
    ok, base, worse = is_local_minimum(with_pid(train, w), "pid")
    assert ok, (base, worse)
    q = train.lqr
    ok, base, worse = is_local_minimum(with_lqr(train, [q.q_angle, q.q_rate, q.q_integral]), "lqr")
    assert ok, (base, worse)
    assert lqr_bandwidth(with_lqr(train, [q.q_angle, q.q_rate, q.q_integral])) <= MAX_BANDWIDTH


def test_shipped_sliding_mode_gains_come_from_the_procedure_and_are_a_local_minimum():
    from heli2dof.analysis.tuning import MAX_BANDWIDTH, is_local_minimum, smc_gains, with_smc

    train = load_scenario("train")
    w = list(train.smc.lam)
    # the shipped section is what the parametrisation gives for its poles: nothing pasted beside it
    assert train.smc == smc_gains(w, train) and max(w) <= MAX_BANDWIDTH
    for name in scenario_mod.shipped():
        assert load_scenario(name).smc == train.smc, name
    ok, base, worse = is_local_minimum(with_smc(train, w), "smc")
    assert ok, (base, worse)


def test_sliding_mode_gains_place_a_double_pole_inside_the_layer():
    from heli2dof.analysis.tuning import matched_smc, proposed_bandwidth, smc_gains
    from heli2dof.model.plant import DISTURBANCE_BOUND

    sc = load_scenario("case2_fair")
    g = matched_smc(sc)
    w = proposed_bandwidth(sc)
    for i in range(2):
        # inside the layer e'' = -lam e' - (k + eta/phi)(e' + lam e): poles -lam and -(k + eta/phi)
        assert g.lam[i] == w[i] and g.k[i] + g.eta[i] / g.phi[i] == pytest.approx(w[i], rel=1e-12)
        assert g.eta[i] == pytest.approx(DISTURBANCE_BOUND[i] * sc.disturbance.scale)
    half = replace(sc, disturbance=replace(sc.disturbance, scale=0.5))
    assert smc_gains(w, half).eta == pytest.approx((0.1, 0.15))
    assert smc_gains(w, replace(sc, disturbance=replace(sc.disturbance, scale=0.0))).eta == (0.0, 0.0)


def test_sliding_mode_command_is_the_formula():
    """The compiled law against a direct evaluation of s = e' + lam e, v = x_d'' - lam e' - k s - eta sat(s/phi),
    u = N(x)^-1 (v - B(x)) with the nominal (6)-(7), both inside and outside the boundary layer."""
    from heli2dof.controllers.linear import P_PLANT, smc_control, smc_parameters
    from heli2dof.model.plant import plant_terms

    sc = load_scenario("case1_fair")
    p = smc_parameters(sc)
    g = sc.smc
    pn = sc.plant.nominal
    rng = np.random.default_rng(3)
    for _ in range(50):
        th, ps, thd, psd = rng.uniform(-1, 1, 4)
        z, dz, xdd = rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.3, 0.3, 2), rng.uniform(-1, 1, 2)
        u1, u2, s1, s2 = smc_control(p[P_PLANT:], th, ps, thd, psd, z[0], z[1], dz[0], dz[1], xdd[0], xdd[1], p)
        s = dz + np.array(g.lam) * z
        v = xdd - np.array(g.lam) * dz - np.array(g.k) * s - np.array(g.eta) * np.clip(s / np.array(g.phi), -1, 1)
        # B and N written out from (6)-(7) here rather than through plant_terms
        ml2 = pn.m_v * pn.l_a ** 2
        jp, jy = pn.T_pp + ml2, pn.T_yy + ml2 * np.cos(th) ** 2
        B = np.array([(-pn.m_v * pn.g_v * pn.l_a * np.cos(th) - pn.D_pp * thd - ml2 * psd ** 2 * np.sin(th) * np.cos(th)) / jp,
                      (-pn.D_yy * psd + 2 * ml2 * thd * psd * np.sin(th) * np.cos(th)) / jy])
        N = np.array([[pn.L_ff / jp, pn.L_fd / jp], [pn.L_df / jy, pn.L_dd / jy]])
        u = np.linalg.solve(N, v - B)
        np.testing.assert_allclose([u1, u2], u, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose([s1, s2], s, rtol=1e-12, atol=1e-15)
        assert plant_terms(pn.vector(), th, ps, thd, psd)[0] == pytest.approx(B[0])


def test_sliding_mode_in_the_loop_records_its_formula():
    """The law as the loop runs it: the recorded command equals the formula on the recorded state."""
    from heli2dof import simulate

    sc = configure(load_scenario("case1_fair", ["duration=1"]), "smc")
    r = simulate(sc)
    assert r.status == "completed" and sc.controller.law == "smc"
    g = sc.smc
    z = np.column_stack([r["e11"], r["e12"]])
    dz = np.column_stack([r["theta_dot"] - r["theta_d_dot"], r["psi_dot"] - r["psi_d_dot"]])
    np.testing.assert_allclose(np.column_stack([r["s1"], r["s2"]]), dz + np.array(g.lam) * z, rtol=1e-9, atol=1e-12)
    from heli2dof.controllers.linear import P_PLANT, smc_control, smc_parameters

    p = smc_parameters(sc)
    for i in range(0, r.t.size, 7):
        u = smc_control(p[P_PLANT:], r["theta"][i], r["psi"][i], r["theta_dot"][i], r["psi_dot"][i], z[i, 0], z[i, 1],
                        dz[i, 0], dz[i, 1], r["theta_d_ddot"][i], r["psi_d_ddot"][i], p)[:2]
        np.testing.assert_allclose([r["u1"][i], r["u2"][i]], u, rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_tuning_procedure_reproduces_the_shipped_gains():
    from heli2dof.analysis.tuning import tune

    r = tune(log=lambda s: None)
    sc = load_scenario("case1")
    np.testing.assert_allclose([*r["pid"].kp, *r["pid"].ki, *r["pid"].kd], [*sc.pid.kp, *sc.pid.ki, *sc.pid.kd],
                               rtol=1e-3)
    np.testing.assert_allclose([r["lqr"].q_angle, r["lqr"].q_rate, r["lqr"].q_integral],
                               [sc.lqr.q_angle, sc.lqr.q_rate, sc.lqr.q_integral], rtol=1e-3)
    np.testing.assert_allclose([*r["smc"].lam, *r["smc"].phi], [*sc.smc.lam, *sc.smc.phi], rtol=1e-3)


def test_better_rule():
    from heli2dof.analysis.rules import better

    assert better([1.0, 1.0], [2.0, 2.0]) == "both"
    assert better([1.0, 1.0], [1.02, 1.02]) == "neither"  # within 5 %
    assert better([1.0, 3.0], [2.0, 2.0]) == "mixed"
    assert better(None, [1.0, 1.0]) == "n/a"


def test_compare_command_writes_table_and_figure(tmp_path, capsys):
    import csv

    from heli2dof.cli import main

    out = tmp_path / "c"
    assert main(["compare", "case1", "--controllers", "proposed,atvblf,pid", "--set", "duration=1",
                 "--out", str(out)]) == 0
    rows = list(csv.DictReader(open(out / "comparison.csv")))
    assert [r["controller"] for r in rows] == ["proposed", "atvblf", "pid"]
    assert rows[1]["status"] == "infeasible_initial_condition"
    for col in ("iae_pitch", "ise_yaw", "itae_pitch", "rmse_yaw", "max_abs_error_constrained_pitch", "violation_steps",
                "settling_time_yaw", "saturation_fraction_pitch", "control_energy_yaw", "total_variation_u_pitch"):
        assert col in rows[0]
    assert (out / "tracking.png").stat().st_size > 0 and "| pid |" in (out / "comparison.md").read_text()
    assert main(["compare", "case1", "--controllers", "proposed,nonexistent"]) == 2
    assert "unknown controller" in capsys.readouterr().err


def test_comparison_document_short(tmp_path):
    import re
    from pathlib import Path

    from heli2dof.reports.comparison import write_comparison

    res = write_comparison(tmp_path / "docs", tmp_path / "out", log=lambda s: None, overrides=["duration=1"])
    doc = (tmp_path / "docs" / "COMPARISON.md").read_text()
    assert "## Verdicts on the paper's claims" in doc and doc.count("| Fig. 6") >= 5 and doc.count("| Fig. 7") >= 6
    # every controller of the dominance study ran on every draw, and the paired tests are reported with n
    from heli2dof.analysis.rules import DOMINANCE_DRAWS
    from heli2dof import load_scenario
    from heli2dof.controllers.rl import has_policy
    from heli2dof.reports.comparison import BASELINES

    for c in res["cases"]:
        st_ = res[f"dominance_{c}"]
        # the learned baseline runs where a policy was shipped for the case, and is listed as not run elsewhere
        learned = {"rl"} if has_policy(load_scenario(c)) else set()
        assert st_["no_policy"] == ([] if learned else ["rl"])
        assert all(len(v) == DOMINANCE_DRAWS for v in st_["per"].values())
        assert set(st_["per"]) == set(BASELINES) | learned
        assert set(st_["versus"]) == set(BASELINES[1:]) | learned and "smc" in st_["versus"]
        block = doc.split("## Safety metrics")[1].split(f"### {c}\n")[1].split("###")[0]
        assert ("| rl | no policy |" in block) != bool(learned) and "| proposed | 9 |" in block
        assert len({d["scenario"].disturbance.phase for d in st_["draws"]}) == DOMINANCE_DRAWS
    assert "| rl | no policy |" in doc.split("## Case 1 as printed, every controller")[1]
    assert f"## Dominance over {DOMINANCE_DRAWS} draws" in doc and "discordant, p = " in doc and "of 8, median ratio " in doc
    # the module paths and files the document names exist (no stale heli2dof.comparison_report and the like)
    import importlib

    for dotted in set(re.findall(r"`(heli2dof(?:\.[a-z_]+)+)`", doc)):
        parts = dotted.split(".")
        for i in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except ModuleNotFoundError:
                continue
            for attr in parts[i:]:
                obj = getattr(obj, attr)
            break
        else:
            raise AssertionError(dotted)
    root = Path(__file__).resolve().parents[1]
    for path in set(re.findall(r"`((?:heli2dof|tests)/[A-Za-z0-9_/]+\.py)", doc)):
        full = root / ("src/" + path if path.startswith("heli2dof/") else path)
        assert full.is_file(), path
    assert all(v in ("confirmed", "refuted", "undecided", "untestable", "see the grid") for _, v, _ in res["fig6"] + res["fig7"])
    for k in ("C1-C5", "INERT", "FIG7", "BASELINE", "FIG6_WINDOW", "FIG7_INERT", "DOMINANCE_RUNS", "SMC", "FLS_SCALED"):
        assert k in doc or k == "C1-C5"
    assert "heli2dof/analysis/rules.py" in doc
    # the safety metrics of every compared controller per case, over the printed start and the draws (a worst half)
    assert "## Safety metrics" in doc and "| controller | runs | stopped | failure rate (violation or stop) |" in doc
    n = 1 + DOMINANCE_DRAWS
    safety = [ln for ln in doc.split("## Safety metrics")[1].splitlines()
              if ln.startswith((f"| pid | {n} |", f"| lqr_trained | {n} |"))]
    assert len(safety) == 2 * len(res["cases"]) and all(not ln.endswith("| - |") for ln in safety)

    for ref in re.findall(r"\]\((figures/[^)]+)\)", doc):
        assert (tmp_path / "docs" / ref).is_file(), ref


def test_fls_scale_is_the_basis_norm_ratio_along_the_reference():
    from heli2dof.analysis.named_controllers import fls_scale
    from heli2dof.controllers.approximators import fls_basis, fls_width, grid_centres, rbf_basis
    from heli2dof.model.reference import reference

    sc = load_scenario("case1_fair", ["duration=4"])
    n = sc.network
    c_rbf, c_fls = n.centres(), grid_centres(2, n.centre_min, n.centre_max)
    var = 2.0 * fls_width(2, n.centre_min, n.centre_max) ** 2
    h, xi = np.empty(c_rbf.shape[0]), np.empty(c_fls.shape[0])
    a = b = 0.0
    for t in np.arange(0.0, 4.0 + 1e-12, 0.01):
        th, ps, thd, psd, _, _ = reference(float(t), sc.reference.vector())
        x = np.array([th, ps, thd, psd, th, ps, thd, psd])
        rbf_basis(x, c_rbf, n.variance, h)
        fls_basis(x, c_fls, var, xi)
        a += h @ h
        b += xi @ xi
    c = fls_scale(sc)
    assert c == pytest.approx(a / b, rel=1e-12) and c > 100
    v = configure(sc, "fls_scaled")
    # the quasi-static added gain |basis|^2 / sigma_W and the adaptation rate Lambda_W sigma_W are the RBF's
    assert v.controller.basis == "fls" and v.network.nodes == 256
    assert v.network.sigma == pytest.approx(n.sigma / c) and v.network.gain == pytest.approx(n.gain * c)
    assert v.network.gain * v.network.sigma == pytest.approx(n.gain * n.sigma)


def test_scaled_fls_learns_where_the_unscaled_one_is_inert():
    from heli2dof.analysis.rules import is_inert

    sc = load_scenario("case1_fair", ["duration=5", "network.sigma=0.02", "network.gain=1500"])
    rows = {r["controller"]: r["metrics"] for r in run_all(sc, ["fls", "fls_scaled", "no_network"], log=lambda s: None)}
    assert is_inert(rows["fls"]["iae"], rows["no_network"]["iae"])
    assert not is_inert(rows["fls_scaled"]["iae"], rows["no_network"]["iae"])


def test_sliding_mode_section_rejects_bad_gains(capsys):
    from heli2dof.cli import main

    for bad in ("smc.phi=0", "smc.lam=-1", "smc.eta=-0.1", "smc.k=nan"):
        assert main(["run", "case1_fair", "--set", 'controller.law="smc"', "--set", bad, "--out", "/nonexistent/x"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and bad.split("=")[0] in err and "Traceback" not in err
