"""Sweeps: spec validation, determinism across workers and backends, resume, report."""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from heli2dof import cli
from heli2dof.analysis.sweep import execute, load_table, parse_spec, rows_equal

ROOT = Path(__file__).resolve().parents[1]

SPEC = """\
scenario = "case3_fair"
controllers = ["proposed", "pid"]
samples = 3
seed = 7

[set]
duration = 0.2

[scale]
err = [0.0, 0.3]

[vary]
plant.uncertainty.T_pp = { uniform = [-1.0, 1.0], scale = "err" }
"plant.uncertainty.L_ff" = { normal = [0.0, 0.1], scale = "err" }
"initial.x1" = { uniform = [[0.3, 0.05], [0.4, 0.1]] }
"disturbance.scale" = { list = [0.5, 1.0, 1.5] }
"""


@pytest.fixture
def spec_file(tmp_path):
    p = tmp_path / "spec.toml"
    p.write_text(SPEC)
    return p


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted sweep of SPEC, in this process (workers = 1)."""
    d = tmp_path_factory.mktemp("ref")
    p = d / "spec.toml"
    p.write_text(SPEC)
    s = execute(parse_spec(p), d / "out", workers=1, progress=False)
    assert s.complete and s.ran == 12
    return load_table(d / "out")


def test_expansion_and_parameters_depend_on_seed_and_index_only(spec_file):
    spec = parse_spec(spec_file)
    assert (spec.n_points, spec.samples, len(spec.controllers), spec.n_runs) == (2, 3, 2, 12)
    assert [spec.split(r) for r in (0, 1, 2, 11)] == [(0, 0, 0), (0, 0, 1), (0, 1, 0), (1, 2, 1)]
    a = spec.parameters(1, 2)
    assert spec.parameters(1, 2) == a  # no hidden state
    # the same draw at every grid point, scaled by the axis: common random numbers
    _, p0 = spec.parameters(0, 2)
    _, p1 = a
    assert p0["plant.uncertainty.T_pp"] == 0.0 and p1["plant.uncertainty.T_pp"] != 0.0
    assert p0["initial.x1"] == p1["initial.x1"]
    # another seed gives other draws
    other = parse_spec(spec_file, SPEC.replace("seed = 7", "seed = 8"))
    assert other.parameters(1, 2) != a


def test_identical_across_worker_counts_and_backends(tmp_path, spec_file, reference):
    spec = parse_spec(spec_file)
    execute(spec, tmp_path / "w2", workers=2, progress=False)
    execute(spec, tmp_path / "dask", backend="dask", workers=2, progress=False)
    t2, td = load_table(tmp_path / "w2"), load_table(tmp_path / "dask")
    assert t2.num_rows == td.num_rows == 12
    assert rows_equal(reference, t2) and rows_equal(reference, td)
    assert not rows_equal(reference, t2, ignore=())  # wall_time is the one column that differs


def test_resume_after_stop_runs_only_the_missing(tmp_path, spec_file, reference):
    spec = parse_spec(spec_file)
    out = tmp_path / "out"
    s1 = execute(spec, out, workers=1, max_runs=5, chunk_rows=2, progress=False)
    assert (s1.ran, s1.complete) == (5, False)
    assert json.loads((out / "manifest.json").read_text())["state"] == "running"
    assert load_table(out).column("run").to_pylist() == [0, 1, 2, 3, 4]
    s2 = execute(spec, out, workers=2, progress=False)
    assert (s2.already, s2.ran, s2.complete) == (5, 7, True)
    raw = load_table(out, dedupe=False)
    assert raw.num_rows == 12 and sorted(raw.column("run").to_pylist()) == list(range(12))  # none lost or doubled
    assert rows_equal(reference, raw)
    s3 = execute(spec, out, workers=1, progress=False)
    assert s3.ran == 0
    assert not list(out.rglob("*.tmp"))


def test_resume_after_sigkill(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace("samples = 3", "samples = 30").replace("duration = 0.2", "duration = 0.5"))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "heli2dof", "sweep", str(spec), "--out", str(out), "--workers", "1",
           "--chunk-rows", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list((out / "runs").glob("part-*.parquet"))) < 3:
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = load_table(out)
    assert before is not None and 0 < before.num_rows < 120, "the sweep was not interrupted mid-way"
    assert (out / ".heli2dof.lock").exists()  # left by the killed process; its flock died with it
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"{120 - before.num_rows} new, {before.num_rows} already stored" in r.stdout
    raw = load_table(out, dedupe=False)
    assert sorted(raw.column("run").to_pylist()) == list(range(120))
    full = tmp_path / "full"
    execute(parse_spec(spec), full, workers=1, progress=False)
    assert rows_equal(load_table(full), raw)


BAD = [
    ("unknown vary key", 'plant.uncertanity.T_pp = { uniform = [0, 1] }', "vary.plant.uncertanity.T_pp"),
    ("wrong shape", '"disturbance.scale" = { uniform = [0, 1, 2] }', "vary.disturbance.scale"),
    ("pair of mismatched shapes", '"initial.x1" = { uniform = [0.1, [0.2, 0.3]] }', "vary.initial.x1"),
    ("lo > hi", '"disturbance.scale" = { uniform = [2.0, 1.0] }', "lo > hi"),
    ("negative std", '"disturbance.scale" = { normal = [1.0, -0.1] }', "negative std"),
    ("two distributions", '"disturbance.scale" = { uniform = [0, 1], grid = [1] }', "vary.disturbance.scale"),
    ("invalid value", '"plant.uncertainty.T_pp" = { uniform = [-2.0, 0.0] }', "vary.plant.uncertainty.T_pp"),
    ("unknown scale axis", '"disturbance.scale" = { uniform = [0, 1], scale = "nope" }', "vary.disturbance.scale.scale"),
    ("empty grid", '"disturbance.scale" = { grid = [] }', "vary.disturbance.scale"),
]


@pytest.mark.parametrize("case,line,needle", BAD, ids=[b[0] for b in BAD])
def test_bad_spec_exits_2_naming_file_and_key(tmp_path, capsys, case, line, needle):
    spec = tmp_path / "bad.toml"
    spec.write_text(f'scenario = "case3_fair"\nsamples = 2\n[vary]\n{line}\n')
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(spec) in err and needle in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("text,needle", [
    ('scenario = "case3_fair"\nsamples = 0\n[vary]\n"disturbance.scale" = { uniform = [0, 1] }\n', "samples"),
    ('scenario = "case3_fair"\n[vary]\n"disturbance.scale" = { uniform = [0, 1] }\n', "samples"),
    ('scenario = "nope"\n', "scenario"),
    ('scenario = "case3_fair"\ncontrollers = ["proposed", "magic"]\n', "controllers"),
    ('scenario = "case3_fair"\nsamplez = 3\n', "samplez"),
    ('scenario = "case3_fair"\n[set]\nduration = -1.0\n', "set"),
])
def test_bad_spec_top_level(tmp_path, capsys, text, needle):
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert str(spec) in err and needle in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_unreachable_scheduler_and_foreign_folder(tmp_path, capsys, spec_file):
    out = tmp_path / "out"
    t0 = time.monotonic()
    assert cli.main(["sweep", str(spec_file), "--out", str(out), "--backend", "dask",
                     "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "1"]) == 2
    assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err
    assert str(spec_file) in err and "--scheduler tcp://127.0.0.1:1" in err and "Traceback" not in err
    assert not out.exists()
    # a folder of another spec is refused, and left as it was
    other = tmp_path / "other.toml"
    other.write_text(SPEC.replace("samples = 3", "samples = 1"))
    assert cli.main(["sweep", str(other), "--out", str(out), "--workers", "1"]) == 0
    before = sorted(p.name for p in out.rglob("*"))
    assert cli.main(["sweep", str(spec_file), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert "different spec" in err and str(out) in err
    assert sorted(p.name for p in out.rglob("*")) == before
    # a non-empty folder that is no sweep is refused too
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "x").write_text("x")
    assert cli.main(["sweep", str(spec_file), "--out", str(tmp_path / "junk")]) == 2


def test_report_and_worst_command_reproduces_the_row(tmp_path, spec_file, reference, capsys):
    from heli2dof.reports.sweep_report import summarise, wilson

    out = tmp_path / "out"
    execute(parse_spec(spec_file), out, workers=1, keep_trajectories=2, progress=False)
    assert sorted(p.name for p in (out / "trajectories").iterdir()) == ["run-0000000", "run-0000001"]
    assert cli.main(["sweep-report", str(out)]) == 0
    text = (out / "summary.md").read_text()
    for part in ("## Overall", "## Against `err`", "## Against `initial.x1_pitch`", "## Error distributions",
                 "## Worst run per controller", "heli2dof run case3_fair --set"):
        assert part in text
    assert (out / "figures" / "error_cdf.png").stat().st_size > 1000
    s = summarise(out)
    assert s["overall"]["proposed"]["statuses_n"] == 6 and s["overall"]["proposed"]["C2"]["n"] == 6
    table = load_table(out).to_pylist()
    for c, w in s["worst"].items():
        row = table[w["row"]]
        args = shlex.split(w["command"])
        assert args[:2] == ["heli2dof", "run"]
        run_dir = tmp_path / f"worst_{c}"
        assert cli.main(args[1:] + ["--out", str(run_dir)]) == 0
        m = json.loads((run_dir / "metrics.json").read_text())
        assert m["status"] == row["status"]
        for name in ("iae", "final_max_abs_error", "control_energy"):
            assert m[name] == [row[f"{name}_pitch"], row[f"{name}_yaw"]]
    lo, hi = wilson(5, 10)
    assert lo < 0.5 < hi and wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == 1.0
    from scipy.stats import binomtest

    ref = binomtest(81, 263).proportion_ci(method="wilson")
    assert np.allclose(wilson(81, 263), (ref.low, ref.high), atol=1e-9)


def test_shipped_specs_parse():
    specs = sorted((ROOT / "sweeps").glob("*.toml"))
    assert len(specs) >= 2
    for p in specs:
        s = parse_spec(p)
        assert s.n_runs >= 1


def test_sweep_table_columns(reference):
    cols = reference.column_names
    for c in ("point", "sample", "controller", "err", "plant.uncertainty.T_pp", "initial.x1_pitch",
              "initial.x1_yaw", "disturbance.scale", "status", "end_time", "first_violation_time",
              "worst_violation", "iae_pitch", "iae_yaw", "max_abs_error_constrained_pitch",
              "final_max_abs_error_yaw", "saturation_fraction_pitch", "control_energy_yaw", "C1", "C2", "C3",
              "wall_time", "event_time", "constraint_met", "worst_violation_pitch", "worst_violation_yaw"):
        assert c in cols  # worst violation per axis like every other metric
    assert np.all(np.asarray(reference.column("end_time").to_pylist()) > 0)


def test_shipped_robustness_specs_are_what_reproduce_runs():
    from heli2dof.reports.robustness import STUDIES, spec_text

    for name, samples in STUDIES:
        assert (ROOT / "sweeps" / f"robustness_{name}.toml").read_text() == spec_text(name, samples)
    from heli2dof.reports.robustness import rig_overrides

    name, samples = STUDIES[0]
    assert (ROOT / "sweeps" / f"robustness_{name}_rig.toml").read_text() == spec_text(name, samples, rig_overrides())


def test_robustness_document_on_a_tiny_study(tmp_path):
    from heli2dof.reports.robustness import write_robustness

    path = write_robustness(tmp_path / "docs", tmp_path / "out", log=lambda s: None, overrides=["duration=0.2"],
                            studies=(("case3_fair", 1),), workers=1, feasibility_max=1)
    text = path.read_text()
    assert "## case3_fair" in text and "| 50 % | lqr | 1 |" in text and "heli2dof run case3_fair" in text
    # controllers on the same draws are compared by paired tests, not by overlapping intervals
    assert "exact McNemar" in text and "Wilcoxon signed-rank" in text and "intervals separate" not in text
    assert "Is a failure the controller's?" in text or "no feasibility check was needed" in text
    # the safety metrics per level and controller (the study and its rig variant): one run each, no worst half
    assert text.count("| relative error / controller | runs | stopped | failure rate (violation or stop)") == 2
    assert "| 50 % / lqr | 1 | " in text and text.count(" / proposed | 1 | ") == 10
    assert (tmp_path / "docs" / "figures" / "robustness_case3_fair_claims.png").is_file()
    # the learned baseline: in the study where a policy was shipped for case3_fair, a "no policy" row otherwise
    from heli2dof import load_scenario
    from heli2dof.controllers.rl import has_policy

    if has_policy(load_scenario("case3_fair")):
        assert text.count(" / rl | 1 | ") == 10 and "| 0 % | rl | 1 |" in text
    else:
        assert text.count(" / rl | no policy | - |") == 10 and "| every level | rl | no policy (not run) |" in text
    # a safety row is the hand computation on the study's runs (here: one run per level and controller)
    from heli2dof.reports.sweep_report import summarise

    cols = summarise(tmp_path / "out" / "robustness" / "case3_fair")["cols"]
    i = int(np.flatnonzero((np.asarray(cols["relative_error"], dtype=float) == 0.5) & (cols["controller"] == "lqr"))[0])
    failed = cols["status"][i] != "completed" or float(cols["worst_violation"][i]) > 0
    row = next(x for x in text.split("## case3_fair_rig")[0].splitlines() if x.startswith("| 50 % / lqr |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1:4] == ["1", str(int(cols["status"][i] != "completed")), f"{float(failed):.2f}"]
    assert cells[5] == f"{float(cols['rmse_pitch'][i]):.3g} / {float(cols['rmse_yaw'][i]):.3g}" and cells[6] == "-"


def test_sweeps_guide_commands_parse():
    import re

    readme = (ROOT / "docs" / "guides" / "sweeps.md").read_text()
    block = re.search(r"```sh\nheli2dof sweep (.*?)```", readme, re.S).group(0)
    cmds = [ln.split("#")[0].split() for ln in block.splitlines()[1:-1] if ln.startswith("heli2dof ")]
    assert {c[1] for c in cmds} == {"sweep", "sweep-report"}
    for c in cmds:
        with pytest.raises(SystemExit) as exc:
            cli.build_parser().parse_args([*c[1:], "--help"])
        assert exc.value.code == 0


def test_lost_worker_is_replaced(tmp_path, reference):
    psutil = pytest.importorskip("psutil")
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace("samples = 3", "samples = 30").replace("duration = 0.2", "duration = 0.5"))
    out = tmp_path / "out"
    # batches of 2 runs: tasks short enough that the pool still has some to resubmit when the worker dies
    proc = subprocess.Popen([sys.executable, "-m", "heli2dof", "sweep", str(spec), "--out", str(out), "--workers",
                             "2", "--chunk-rows", "2", "--batch", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list((out / "runs").glob("part-*.parquet"))) < 2:
        time.sleep(0.005)
    workers = [c for c in psutil.Process(proc.pid).children()
               if "spawn_main" in " ".join(c.cmdline()) and "resource_tracker" not in " ".join(c.cmdline())]
    assert workers
    workers[0].kill()
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert "120 runs, 120 new" in stdout and "complete" in stdout
    assert "restarting the pool" in stderr
    t = load_table(out, dedupe=False)
    assert sorted(t.column("run").to_pylist()) == list(range(120))
    full = tmp_path / "full"
    execute(parse_spec(spec), full, workers=1, progress=False)
    assert rows_equal(load_table(full), t)


def test_folder_lock_and_progress_bar(tmp_path, spec_file):
    import io

    from heli2dof.analysis.sweep import SweepError, SweepProgress

    out = tmp_path / "out"
    spec = parse_spec(spec_file)
    execute(spec, out, workers=1, max_runs=1, progress=False)
    from heli2dof.storage import release_lock, take_lock

    held = take_lock(out)  # a live writer: the one folder lock of heli2dof (storage), held here
    with pytest.raises(SweepError, match=rf"another heli2dof process \(pid {os.getpid()}\) is writing"):
        execute(spec, out, workers=1, progress=False)
    assert cli.main(["sweep", str(spec_file), "--out", str(out), "--workers", "1"]) == 2  # the command: exit 2
    release_lock(held)
    assert execute(spec, out, workers=1, max_runs=1, progress=False).ran == 1

    class Tty(io.StringIO):
        def isatty(self):
            return True

    s = Tty()
    bar = SweepProgress(10, stream=s)
    bar(4, force=True)
    bar.close()
    assert "4/10 runs" in s.getvalue() and "ETA" in s.getvalue() and s.getvalue().endswith("\n")
    quiet = io.StringIO()
    SweepProgress(10, stream=quiet)(4, force=True)
    assert quiet.getvalue() == ""


def test_sweep_runs_a_python_controller(tmp_path):
    """Issue 9: the sweep accepts PATH.py:NAME (relative to the spec file); its rows are the runs of
    ``heli2dof.simulate(..., controller=...)`` and the worst-run command names the controller."""
    import shutil

    shutil.copy(ROOT / "examples" / "pd_controller.py", tmp_path / "pd.py")
    p = tmp_path / "spec.toml"
    p.write_text(SPEC.replace('controllers = ["proposed", "pid"]', 'controllers = ["pid", "pd.py:PDController"]'))
    spec = parse_spec(p)
    assert spec.controllers[1] == "pd.py:PDController"  # as the spec wrote it; resolved for loading and commands
    assert spec.resolved(spec.controllers[1]) == f"{(tmp_path / 'pd.py').resolve()}:PDController"
    s = execute(spec, tmp_path / "out", workers=2, progress=False)
    assert s.complete and s.ran == 12
    rows = load_table(tmp_path / "out").to_pylist()
    mine = [r for r in rows if r["controller"] == spec.controllers[1]]
    assert len(mine) == 6 and {r["status"] for r in mine} <= {"completed", "barrier_singular", "out_of_range", "diverged"}
    assert all(r["iae_pitch"] is not None and r["iae_pitch"] > 0 for r in mine)
    cmd = spec.run_command(spec.controllers[1], {})
    assert "--controller" in cmd and "PDController" in cmd
    bad = tmp_path / "bad.toml"
    bad.write_text(SPEC.replace('controllers = ["proposed", "pid"]', 'controllers = ["missing.py:X"]'))
    from heli2dof.analysis.sweep import SweepError

    with pytest.raises((SweepError, Exception), match="missing.py"):
        parse_spec(bad)


def test_a_spec_with_infinite_values_writes_strict_json_and_resumes(tmp_path):
    """``inf`` is a valid value of some keys (an unlimited input, a range open on one side); the
    spec's JSON spells it as TOML does instead of failing in the JSON writer."""
    p = tmp_path / "spec.toml"
    p.write_text('scenario = "case1_fair"\ncontrollers = ["proposed"]\nsamples = 1\nseed = 0\n'
                 '[set]\nduration = 0.1\n"plant.u_max" = inf\n'
                 '[vary]\n"plant.yaw_range" = { grid = [[-1.0, inf], [-2.0, 2.0]] }\n')
    out = tmp_path / "out"
    s = execute(parse_spec(p), out, workers=1, max_runs=1, progress=False)
    assert (s.ran, s.complete) == (1, False)
    spec_json = json.loads((out / "spec.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert spec_json["set"]["plant.u_max"] == "inf" and spec_json["vary"][0]["grid"][0] == [-1.0, "inf"]
    s = execute(parse_spec(p), out, workers=1, progress=False)  # the same hash: resumed, not refused
    assert (s.already, s.ran, s.complete) == (1, 1, True)
