"""Every CLI command end to end on shortened durations, exit codes and result files."""

import csv
import json
import math
import re
import subprocess
import sys

import pytest

from heli2dof.cli import main

REQUIRED_COLUMNS = ["t", "theta", "psi", "theta_d", "psi_d", "e11", "e12", "u1", "u2", "su1", "su2", "omega"]
REQUIRED_METRICS = ["status", "end_time", "first_violation_time", "violation_axis", "max_abs_error",
                    "max_abs_error_constrained", "rmse", "final_max_abs_error", "saturation_fraction",
                    "max_abs_u", "control_energy"]


def test_list(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    names = [line.split()[0] for line in out.splitlines()]
    assert names == ["aero2_case1_fair", "aero2_case3_fair", "case1", "case1_applied", "case1_fair", "case1_tight",
                     "case2", "case2_applied", "case2_fair",
                     "case3", "case3_applied", "case3_fair", "quanser_case1_fair", "train"]


def _check_run_dir(d):
    for f in ("trajectory.csv", "metrics.json", "scenario.toml", "figure.png", "figure.pdf"):
        assert (d / f).stat().st_size > 0, f
    with open(d / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:len(REQUIRED_COLUMNS)] == REQUIRED_COLUMNS
    values = [float(v) for row in rows[1:] for v in row]
    assert values and all(math.isfinite(v) for v in values)
    text = (d / "metrics.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    m = json.loads(text)
    for k in REQUIRED_METRICS:
        assert k in m, k
    return m, rows


def test_run_writes_files_and_rerunnable_scenario(tmp_path, capsys):
    out = tmp_path / "c3"
    assert main(["run", "case3", "--out", str(out), "--set", "duration=0.5",
                 "--set", "controller.do_input=applied"]) == 0
    m, rows = _check_run_dir(out)
    assert m["status"] in ("completed", "barrier_singular", "out_of_range", "diverged")
    assert m["max_abs_error_constrained"] is None  # T_x = T_y = 0: the window is empty
    # the written scenario re-runs to the same trajectory
    out2 = tmp_path / "again"
    assert main(["run", str(out / "scenario.toml"), "--out", str(out2)]) == 0
    assert (out2 / "trajectory.csv").read_text() == (out / "trajectory.csv").read_text()
    assert "case3: " in capsys.readouterr().out


def test_run_constraint_violated_exits_zero_with_partial_results(tmp_path):
    out = tmp_path / "c2"
    assert main(["run", "case2", "--out", str(out), "--set", "duration=1"]) == 0
    m, rows = _check_run_dir(out)
    assert m["status"] == "barrier_singular"
    assert m["violation_axis"] in ("pitch", "yaw") and m["first_violation_time"] > 0
    assert float(rows[-1][0]) < m["first_violation_time"]


def test_bad_input_exit_code_and_stderr(tmp_path, capsys):
    assert main(["run", "case1", "--set", "controller.k1=-3", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "controller.k1" in err and "> 0" in err
    assert not (tmp_path / "x").exists()
    assert main(["run", "nope"]) == 2
    assert "unknown scenario" in capsys.readouterr().err
    # infeasible initial condition: constrained from t = 0 with an initial error of 0.2 rad
    assert main(["run", "case2", "--set", "initial.x1=[0.5, -0.55]", "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err
    assert "initial pitch error" in err and "outside the barrier's domain" in err


def test_module_entry_point(tmp_path):
    r = subprocess.run([sys.executable, "-m", "heli2dof", "run", "case1", "--set", "duration=0.2",
                        "--out", str(tmp_path / "m")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # no progress bar when output is not a terminal
    r = subprocess.run([sys.executable, "-m", "heli2dof", "run", "case1", "--set", "dt=-1"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "dt: must be finite and > 0" in r.stderr


def test_reproduce_short(tmp_path):
    out, docs = tmp_path / "rep", tmp_path / "docs"
    assert main(["reproduce", "--out", str(out), "--docs", str(docs), "--set", "duration=0.5"]) == 0
    assert (out / "fig2_time_shift.png").stat().st_size > 0
    for case in ("case1", "case2", "case3"):
        for run in (case, f"{case}_applied", f"{case}_fair"):
            _check_run_dir(out / run)
        assert json.loads((out / case / "feasibility" / "feasibility.json").read_text())["scenario"] == case
    _check_run_dir(out / "case1_tight")  # the tight variant is run and judged too
    assert json.loads((out / "case1_tight" / "feasibility" / "feasibility.json").read_text())["scenario"] == "case1_tight"
    summary = (out / "summary.md").read_text()
    assert summary.count("| case") == 10
    doc = (docs / "REPRODUCTION.md").read_text()
    for case in ("case1", "case2", "case3"):
        assert f"## {case}" in doc and f"heli2dof feasibility {case}" in doc
    assert "### case1_tight" in doc and "| case1_tight | **" in doc  # its feasibility and its C1-C5 row
    assert "Prescribed period [10, 30] s: feasible =" in doc
    for ref in re.findall(r"\]\((figures/[^)]+)\)", doc):
        assert (docs / ref).is_file(), ref


@pytest.mark.parametrize("args", [["case2", "--skip-optimal"], ["case3"]])
def test_feasibility_command(tmp_path, capsys, args):
    out = tmp_path / "f"
    assert main(["feasibility", *args, "--out", str(out)]) == 0
    j = json.loads((out / "feasibility.json").read_text())
    for k in ("feasible", "certificate", "feedforward_exceeds", "best_achievable_violation"):
        assert k in j
    assert (out / "feasibility.png").stat().st_size > 0
    if args[0] == "case2":
        assert j["feasible"] is False and j["certificate"]["axis"] == "yaw"
        assert j["best_achievable_violation"] is None
    else:
        assert j["feasible"] is True and j["best_achievable_violation"] == 0.0
    assert "feasible =" in capsys.readouterr().out


def test_feasibility_bad_input(capsys):
    assert main(["feasibility", "case1", "--set", "network.nodes=0"]) == 2
    assert "network.nodes" in capsys.readouterr().err


def test_progress_bar_on_a_terminal():
    import io

    from heli2dof.progress import ProgressBar

    class Tty(io.StringIO):
        def isatty(self):
            return True

    s = Tty()
    bar = ProgressBar("x", stream=s, delay=0.0)
    bar(25.0, 50.0)
    bar.close()
    assert "50%" in s.getvalue() and s.getvalue().endswith("\n")
    quiet = io.StringIO()
    bar = ProgressBar("x", stream=quiet, delay=0.0)
    bar(25.0, 50.0)
    assert quiet.getvalue() == ""


@pytest.mark.slow
def test_reproduce_full(tmp_path):
    assert main(["reproduce", "--out", str(tmp_path / "full"), "--docs", str(tmp_path / "docs")]) == 0
