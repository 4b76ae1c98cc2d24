"""REPRODUCTION.md's feasibility text (generator): both periods with their bases, the plant named, the
optimal-control value called achievable, and the tight variants' section."""

from dataclasses import replace

from heli2dof import load_scenario
from heli2dof.analysis.feasibility import check
from heli2dof.reports.reproduction import _feasibility_text, _tight_section


def _opt(v, period=None, t=30.18):
    return {"violation": v, "violation_fine": v, "solver_status": "solved", "step": 0.02, "horizon": 32.1,
            "worst_time": t, "worst_axis": "pitch", "period": period}


def _case1_json():
    rep = check(load_scenario("case1"), skip_optimal=True)
    window = {"transition": "T_y", "window": [29.0, 31.0], "inside_period": False, "certified": True,
              "proved_violation": 0.0398, "reason": "convexity test",
              "window_optimum": {"violation": 0.052, "solver_status": "solved"}}
    return replace(rep, windows=[window], optimal=_opt(0.052), optimal_period=_opt(-0.02, [10.0, 30.0], 10.0),
                   optimal_skipped=False).to_json()


def test_feasibility_text_gives_both_periods_with_their_bases_for_a_named_plant():
    text = "\n".join(_feasibility_text(_case1_json()))
    assert "- Plant: the scenario's true plant (nominal model times 1 + plant.uncertainty)" in text
    assert ("- Prescribed period [10, 30] s: feasible = **True** (optimal control over [10, 30] s only (numerical "
            "evidence)).") in text
    assert ("feasible = **False** (window certificate on [29, 31] s (numerical certificate") in text
    assert "the rise of omega before T_x and its decay after T_y included" in text
    assert "an upper bound on the best achievable; only a certificate bounds it from below" in text
    assert "lower bound for every controller" not in text and "(proof)" not in text


def test_tight_section_lists_the_rule_the_variant_and_why_other_cases_have_none():
    j = _case1_json()
    claims = {k: {"verdict": "undecided", "evidence": "stopped"} for k in ("C1", "C2", "C3", "C4", "C5")}
    tight = [{"case": "case1", "name": "case1_tight", "changes": ["constraint decay mu_2 0.7 -> 0.35 (rule 4)"],
              "claims": claims, "feasibility": j,
              "metrics": {"status": "barrier_singular", "first_violation_time": 9.844, "violation_axis": "yaw"}},
             {"case": "case2", "name": "case2_tight", "no_period": False},
             {"case": "case3", "name": "case3_tight", "no_period": True}]
    text = "\n".join(_tight_section(tight, rel=str))
    assert "### case1_tight" in text and "- constraint decay mu_2 0.7 -> 0.35 (rule 4)" in text
    assert "`heli2dof feasibility case1_tight`" in text and "Prescribed period [10, 30] s" in text
    assert "the barrier's domain left at t = 9.844 s (yaw)" in text
    assert "- case2: the rule gives no tight variant (no mu_2 of the ladder keeps the margin" in text
    assert "- case3: the rule gives no tight variant (no prescribed period: T_x = T_y)" in text


def test_window_section_says_the_case1_certificate_is_about_the_decay_not_the_period():
    from heli2dof.reports.reproduction import windows_section

    j = _case1_json()
    j["nominal"] = {k: v for k, v in j.items() if k != "scenario"} | {"plant": "the nominal plant (no uncertainty)"}

    def w(name, a, b, cert, opt, inside):
        return {"transition": name, "window": [a, b], "inside_period": inside, "certified": cert,
                "proved_violation": 0.0398 if cert else None, "xdd_max": [10.9, 5.57], "authority": [4.28, 7.55],
                "tube_width_min": 0.125, "window_optimum": {"violation": opt, "solver_status": "solved"},
                "axes": {"pitch": {"margin": -0.1}, "yaw": {"margin": -0.06}}}

    wins = [w("T_x", 9, 11, False, -0.006, False), w("T_y", 29, 31, True, 0.052, False),
            w("before T_y", 28, 30, False, -0.0298, True)]
    c1 = {"name": "case1", "theory": {"windows": wins}, "feasibility": j, "T_y": 30.0, "mu_2": 0.7,
          "tight_name": "case1_tight", "tight_mu_2": 0.35, "nominal_windows": [w("T_y", 29, 31, True, 0.029, False)],
          "nominal_run": {"status": "barrier_singular", "event_time": 4.64}}
    text = "\n".join(windows_section([c1]))
    assert "| case1 | before T_y | [28, 30] | yes | no | - |" in text
    assert "That window reaches past T_y = 30 s into the decay of omega (mu_2 = 0.7)" in text
    assert "The window [28, 30] s, which ends at T_y, is not certified, and its optimum is -0.0298 rad" in text
    assert "Over the prescribed period the verdict is feasible = **True**" in text
    assert "no controller that keeps the barrier finite" in text and "physics rules out" not in text
    assert "`case1_tight` (mu_2 = 0.35" in text
    assert "**The nominal plant**" in text and "status barrier_singular at t = 4.64 s" in text
    assert "numerical certificate, not a proof" in text and "(proof)" not in text
