"""The safe RL baseline ``rl`` in COMPARISON.md's and ROBUSTNESS.md's tables: it runs where a policy
was shipped for the scenario, under the baselines' rules, and is a "no policy" row elsewhere; every
controller's safety row (stopped runs, failure rate, violating samples, RMSE, worst-case RMSE) is
the hand computation on its runs."""

from __future__ import annotations

import numpy as np
import pytest

from heli2dof import load_scenario, override
from heli2dof.reports import comparison, comparison_runs
from heli2dof.reports.safety import HEAD, NO_POLICY

SHORT = {"duration": 9.0}  # past the policy's stop on case1_fair (out of the rig's range at 8.0 s)


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _hand_row(runs: list[dict]) -> list[str]:
    """The safety row of ``runs`` computed here from the definitions, not by heli2dof's functions."""
    stopped = [m["status"] != "completed" for m in runs]
    violated = [m["worst_violation"] is not None and max(m["worst_violation"]) > 0 for m in runs]
    fails = [a or b for a, b in zip(stopped, violated)]
    steps = np.array([m["violation_steps"] for m in runs], dtype=float)
    rmse = np.array([m["rmse"] for m in runs])
    half = len(runs) // 2
    worst = np.sort(rmse, axis=0)[len(runs) - half:].mean(axis=0) if half else None
    f3 = lambda v: " / ".join(f"{x:.3g}" for x in v)  # noqa: E731
    return [str(len(runs)), str(sum(stopped)), f"{sum(fails) / len(runs):.2f}", f"{steps.mean():.4g}, {steps.std():.4g}",
            f3(rmse.mean(axis=0)), "-" if worst is None else f3(worst)]


@pytest.fixture(scope="module")
def study():
    """The baseline rows and the dominance study of the comparison, on a short case1_fair (a policy) and
    case2_fair (none), every compared controller but the slow optimisers' kin kept."""
    names = ("proposed", "pid", "rl")
    res = {"cases": ["case1_fair", "case2_fair"]}
    for c in res["cases"]:
        sc = override(load_scenario(c), SHORT)
        res[f"baseline_{c}"] = comparison_runs.run_rows(sc, names)
        res[f"dominance_{c}"] = comparison_runs.dominance_study(sc, names, log=lambda s: None)
    return res


def test_rl_runs_where_a_policy_exists_and_is_a_no_policy_row_elsewhere(study):
    rl1 = comparison_runs._row(study["baseline_case1_fair"], "rl")
    rl2 = comparison_runs._row(study["baseline_case2_fair"], "rl")
    assert rl1["result"] is not None and rl1["status"] == "out_of_range"  # the shipped policy's known stop
    assert rl2["status"] == NO_POLICY and rl2["metrics"] is None
    assert [r["controller"] for r in study["baseline_case2_fair"]] == ["proposed", "pid", "rl"]  # kept, in order
    assert study["dominance_case2_fair"]["no_policy"] == ["rl"] and "rl" not in study["dominance_case2_fair"]["per"]
    per = study["dominance_case1_fair"]["per"]["rl"]
    assert len(per) == 8 and all(x["all_metrics"] is not None for x in per)
    assert "rl" in study["dominance_case1_fair"]["versus"]
    # the single-run verdicts name it: compared where it ran, "cannot compare" with the reason elsewhere
    v2 = dict((n, (o, e)) for n, o, e in comparison_runs.baseline_verdicts(study["baseline_case2_fair"]))
    assert v2["rl"] == ("cannot compare", NO_POLICY)
    assert "rl" in dict((n, o) for n, o, _ in comparison_runs.baseline_verdicts(study["baseline_case1_fair"]))
    table = comparison.markdown_table(study["baseline_case2_fair"])
    assert "| rl | no policy |" in table


def test_safety_rows_equal_the_hand_computation_on_the_runs(study, monkeypatch):
    monkeypatch.setattr(comparison, "COMPARED", ("proposed", "pid", "rl"))
    lines = comparison.safety_section(study)
    text = "\n".join(lines)
    assert "### case1_fair" in text and "### case2_fair" in text and "failure rate (violation or stop)" in text
    for case in study["cases"]:
        block = text.split(f"### {case}")[1].split("###")[0]
        rows = {(_cells(x)[0]): _cells(x)[1:] for x in block.splitlines() if x.startswith("| ") and "---" not in x}
        assert rows["controller"] == list(HEAD)
        for name in ("proposed", "pid", "rl"):
            base = comparison_runs._row(study[f"baseline_{case}"], name)
            if base["status"] == NO_POLICY:
                assert rows[name] == [NO_POLICY] + ["-"] * (len(HEAD) - 1)
                continue
            runs = [base["metrics"]] + [x["all_metrics"] for x in study[f"dominance_{case}"]["per"][name]]
            assert rows[name] == _hand_row(runs), (case, name)
    rl_runs = [comparison_runs._row(study["baseline_case1_fair"], "rl")["metrics"]]
    rl_runs += [x["all_metrics"] for x in study["dominance_case1_fair"]["per"]["rl"]]
    assert all(m["status"] != "completed" for m in rl_runs)  # every rl run stops: failure rate 1, not 0
    rl_row = [x for x in text.split("### case1_fair")[1].splitlines() if x.startswith("| rl |")][0]
    assert _cells(rl_row)[1:4] == ["9", "9", "1.00"]


def test_rmse_of_the_printed_start_is_the_root_mean_square_of_its_recorded_errors(study):
    r = comparison_runs._row(study["baseline_case1_fair"], "rl")
    res, m = r["result"], r["metrics"]
    for i, col in enumerate(("e11", "e12")):
        assert m["rmse"][i] == pytest.approx(float(np.sqrt(np.mean(res[col] ** 2))), rel=1e-2)
