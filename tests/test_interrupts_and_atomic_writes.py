"""Ctrl-C, SIGTERM and SIGKILL at any moment, and locked output folders: nothing is lost,
nothing half-written parses as a result, and an interrupted run is recognisable and replaced
whole by a rerun. Runs are shortened (``duration=0.05``) where the behaviour does not need the full run.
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
        stdout, stderr = a.communicate(timeout=60)
    finally:
        a.kill()
    assert a.returncode == 130, (stdout, stderr)  # both streams: a failure here once gave only `1 == 130`
    assert stderr.strip() == "heli2dof: interrupted; nothing was written"
    assert not out.exists()


def _lose_the_interrupt_then_fail(sig):
    """A stand-in for heli2dof's run_scenario: the signal arrives while a C library's callback into
    Python runs (llvmlite's object cache is one), which swallows the handler's KeyboardInterrupt;
    what that callback left half-built fails next with an ordinary exception."""

    def run_scenario(*args, **kwargs):
        _lose_an_interrupt(sig)
        raise RuntimeError("left half-built by the lost interrupt")

    return run_scenario


@pytest.mark.parametrize("sig, status, word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_a_signal_whose_keyboardinterrupt_was_lost_still_ends_the_command_as_interrupted(
        tmp_path, monkeypatch, capsys, sig, status, word):
    from heli2dof.sim import results

    monkeypatch.setattr(results, "run_scenario", _lose_the_interrupt_then_fail(sig))
    assert main(["run", "case1", *SHORT, "--out", str(tmp_path / "o")]) == status
    assert capsys.readouterr().err.strip() == f"heli2dof: {word}; nothing was written"


def _lose_an_interrupt(sig=signal.SIGINT):
    """Deliver ``sig`` to this process and swallow its exception, as a C callback into Python does."""
    try:
        os.kill(os.getpid(), sig)
        time.sleep(5)
    except KeyboardInterrupt:
        pass


def test_a_ctrl_c_swallowed_by_a_ctypes_callback_is_raised_again_and_not_printed(monkeypatch):
    # the mechanism itself: Python code called back from C (libc's qsort here; llvmlite's object
    # cache when numba loads a kernel) gets the signal; ctypes swallows the handler's exception and
    # hands it to sys.unraisablehook (which prints "Exception ignored ..." and a traceback)
    import ctypes

    from heli2dof.interrupts import handling_signals, raise_if_delivered

    reported = []

    def record(unraisable):
        reported.append(type(unraisable.exc_value).__name__)

    monkeypatch.setattr(sys, "unraisablehook", record)
    compare = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int))
    calls = []

    def cmp(a, b):
        calls.append(1)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)  # the handler raises here, inside the callback
        if len(calls) == 2:
            raise ValueError("not ours")  # any other exception still reaches the previous hook
        return a[0] - b[0]

    values = (ctypes.c_int * 5)(5, 3, 1, 4, 2)
    with handling_signals():
        ctypes.CDLL(None).qsort(values, 5, ctypes.sizeof(ctypes.c_int), compare(cmp))  # returns: swallowed
        with pytest.raises(KeyboardInterrupt):
            raise_if_delivered()
    assert reported == ["ValueError"]
    assert sys.unraisablehook is record  # restored
    raise_if_delivered()  # outside the handlers: nothing is raised again


class _Python:
    def step(self, obs):
        return 0.0, 0.0


@pytest.mark.parametrize("mode", ["continuous", "sampled", "python"])
def test_a_lost_ctrl_c_stops_the_simulation_at_its_next_checkpoint(mode):
    from heli2dof.interrupts import handling_signals
    from heli2dof.sim.simulate import simulate, simulate_python

    sets = ["duration=0.05"] + ([] if mode == "continuous" else ['loop.mode="sampled"'])
    sc = heli2dof.load_scenario("case1", sets)
    go = (lambda: simulate_python(sc, _Python())) if mode == "python" else (lambda: simulate(sc))
    with handling_signals():
        _lose_an_interrupt()
        with pytest.raises(KeyboardInterrupt):
            go()  # not a completed run, nor a controller_error of the Python controller
    assert go().status == "completed"  # outside the handlers, a past signal stops nothing


def test_a_ctrl_c_lost_after_the_lock_was_taken_still_leaves_no_folder(tmp_path, monkeypatch, capsys):
    # the CI failure's window: the signal arrives once the folder is locked, while kernels load
    from heli2dof import progress

    class LosingBar(progress.ProgressBar):
        def __init__(self, *args, **kwargs):
            _lose_an_interrupt()
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(progress, "ProgressBar", LosingBar)
    out = tmp_path / "fresh"
    assert main(["run", "case1", *SHORT, "--out", str(out)]) == 130
    assert capsys.readouterr().err.strip() == "heli2dof: interrupted; nothing was written"
    assert not out.exists()


def test_an_internal_error_without_a_signal_is_not_taken_for_an_interrupt(tmp_path, monkeypatch):
    from heli2dof.sim import results

    def run_scenario(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(results, "run_scenario", run_scenario)
    with pytest.raises(RuntimeError, match="a bug"):
        main(["run", "case1", *SHORT, "--out", str(tmp_path / "o")])


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    out = tmp_path / "t"
    assert main(["run", "case1", *SHORT, "--out", str(out)]) == 0
    a = _long_run(out)
    try:
        _wait_locked(out, a)
        a.send_signal(signal.SIGTERM)
        stdout, stderr = a.communicate(timeout=60)
    finally:
        a.kill()
    assert a.returncode == 143, (stdout, stderr)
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
    from heli2dof.sim import figures

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(figures, "save", interrupted)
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


def test_interrupt_summary_wording():
    storage.reset_outcomes()
    assert storage.interrupt_summary() == "nothing was written"
    storage._OUTCOMES[:] = [("complete", "results/case1"), ("incomplete", "results/case1_fair")]
    assert storage.interrupt_summary() == ("results/case1_fair marked incomplete (.incomplete; rerun to replace it); "
                                           "kept the complete results in results/case1")
    storage.reset_outcomes()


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
