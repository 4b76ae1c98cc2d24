"""Every folder says exactly what ran: the command it records reruns that run, with the same
metrics, for a built-in law and for a user's Python controller (run, compare, sweep-report)."""

from __future__ import annotations

import csv
import json
import shlex
import shutil
from pathlib import Path

import pytest

from heli2dof import cli

ROOT = Path(__file__).resolve().parents[1]
#: what a rerun may change: timings, and the controller label (the rerun names the file by its resolved path)
VOLATILE = {"wall_time", "controller_time_mean", "controller_time_max", "command", "summary", "controller"}


def _metrics(folder: Path) -> dict:
    m = json.loads((folder / "metrics.json").read_text())
    return {k: v for k, v in m.items() if k not in VOLATILE}


def _rerun(command: str) -> int:
    args = shlex.split(command)
    assert args[0] == "heli2dof"
    return cli.main(args[1:])


@pytest.fixture
def pd(tmp_path):
    shutil.copy(ROOT / "examples" / "pd_controller.py", tmp_path / "pd.py")
    return tmp_path / "pd.py"


@pytest.mark.parametrize("user", [False, True], ids=["builtin", "python_controller"])
def test_a_run_folder_records_the_command_that_reruns_it(tmp_path, monkeypatch, capsys, pd, user):
    monkeypatch.chdir(tmp_path)
    argv = ["run", "case1_fair", "--set", "duration=0.4", "--set", "disturbance.scale=0.5"]
    if user:
        argv += ["--controller", "pd.py:PDController"]
    assert cli.main(argv) == 0
    folder = tmp_path / "results" / ("case1_fair+pd.PDController" if user else "case1_fair")
    assert folder.is_dir()  # a user's controller has its own folder: the built-in run is not replaced
    before = _metrics(folder)
    m = json.loads((folder / "metrics.json").read_text())
    if user:
        assert m["controller_path"] == str(pd.resolve()) and m["controller_name"] == "PDController"
        assert len(m["controller_sha256"]) == 64
        head = (folder / "scenario.toml").read_text().splitlines()[:2]
        assert "pd.py:PDController" in head[0] and m["command"] in head[1]
    shutil.copytree(folder, tmp_path / "first")
    assert _rerun(m["command"]) == 0
    assert _metrics(folder) == before
    # from another working directory too
    other = tmp_path / "elsewhere"
    other.mkdir()
    monkeypatch.chdir(other)
    cmd = shlex.split(m["command"])
    cmd = [str(tmp_path / a) if a.startswith("results/") else a for a in cmd]
    assert cli.main(cmd[1:]) == 0
    assert _metrics(folder) == before


def _csv(folder: Path) -> list[dict]:
    with open(folder / "comparison.csv") as fh:
        # timings vary; the rerun names a Python controller by its resolved path
        return [{k: (Path(v.rpartition(":")[0]).name + ":" + v.rpartition(":")[2] if k == "controller" and ":" in v
                     else v) for k, v in r.items() if "time" not in k or "violation" in k} for r in csv.DictReader(fh)]


def test_a_compare_folder_holds_what_reruns_it(tmp_path, monkeypatch, capsys, pd):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["compare", "case1_fair", "--controllers", "proposed,pd.py:PDController",
                     "--set", "duration=0.4", "--set", "disturbance.scale=0.5", "--out", "cmp"]) == 0
    md = (tmp_path / "cmp" / "comparison.md").read_text()
    given = md.split("Command: `")[1].split("`")[0]
    rerun = md.split("Rerun from this folder: `")[1].split("`")[0]
    assert "--set duration=0.4 --set disturbance.scale=0.5" in given
    assert "different loops" in md and "pd.py:PDController: sampled at 1000 Hz" in md
    rows = _csv(tmp_path / "cmp")
    assert [r["loop"] for r in rows] == ["continuous", "sampled at 1000 Hz"]
    shutil.copytree(tmp_path / "cmp", tmp_path / "first")
    assert _rerun(rerun) == 0
    assert _csv(tmp_path / "cmp") == rows
    assert _rerun(given) == 0  # the command as given writes its default folder, the same table
    assert _csv(tmp_path / "results" / "case1_fair" / "compare") == rows


def test_the_sweep_reports_commands_rerun_each_controllers_worst_run(tmp_path, monkeypatch, capsys, pd):
    from heli2dof.analysis.sweep import execute, load_table, parse_spec
    from heli2dof.reports.sweep_report import summarise

    spec = tmp_path / "sweeps" / "spec.toml"
    spec.parent.mkdir()
    spec.write_text('scenario = "case1_fair"\ncontrollers = ["proposed", "../pd.py:PDController"]\nsamples = 2\n'
                    '[set]\nduration = 0.4\n[vary]\n"plant.uncertainty.T_pp" = { uniform = [-0.3, 0.3] }\n')
    execute(parse_spec(spec), tmp_path / "sw", workers=1, progress=False)
    table = load_table(tmp_path / "sw").to_pylist()
    assert {r["controller"] for r in table} == {"proposed", "../pd.py:PDController"}  # as the spec wrote it
    assert {r["controller_path"] for r in table} == {None, f"{pd.resolve()}:PDController"}
    s = summarise(tmp_path / "sw")
    monkeypatch.chdir(tmp_path / "sweeps")  # any working directory
    for c, w in s["worst"].items():
        row = table[w["row"]]
        assert ("--controller" in w["command"]) == (c != "proposed")
        out = tmp_path / f"worst_{len(c)}"
        assert _rerun(w["command"] + f" --out {out}") == 0
        m = json.loads((out / "metrics.json").read_text())
        assert m["status"] == row["status"]
        for name in ("iae", "final_max_abs_error", "control_energy"):
            assert m[name] == [row[f"{name}_pitch"], row[f"{name}_yaw"]], (c, name)


def test_simulate_accepts_every_name_compare_accepts(pd):
    """``heli2dof.simulate(sc, controller=NAME)`` runs what ``compare`` runs under NAME (same metrics)."""
    import heli2dof
    from heli2dof.analysis.compare import run_all
    from heli2dof.analysis.metrics import compute
    from heli2dof.errors import RequestError

    sc = heli2dof.override(heli2dof.load_scenario("case1_fair"), {"duration": 0.2})
    names = ["proposed", "pid", "lqr_trained", "no_barrier", f"{pd}:PDController"]
    for row in run_all(sc, names, log=lambda s: None):
        r = heli2dof.simulate(sc, controller=row["controller"])
        assert (r.status, compute(r)["iae"]) == (row["status"], row["metrics"]["iae"]), row["controller"]
    with pytest.raises(RequestError, match="expected one of proposed"):
        heli2dof.simulate(sc, controller="nope")
