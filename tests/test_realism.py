"""The rig-realism study on a short run: every step and seed runs, the report is complete."""

from pathlib import Path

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
