"""The rig-realism study on a short run: every step and seed runs, the report is complete."""

from pathlib import Path

import math

import pytest

from heli2dof.analysis import realism
from heli2dof.reports.realism import write_realism


def test_ladder_is_cumulative():
    keys = realism.ladder_overrides("rate_500")
    assert keys["loop.rate"] == 500.0 and keys["actuator.time_constant"] == [0.15, 0.15]
    assert realism.ladder_overrides("ideal") == {}
    assert "sensor.noise_std" not in realism.ladder_overrides("velocity")
    top = realism.ladder_overrides(realism.LADDER[-1][0])
    assert top["plant.thrust"] == "quadratic" and top["plant.dead_zone"] == [2.0, 2.0] and top["loop.rate"] == 500.0
    assert "plant.dead_zone" not in realism.ladder_overrides("thrust")


def test_first_lost_finds_the_first_failing_step():
    rows = [{"case": "c", "controller": "p", "step": s, "claims": {k: "holds" for k in realism.CLAIMS}}
            for s, _, _ in realism.LADDER]
    assert realism.first_lost(rows, "c", "p") is None
    rows[1]["claims"]["C1"] = "n/a"  # a claim that does not apply is not lost
    assert realism.first_lost(rows, "c", "p") is None
    rows[3]["claims"]["C2"] = "fails"
    rows[5]["claims"]["C1"] = "undecided"
    assert realism.first_lost(rows, "c", "p") == realism.LADDER[3][0]


def test_short_study_writes_every_row_and_the_report(tmp_path: Path):
    res = write_realism(tmp_path / "docs", tmp_path / "out", log=lambda s: None, cases=("case1_fair",),
                        controllers=("pid",), base_overrides={"duration": 1.0})
    noisy = [s for s, _, _ in realism.LADDER if "sensor.noise_std" in realism.ladder_overrides(s)]
    assert len(res["rows"]) == len(realism.LADDER) - len(noisy) + len(noisy) * len(realism.SEEDS)
    assert len(res["lags"]) == len(realism.LAGS) * len(realism.SEEDS)
    assert {r["step"] for r in res["diagnostics"]} >= {realism.QUANTISATION_STEP}
    text = (tmp_path / "docs" / "REALISM.md").read_text()
    assert "## Where each controller first loses a claim" in text and "| case1_fair |" in text
    assert (tmp_path / "docs" / "figures" / "realism_ladder.png").stat().st_size > 1000
    csv_lines = (tmp_path / "out" / "realism.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + len(res["rows"]) + len(res["lags"]) + len(res["diagnostics"])
    assert "nan" not in (tmp_path / "out" / "realism.csv").read_text().lower()


@pytest.mark.parametrize("controller,step,seed", [("pid", "noise", 3), ("lqr", "encoders", 0),
                                                  ("proposed", "zoh_1khz", 0)])
def test_printed_rerun_command_reproduces_the_row_exactly(tmp_path, controller, step, seed):
    """REALISM.md's rerun command for a row (the controller's --set, PID/LQR with their matched
    gains, then the step's and the seed) gives that row's metrics to the last digit."""
    import json
    import shlex

    from heli2dof.analysis.named_controllers import configure
    from heli2dof.cli import main
    from heli2dof.scenario import load, override

    base = {"duration": 1.0}
    keys = realism.ladder_overrides(step)
    sc = override(configure(override(load("case1_fair"), base), controller), keys)
    row = realism._row(sc, seed, {})
    args = realism.rerun_arguments("case1_fair", controller, keys, seed, base)
    out = tmp_path / "again"
    assert main(["run", *shlex.split(args), "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    for k in ("status", "iae", "worst_violation", "final_max_abs_error", "max_abs_u", "total_variation_u"):
        assert m[k] == row[k], (k, m[k], row[k])


def test_controller_law_alone_is_not_the_matched_pid():
    """Why the commands carry the gains: --set controller.law="pid" gives the trained gains."""
    from heli2dof.scenario import load

    keys = realism.controller_overrides(load("case1_fair"), "pid")
    assert keys["controller.law"] == "pid" and any(k.startswith("pid.") for k in keys)


def _fake_row(status, iae, met, wv):
    return {"status": status, "event_time": None if status == "completed" else 5.7, "constraint_met": met,
            "first_violation_time": None, "worst_violation": wv, "iae": [iae, iae],
            "final_max_abs_error": [0.001, 0.001], "saturation_fraction": [0.1, 0.1], "max_abs_u": [10.0, 10.0],
            "total_variation_u": [100.0, 100.0], "claims": {"C1": "holds", "C2": "holds", "C3": "holds"}}


def test_a_stopped_run_is_a_failure_in_the_tables_never_a_good_score():
    from heli2dof.reports.realism import HEAD, _cells

    sel = [_fake_row("completed", 1.0, True, [0.0, 0.0]), _fake_row("barrier_singular", 0.01, None, None)]
    cells = dict(zip(HEAD, _cells(sel)))
    assert cells["IAE (pitch + yaw), completed runs"] == "2 (1/2 stopped, not included)"  # not the 0.02 of the stop
    assert "undecided 1/2" in cells["constraint in [T_x, T_y)"] and "met 1/2" in cells["constraint in [T_x, T_y)"]
    only_stopped = dict(zip(HEAD, _cells([_fake_row("barrier_singular", 0.01, None, None)])))
    assert only_stopped["IAE (pitch + yaw), completed runs"] == "stopped"
    assert only_stopped["worst violation in [T_x, T_y) (rad)"] == "-"  # never drawn as a zero violation


def test_beyond_marks_a_stopped_runs_scores():
    from heli2dof.reports.beyond import HEAD, _cells

    r = {"status": "barrier_singular", "event_time": 4.51, "constraint_met": None, "worst_violation": None,
         "worst_tube_violation": [0.0, 0.0], "iae": [0.1, 0.1], "final_max_abs_error": [0.1, 0.1],
         "saturation_fraction": [0.5, 0.5], "controller_time_mean": None, "controller_time_max": None,
         "controller_fallbacks": None}
    cells = dict(zip(HEAD[1:], _cells(r)))
    assert cells["constraint met in [T_x, T_y)"] == "undecided"
    assert cells["IAE (pitch / yaw)"].endswith(", stopped)")


def test_figures_draw_a_stopped_run_as_a_failure_not_as_zero_violation():
    from heli2dof.reports.realism import lag_series, ladder_series

    lags = []
    for lag in realism.LAGS:
        stopped = lag >= 0.1  # the barrier controller stops at the large lags, with no violation before
        lags.append({**_fake_row("barrier_singular" if stopped else "completed", 0.01 if stopped else 1.0,
                                 None if stopped else True, None if stopped else [0.0, 0.0]),
                     "case": "c", "controller": "proposed", "lag": lag})
    wv, failed = lag_series({"lags": lags}, "c", "proposed")
    assert failed == [lag for lag in realism.LAGS if lag >= 0.1]
    assert all(math.isnan(v) for v, lag in zip(wv, realism.LAGS) if lag >= 0.1)  # not drawn at 0
    rows = [{**_fake_row("barrier_singular", 0.01, None, None), "case": "c", "controller": "proposed", "step": s}
            for s, _, _ in realism.LADDER]
    y, lo, hi, failed = ladder_series({"rows": rows}, "c", "proposed")
    assert failed == list(range(len(realism.LADDER))) and all(math.isnan(v) for v in y)
