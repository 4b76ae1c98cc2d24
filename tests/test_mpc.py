"""The preview controller (controller.law = "mpc"): a known constrained optimum, a short run,
bad input, and IPOPT failures counted as fallbacks."""

import numpy as np
import pytest

from heli2dof import ScenarioError, load_scenario, override, simulate
from heli2dof.analysis.metrics import compute
from heli2dof.controllers.mpc import MPCController
from heli2dof.controllers.user import Observation
from heli2dof.sim.simulate import as_sampled


def _mpc(**keys):
    return as_sampled(override(load_scenario("case1_fair"), {"controller.law": "mpc", **keys}))


def _obs(sc, theta, psi):
    """The observation at t = 0 for a given initial angle (the reference's, at rest)."""
    from heli2dof.sim.stepper import Stepper

    st = Stepper(override(sc, {"initial.x1": [theta, psi], "initial.x2": [0.0, 0.0]}))
    return Observation(st.ctx)


def test_far_from_the_reference_the_optimal_first_move_is_at_the_saturation_bounds():
    """A known constrained optimum: 1 rad below the reference on pitch with heavy error weight, the
    best first input pushes pitch up as hard as the box allows (u1 = u_max on the pitch rotor)."""
    sc = _mpc(**{"mpc.horizon": 0.4, "mpc.step": 0.04, "duration": 1.0})
    c = MPCController(sc)
    obs = _obs(sc, 0.3 - 1.0, -1.0)
    c.reset(obs)
    u = c.step(obs)
    assert c.calls == 1 and c.fallbacks == 0
    # pitch torque L_ff u1 + L_fd u2 must be as large as possible: both at +24 V for the AERO's constants
    assert u[0] == pytest.approx(24.0, abs=1e-4)
    assert abs(u[1]) <= 24.0 + 1e-6


def test_constraint_satisfied_without_slack_where_it_can_be():
    sc = _mpc(**{"duration": 1.0})
    c = MPCController(sc)
    obs = _obs(sc, 0.3, -1.0)  # on the reference (x_d(0) = [0.3, -1])
    c.reset(obs)
    c.step(obs)
    assert c.slack == pytest.approx(0.0, abs=1e-6)


def test_short_run_end_to_end_with_solve_times():
    r = simulate(override(load_scenario("case1_fair"), {"controller.law": "mpc", "duration": 2.0}))
    m = compute(r)
    assert r.status == "completed" and r.scenario.loop.mode == "sampled"
    assert m["worst_tube_violation"] == [0.0, 0.0] and m["worst_violation"] is None  # 2 s: before T_x
    assert m["controller_time_mean"] > 0 and m["controller_time_max"] >= m["controller_time_mean"]
    assert len(r.controller_times) == 2.0 * r.scenario.mpc.rate  # one solve per MPC period
    # IPOPT's own time (without CasADi's evaluations) is a positive part of each whole solve
    assert all(0 < s < t for s, t in zip(r.controller_solver_times, r.controller_times))
    assert m["controller_time_p50"] <= m["controller_time_p99"] <= m["controller_time_max"]
    assert {"Dhat1", "mpc_slack"} <= set(r.names)


def test_ipopt_failures_fall_back_and_are_counted():
    r = simulate(override(load_scenario("case1_fair"), {"controller.law": "mpc", "duration": 0.5,
                                                         "mpc.max_iter": 1}))
    m = compute(r)
    assert r.status in ("completed", "barrier_singular", "out_of_range", "diverged")
    assert m["controller_fallbacks"] > 0 and r.controller_fallbacks == m["controller_fallbacks"]


@pytest.mark.parametrize("sets,key", [
    (["mpc.horizon=0"], "mpc.horizon"), (["mpc.step=-0.1"], "mpc.step"),
    (["mpc.horizon=0.02", "mpc.step=0.04"], "mpc.horizon"), (["mpc.rate=300"], "mpc.rate"),
    (["mpc.max_iter=0"], "mpc.max_iter"), (["mpc.w_error=-1"], "mpc.w_error"),
])
def test_bad_mpc_keys(sets, key):
    with pytest.raises(ScenarioError, match=f": {key}: "):
        load_scenario("case1_fair", ['controller.law="mpc"', *sets])


def test_beyond_document_on_a_short_run(tmp_path):
    from heli2dof.reports.beyond import write_beyond

    (tmp_path / "out" / "case1_fair" / "feasibility").mkdir(parents=True)
    (tmp_path / "out" / "case1_fair" / "feasibility" / "feasibility.json").write_text(
        '{"best_achievable_violation": -0.01}')
    res = write_beyond(tmp_path / "docs", tmp_path / "out", log=lambda s: None, scenarios=("case1_fair",),
                       base_overrides={"duration": 1.0}, realism_steps=("zoh_1khz",),
                       case1_variants=(("no gain margin", {"mpc.gain_margin": 0.0}),
                                       ("RTI at 500 Hz", {"mpc.method": "rti", "mpc.rate": 500.0})))
    text = (tmp_path / "docs" / "BEYOND.md").read_text()
    assert "### case1_fair" in text and "| mpc | completed" in text and "| mpc_rti | completed" in text and "-0.01 rad" in text
    assert set(res["table"]["case1_fair"]) == {"proposed", "mpc", "mpc_rti", "pid", "lqr"}
    assert [r["controller"] for r in res["realism"]] == ["mpc", "mpc_rti"]
    assert all(r["status"] == "completed" for r in res["realism"])
    assert len(res["variants"]) == 2 and "## What was tried on case 1" in text
    # the goals table: a row per (goal, MPC), each with a verdict; the 500 Hz row from the variant
    goals = [ln for ln in text.splitlines() if ln.startswith("| ") and ln.endswith("** |")]
    assert any("case1_fair: zero violation" in g and "| mpc_rti |" in g for g in goals)
    assert sum("real time at 50 Hz" in g for g in goals) == 2 and sum("at 500 Hz" in g for g in goals) == 1
    assert all(g.endswith(("**met** |", "**not met** |", "**on p99 only** |")) for g in goals)
    assert "- pid: `heli2dof run case1_fair --set 'duration=1.0' --set 'controller.law=\"pid\"' --set 'pid.kp=" in text
    assert "load average" in text
    assert "nan" not in (tmp_path / "out" / "beyond.json").read_text().lower()
