"""Issue 12: no traceback, no corrupt file, no misleading status, whatever the user does.

Each defect of the issue has a test here that runs the command (or the API call) of the
report. Runs are shortened (``duration=0.05``) where the defect does not need the full run.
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

SHORT = ["--set", "duration=0.05"]
RUN_FILES = {"trajectory.csv", "metrics.json", "scenario.toml", "figure.png", "figure.pdf"}
ENV = {**os.environ, "MPLBACKEND": "Agg"}


def _files(d: Path) -> set[str]:
    return {p.name for p in d.iterdir()}


def _complete(d: Path) -> dict:
    """The folder holds exactly one complete, parseable set of run files; returns the metrics."""
    names = _files(d)
    assert RUN_FILES <= names, names
    assert storage.MARKER_NAME not in names
    assert not [n for n in names if n.endswith(".tmp")], names
    with open(d / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    assert all(len(r) == len(rows[0]) for r in rows)
    t = [float(r[0]) for r in rows[1:]]
    assert t == sorted(t)
    return json.loads((d / "metrics.json").read_text())


def _wait_locked(folder: Path, proc, timeout: float = 60.0) -> None:
    """Wait until ``proc`` holds the lock of ``folder`` (it is then simulating)."""
    lock = folder / storage.LOCK_NAME
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert proc.poll() is None, proc.communicate()
        if lock.exists():
            fd = os.open(lock, os.O_RDWR)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                fcntl.flock(fd, fcntl.LOCK_UN)
            except OSError:
                return
            finally:
                os.close(fd)
        time.sleep(0.05)
    raise AssertionError("the run never took its lock")


def _long_run(out: Path) -> subprocess.Popen:
    # case3_fair completes (no early stop); 5000 s takes about 11 s here, far longer than the test needs
    return subprocess.Popen([sys.executable, "-m", "heli2dof", "run", "case3_fair", "--set", "duration=5000",
                             "--set", "record_every=100", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


# ---------------------------------------------------------------- 1. two runs, one folder
def test_second_run_into_a_locked_folder_is_refused_and_ctrl_c_keeps_the_previous_set(tmp_path, capsys):
    out = tmp_path / "shared_out"
    assert main(["run", "case1", *SHORT, "--out", str(out)]) == 0
    before = {n: (out / n).read_bytes() for n in RUN_FILES}
    a = _long_run(out)
    try:
        _wait_locked(out, a)
        capsys.readouterr()
        assert main(["run", "case3", *SHORT, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"--out {out}: another heli2dof process (pid {a.pid}) is writing into this folder" in err
        time.sleep(0.3)
        a.send_signal(signal.SIGINT)
        stdout, stderr = a.communicate(timeout=60)
    finally:
        a.kill()
    # Ctrl-C: exit 130, one line that says what was kept, no traceback
    assert a.returncode == 130, stderr
    assert stderr.strip().splitlines() == [f"heli2dof: interrupted; {out} unchanged (previous files kept)"]
    assert {n: (out / n).read_bytes() for n in RUN_FILES} == before
    _complete(out)


def test_interrupted_before_anything_was_written_leaves_no_folder(tmp_path):
    out = tmp_path / "fresh"
    a = _long_run(out)
    try:
        _wait_locked(out, a)
        a.send_signal(signal.SIGINT)
        _, stderr = a.communicate(timeout=60)
    finally:
        a.kill()
    assert a.returncode == 130
    assert stderr.strip() == "heli2dof: interrupted; nothing was written"
    assert not out.exists()


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    out = tmp_path / "t"
    assert main(["run", "case1", *SHORT, "--out", str(out)]) == 0
    a = _long_run(out)
    try:
        _wait_locked(out, a)
        a.send_signal(signal.SIGTERM)
        _, stderr = a.communicate(timeout=60)
    finally:
        a.kill()
    assert a.returncode == 143
    assert stderr.strip() == f"heli2dof: terminated; {out} unchanged (previous files kept)"
    _complete(out)


def test_temporary_names_are_unique_and_never_left_behind(tmp_path):
    p = tmp_path / "x.json"
    with storage.atomic_path(p) as a, storage.atomic_path(p) as b:
        temps = [n for n in _files(tmp_path) if n.startswith(".x.json.") and n.endswith(".tmp")]
        assert len(temps) == 2  # two writers of one file never share a temporary name
        a.write("1")
        b.write("2")
    assert p.read_text() == "1"  # the last one to finish wins, whole
    with pytest.raises(KeyboardInterrupt):
        with storage.atomic_path(p) as fh:
            fh.write("partial")
            raise KeyboardInterrupt
    assert p.read_text() == "1" and _files(tmp_path) == {"x.json"}


# ---------------------------------------------------------------- 2. interruptions while writing
def test_ctrl_c_while_writing_marks_the_folder_and_a_rerun_replaces_the_whole_set(tmp_path, capsys, monkeypatch):
    out = tmp_path / "r"
    assert main(["run", "case1", *SHORT, "--out", str(out)]) == 0
    from heli2dof.reports import plots

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(plots, "save", interrupted)
    capsys.readouterr()
    assert main(["run", "case3", *SHORT, "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        f"heli2dof: interrupted; {out} marked incomplete (.incomplete; rerun to replace it)"]
    names = _files(out)
    assert storage.MARKER_NAME in names and storage.is_incomplete(out)
    # the old figure and metrics are gone: nothing of the older run sits beside the new trajectory
    assert not names & {"figure.png", "figure.pdf", "metrics.json", "scenario.toml"}
    monkeypatch.undo()
    assert main(["run", "case3", *SHORT, "--out", str(out)]) == 0
    assert _complete(out)["scenario"] == "case3"


KILL_MID_WRITE = """
import os, signal, sys
from heli2dof.sim import results
from heli2dof.cli import main

real = results.write_json
def write_json(obj, path):
    if path.name == "metrics.json":
        os.kill(os.getpid(), signal.SIGKILL)
    real(obj, path)
results.write_json = write_json
main(sys.argv[1:])
"""


def test_sigkill_while_writing_leaves_no_file_that_parses_but_is_wrong(tmp_path):
    out = tmp_path / "k"
    assert main(["run", "case1", *SHORT, "--out", str(out)]) == 0
    r = subprocess.run([sys.executable, "-c", KILL_MID_WRITE, "run", "case3", *SHORT, "--out", str(out)],
                       capture_output=True, text=True, env=ENV)
    assert r.returncode == -signal.SIGKILL
    names = _files(out)
    assert storage.MARKER_NAME in names  # recognisable as interrupted
    assert "metrics.json" not in names  # the old run's metrics are not left beside the new files
    for n in names - {storage.MARKER_NAME, storage.LOCK_NAME}:  # whatever is there is whole and new
        assert not n.endswith(".tmp") or n.startswith(".metrics.json."), n
    toml = (out / "scenario.toml").read_text()
    assert 'name = "case3"' in toml
    # a rerun replaces the set and removes the marker and the temporary file the kill left
    assert main(["run", "case3", *SHORT, "--out", str(out)]) == 0
    _complete(out)


# ---------------------------------------------------------------- 3. output paths
@pytest.mark.parametrize("cmd", [
    ["run", "case1", *SHORT], ["compare", "case1", "--controllers", "pid", *SHORT],
    ["feasibility", "case1", "--skip-optimal", *SHORT], ["reproduce", *SHORT, "--no-docs"]])
def test_out_an_existing_file_is_refused_before_any_work(tmp_path, capsys, monkeypatch, cmd):
    sim_module = sys.modules["heli2dof.sim.simulate"]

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


# ---------------------------------------------------------------- 5. status line and figures
def test_status_line_and_title_say_what_happened_case3(tmp_path, capsys):
    out = tmp_path / "c3"
    assert main(["run", "case3", "--out", str(out)]) == 0
    line = capsys.readouterr().out
    m = _complete(out)
    # case 3 as printed lifts the body past vertical: the rig's range stops it (it used to run on to 76 rad)
    assert m["status"] == "out_of_range"  # the status stays the run's ending
    assert m["summary"].startswith("stopped at t = 2.338 s of 50 s: pitch angle 1.57 rad outside the rig's range "
                                   "[-1.571, 1.571]; max |e| 2.46 rad on yaw before it; command peaked at 2.9e5 V")
    assert line.startswith(f"case3: {m['summary']}; status out_of_range; wrote {out}")
    from heli2dof.reports import plots

    r = heli2dof.simulate(heli2dof.load_scenario("case3"))
    fig = plots.plot_run(r)
    assert "max |e| 2.46 rad on yaw" in fig._suptitle.get_text().replace("\n", " ")  # the title wraps
    ax_u = fig.axes[4]
    assert ax_u.get_yscale() == "symlog"
    # symlog ticks: no two labels overlap
    fig.canvas.draw()
    boxes = [lab.get_window_extent() for lab in ax_u.get_yticklabels() if lab.get_text()]
    assert len(boxes) >= 3
    boxes.sort(key=lambda b: b.y0)
    assert all(b.y0 >= a.y1 for a, b in zip(boxes, boxes[1:]))
    plots._plt().close(fig)


def test_figure_of_a_15_ms_run_spans_15_ms_and_shows_saturation(tmp_path):
    from heli2dof.reports import plots

    r = heli2dof.simulate(heli2dof.load_scenario("case2"))
    assert r.status == "barrier_singular" and r.event_time < 0.02
    fig = plots.plot_run(r)
    for ax in fig.axes[:6]:
        assert ax.get_xlim()[1] < 0.02
    for ax in fig.axes[4:6]:  # the input panels draw u_min and u_max
        ys = {round(line.get_ydata()[0], 6) for line in ax.get_lines() if getattr(line, "_heli2dof_hline", False)}
        assert ys == {-24.0, 24.0}
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "u_min, u_max" in labels
    assert "stopped at t = 0.015 s of 50 s: yaw barrier singular" in fig._suptitle.get_text()
    plots._plt().close(fig)


def test_legends_list_only_what_is_visible():
    from heli2dof.reports import plots

    plt = plots._plt()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="seen")
    ax.plot([0, 1], [50, 60], label="off-scale")
    ax.set_ylim(-1, 2)
    plots.legend(ax)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["seen"]
    fig2, ax2 = plt.subplots()
    plots.legend(ax2)  # nothing labelled: no legend, no warning
    assert ax2.get_legend() is None
    plt.close(fig)
    plt.close(fig2)


class _Partial:
    """A result whose controller recorded fewer signals (no Dhat, xi, omega, margins)."""

    def __init__(self, r, drop):
        self._r, self._drop = r, set(drop)
        self.scenario, self.t, self.status = r.scenario, r.t, r.status
        self.event_time, self.event_axis, self.event_amount = r.event_time, r.event_axis, r.event_amount
        self.end_time, self.wall_time = r.end_time, r.wall_time
        self.columns = tuple(c for c in r.columns if c not in self._drop)

    def __getitem__(self, name):
        if name in self._drop:
            raise KeyError(name)
        return self._r[name]


def test_writers_and_figures_tolerate_absent_signals(tmp_path):
    from heli2dof.reports import plots
    from heli2dof.sim import results

    r = heli2dof.simulate(heli2dof.load_scenario("case1", ["duration=0.05", "controller.law=pid"]))
    p = _Partial(r, ["Dhat1", "Dhat2", "xi1", "xi2", "omega", "W_norm", "Qf1", "EF1"])
    results.write_trajectory(p, tmp_path / "t.csv")
    head = (tmp_path / "t.csv").read_text().splitlines()[0].split(",")
    assert "Dhat1" not in head and "omega" not in head and head[:3] == ["t", "theta", "psi"]
    plots._plt().close(plots.plot_run(p, title="partial"))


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


def test_write_run_from_python_locks_and_marks(tmp_path):
    r = heli2dof.simulate(heli2dof.load_scenario("case1", ["duration=0.05"]))
    with storage.OutputFolder(tmp_path / "w", heli2dof.sim.results.RUN_FILES):
        # another process would be refused; in this process the holder writes through its own lock
        heli2dof.write_run(r, tmp_path / "w", figure=False)
    assert _files(tmp_path / "w") == {"trajectory.csv", "metrics.json", "scenario.toml", storage.LOCK_NAME}
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(heli2dof.errors.OutputError, match="exists and is not a folder"):
        heli2dof.write_run(r, f)


# ---------------------------------------------------------------- 7. smaller items
def test_compare_duplicate_names_refused(capsys, tmp_path):
    assert main(["compare", "case1", "--controllers", "pid,proposed,pid", "--out", str(tmp_path / "c")]) == 2
    assert "--controllers: pid given more than once" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def test_compare_where_no_controller_can_start_draws_no_empty_plot(tmp_path, capsys, recwarn):
    out = tmp_path / "c"
    assert main(["compare", "case1", "--controllers", "atvblf", *SHORT, "--out", str(out)]) == 0
    assert not [w for w in recwarn.list if "matplotlib" in str(w.filename) or "legend" in str(w.message)]
    assert {"comparison.csv", "comparison.md", "tracking.png", "tracking.pdf"} <= _files(out)
    assert "infeasible_initial_condition" in (out / "comparison.csv").read_text()
    assert storage.MARKER_NAME not in _files(out)


# ---------------------------------------------------------------- show, --version
def test_show_prints_every_key_with_value_type_and_meaning(capsys, tmp_path):
    import tomllib

    from heli2dof import keydoc

    assert main(["show", "case1", "--set", "duration=7"]) == 0
    out = capsys.readouterr().out
    keys = [k for k, _ in keydoc.keys()]
    assert len(keys) > 70 and all(k in keydoc.MEANINGS for k in keys), set(keys) - set(keydoc.MEANINGS)
    body = [ln for ln in out.splitlines() if ln and not ln.startswith(("#", "["))]
    assert len(body) == len(keys)
    assert all(" = " in ln and "  # " in ln and ": " in ln.split("  # ", 1)[1] for ln in body)
    assert 'k1 = [15.0, 15.0]  # [pitch, yaw] (or one number for both): gain k1' in out
    p = tmp_path / "mine.toml"
    p.write_text(out)
    assert heli2dof.load_scenario(p) == heli2dof.load_scenario("case1", ["duration=7"])
    assert tomllib.loads(out)["duration"] == 7.0


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"heli2dof {heli2dof.__version__}"


def test_interrupt_summary_wording():
    storage.reset_outcomes()
    assert storage.interrupt_summary() == "nothing was written"
    storage._OUTCOMES[:] = [("complete", "results/case1"), ("incomplete", "results/case1_fair")]
    assert storage.interrupt_summary() == ("results/case1_fair marked incomplete (.incomplete; rerun to replace it); "
                                           "kept the complete results in results/case1")
    storage.reset_outcomes()


def test_headline_wording_for_each_ending():
    from heli2dof.sim.results import _short

    assert (_short(4.1e7), _short(75.86), _short(0.00115), _short(1300.0)) == ("4.1e7", "75.9", "0.00115", "1.3e3")
    assert math.isfinite(float(_short(12345.0)))


def test_ctrl_c_while_the_libraries_load_is_one_line_and_130(monkeypatch, capsys):
    """A Ctrl-C while numpy/numba are imported (the first second of every command) ends like any
    other interruption: no traceback, exit status 130. The import is made to raise as SIGINT would."""
    import builtins
    import subprocess
    import sys

    from heli2dof import cli

    # importing heli2dof and its command line loads neither numba nor the simulator
    code = "import sys, heli2dof.cli; print(sorted(m for m in ('numba', 'heli2dof.sim.simulate') if m in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "[]"

    real_import = builtins.__import__

    def interrupted(name, *args, **kwargs):
        if name.endswith("named_controllers") or name.endswith("controllers.registry") or name == "numba":
            raise KeyboardInterrupt
        return real_import(name, *args, **kwargs)

    for mod in [m for m in sys.modules if m.startswith("heli2dof.controllers.registry")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setattr(builtins, "__import__", interrupted)
    assert cli.main(["run", "case1_fair", "--set", "duration=0.01"]) == 130
    err = capsys.readouterr().err
    assert err.startswith("heli2dof: interrupted") and "Traceback" not in err
