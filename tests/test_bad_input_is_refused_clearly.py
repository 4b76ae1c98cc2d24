"""Bad input of every kind ends with exit 2 and one line naming the file, the key and what was
expected, before any work; from Python, a typed error. Runs are shortened where they can be.
"""

import csv
import fcntl
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import heli2dof
from heli2dof import storage
from heli2dof.cli import main
from heli2dof.errors import InputError, OutputBusy, RequestError, ResourceLimitError

from .cli_helpers import ENV, RUN_FILES, SHORT, _complete, _files, _long_run, _wait_locked  # noqa: F401


# ---------------------------------------------------------------- 3. output paths
@pytest.mark.parametrize("cmd", [
    ["run", "case1", *SHORT], ["compare", "case1", "--controllers", "pid", *SHORT],
    ["feasibility", "case1", "--skip-optimal", *SHORT], ["reproduce", *SHORT, "--no-docs"]])
def test_out_an_existing_file_is_refused_before_any_work(tmp_path, capsys, monkeypatch, cmd):
    sim_module = __import__("importlib").import_module("heli2dof.sim.simulate")

    def no(*a, **k):
        raise AssertionError("simulated before checking the output path")

    monkeypatch.setattr(sim_module, "compose", no)
    f = tmp_path / "afile"
    f.write_text("mine")
    assert main([*cmd, "--out", str(f)]) == 2
    assert f"--out {f}: exists and is not a folder" in capsys.readouterr().err
    assert f.read_text() == "mine"
    assert main([*cmd, "--out", str(f / "sub")]) == 2
    assert f"{f} is a file, not a folder" in capsys.readouterr().err


def test_tune_out_checked_before_tuning(tmp_path, capsys, monkeypatch):
    import heli2dof.analysis.tuning

    monkeypatch.setattr(heli2dof.analysis.tuning, "tune", lambda **k: (_ for _ in ()).throw(AssertionError("tuned")))
    assert main(["tune", "--out", str(tmp_path)]) == 2
    assert "is a folder; expected a file name" in capsys.readouterr().err
    (tmp_path / "f").write_text("")
    assert main(["tune", "--out", str(tmp_path / "f" / "t.json")]) == 2
    assert f"{tmp_path / 'f'}: exists and is not a folder" in capsys.readouterr().err


def test_unwritable_output_folder(tmp_path, capsys):
    if os.geteuid() == 0:  # root writes anywhere but in a read-only file system
        target = Path("/sys/heli2dof_test_out")
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        target = ro / "x"
    assert main(["run", "case1", *SHORT, "--out", str(target)]) == 2
    err = capsys.readouterr().err
    assert f"--out {target}: cannot" in err and "Traceback" not in err


@pytest.mark.parametrize("value", ['"../../evil"', '""', '"a/b"', '".hidden"', '"x\\u0000"'])
def test_scenario_name_cannot_escape_results(tmp_path, capsys, monkeypatch, value):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "case1", *SHORT, "--set", f"name={value}"]) == 2
    assert f"--set name={value}: name: must be 1-100 characters" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_scenario_file_writes_results_under_its_own_stem(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "case1", *SHORT]) == 0
    before = (tmp_path / "results" / "case1" / "trajectory.csv").read_bytes()
    (tmp_path / "my.toml").write_text((tmp_path / "results" / "case1" / "scenario.toml").read_text()
                                      .replace("duration = 0.05", "duration = 0.06"))
    assert main(["run", "my.toml"]) == 0
    assert "wrote results/my" in capsys.readouterr().out
    assert (tmp_path / "results" / "case1" / "trajectory.csv").read_bytes() == before
    assert _complete(tmp_path / "results" / "my")["scenario"] == "case1"


# ---------------------------------------------------------------- 4. sizes and options
@pytest.mark.parametrize("setting,words", [
    ("duration=1e9", "exceed the limit of 2e+08 steps"),
    ("dt=1e-9", "exceed the limit of 2e+08 steps"),
    ("network.nodes=1000000", "network.nodes: 1000000 exceeds the limit of 4096"),
    ("record_every=1", None),  # within the limits: runs
])
def test_resource_limits_are_checked_before_simulating(tmp_path, capsys, setting, words):
    args = ["run", "case1", "--set", setting, "--out", str(tmp_path / "o")]
    if words is None:
        assert main([*args, *SHORT]) == 0
        return
    t0 = time.perf_counter()
    assert main(args) == 2
    assert time.perf_counter() - t0 < 5
    err = capsys.readouterr().err
    assert words in err and "README, Limits" in err
    assert not (tmp_path / "o").exists()


def test_resource_limits_from_python():
    sc = heli2dof.load_scenario("case1", ["duration=1e5", "record_every=1"])
    with pytest.raises(ResourceLimitError, match="record_every: .* exceed the limit of 5e\\+07"):
        heli2dof.simulate(sc)
    with pytest.raises(ResourceLimitError, match="network.nodes"):
        heli2dof.simulate(heli2dof.override(sc, {"network.nodes": 5000, "duration": 1.0}))
    # a streamed run keeps no samples: only the work is limited (checked, not run: 1e8 steps)
    from heli2dof.limits import check_simulation_request

    assert check_simulation_request(sc, on_rows=lambda t, rows: None) is sc
    with pytest.raises(ResourceLimitError, match="RK4 steps"):
        check_simulation_request(heli2dof.override(sc, {"duration": 3e5}), on_rows=lambda t, rows: None)


@pytest.mark.parametrize("content,words", [
    (bytes(range(256)) * 4, "a binary file, not a TOML scenario file"),
    ("name = 'caf\u00e9'\n".encode("latin-1"), "not UTF-8 text (byte 0xe9 at offset 11)"),
])
def test_binary_and_non_utf8_scenario_files(tmp_path, capsys, content, words):
    p = tmp_path / "s.toml"
    p.write_bytes(content)
    assert main(["run", str(p)]) == 2
    assert f"{p}: {words}" in capsys.readouterr().err


def test_a_folder_as_scenario(tmp_path, capsys, monkeypatch):
    assert main(["run", str(tmp_path)]) == 2
    assert f"{tmp_path}: is a folder, not a scenario file" in capsys.readouterr().err
    # a folder that happens to carry a shipped name does not hide the shipped scenario
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case1").mkdir()
    assert main(["run", "case1", *SHORT, "--out", "o"]) == 0


@pytest.mark.parametrize("step", ["0", "nan", "-0.02", "inf", "1e-9"])
def test_feasibility_ocp_step_refused_before_any_work(tmp_path, capsys, step):
    out = tmp_path / "f"
    t0 = time.perf_counter()
    assert main(["feasibility", "case1", "--ocp-step", step, "--out", str(out)]) == 2
    assert time.perf_counter() - t0 < 5
    assert "--ocp-step" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("sets,message", [
    (["duration=2", "dt=1"], "--set dt=1: dt: record_every * dt = 10 s must be <= duration (2 s)"),
    (["reference.T_x=-5"], "--set reference.T_x=-5: reference.T_x: must be >= 0, got -5.0"),
    (["constraint.T_x=40"], "--set constraint.T_x=40: constraint.T_x: must be <= T_y (30), got 40"),
    (["constraint.T_y=5"], "--set constraint.T_y=5: constraint.T_y: must be >= T_x (10), got 5"),
    (["controller.k1=-3"], "--set controller.k1=-3: controller.k1: must be finite and > 0"),
])
def test_checks_blame_the_key_the_user_set(tmp_path, capsys, sets, message):
    args = [a for s in sets for a in ("--set", s)]
    assert main(["run", "case1", *args, "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err


def test_a_bad_value_in_the_file_still_names_the_file(tmp_path, capsys):
    p = tmp_path / "s.toml"
    heli2dof.save_scenario(heli2dof.load_scenario("case1"), p)
    p.write_text(p.read_text().replace("k1 = [15.0, 15.0]", "k1 = [-1.0, 15.0]"))
    assert main(["run", str(p), "--set", "duration=1"]) == 2
    assert f"{p}: controller.k1: must be finite and > 0" in capsys.readouterr().err


# ---------------------------------------------------------------- 6. the Python API
def test_python_api_entry_points():
    from heli2dof import Controller, Network, Scenario, override, simulate

    r = simulate("case1")  # a shipped name is accepted (it stops at 4.38 s, its pitch past vertical)
    assert r.scenario.name == "case1"
    for bad in (None, 3, b"case1", ["case1"]):
        with pytest.raises(RequestError, match="simulate\\(\\) needs a heli2dof.Scenario"):
            simulate(bad)
    with pytest.raises(RequestError, match="progress"):
        simulate(Scenario(duration=0.05), progress="yes")
    with pytest.raises(RequestError, match="on_rows=.*callable as on_rows\\(t, rows\\), got list"):
        simulate(Scenario(duration=0.05), on_rows=[])
    with pytest.raises(heli2dof.ConfigError, match="initial: expected an Initial"):
        Scenario(initial=(0, 0))
    with pytest.raises(heli2dof.ConfigError, match="k1: expected a number or 2 numbers .*length 3"):
        Controller(k1=(15, 15, 15))
    assert Controller(k1=15).k1 == (15.0, 15.0) and Controller(k1=np.array([1, 2])).k1 == (1.0, 2.0)
    sc = override(heli2dof.load_scenario("case1"), "duration=2")
    assert sc.duration == 2.0
    sc = Scenario(record_every=np.int64(5), duration=np.float32(1.0))
    assert type(sc.record_every) is int and sc.record_every == 5 and type(sc.duration) is float
    assert Network(nodes=np.int64(40)).nodes == 40
    from heli2dof.scenario.config import Sensor

    with pytest.raises(heli2dof.ConfigError, match="counts_per_rev: expected an integer or 2 integers"):
        Sensor(counts_per_rev=1.0)  # found by the fuzz test: was a TypeError
    assert Sensor(counts_per_rev=np.int64(4096)).counts_per_rev == (4096, 4096)
    with pytest.raises(heli2dof.ConfigError, match="record_every: expected an integer"):
        Scenario(record_every=5.5)
    with pytest.raises(heli2dof.ScenarioError, match="expected KEY=VALUE strings"):
        override(sc, [1, 2])
    assert issubclass(RequestError, TypeError) and issubclass(OutputBusy, InputError)


# ---------------------------------------------------------------- 7. smaller items
def test_compare_duplicate_names_refused(capsys, tmp_path):
    assert main(["compare", "case1", "--controllers", "pid,proposed,pid", "--out", str(tmp_path / "c")]) == 2
    assert "--controllers: pid given more than once" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
