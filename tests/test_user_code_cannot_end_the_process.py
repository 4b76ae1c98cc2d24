"""A user's controller module or object can raise anything (SystemExit, its own KeyboardInterrupt,
GeneratorExit, RecursionError, a bare BaseException) at import, construction or step: the command
ends as documented (bad input at load, status controller_error at run time), in run, compare and
sweep; only a signal delivered to heli2dof interrupts it."""

from __future__ import annotations

import json
import signal
import textwrap

import pytest

from heli2dof import cli

#: what the user's code raises (statement), and the type name the message shows
RAISES = [
    ("raise SystemExit(3)", "SystemExit"),
    ("raise KeyboardInterrupt('mine')", "KeyboardInterrupt"),
    ("raise GeneratorExit()", "GeneratorExit"),
    ("raise BaseException('odd')", "BaseException"),
    ("deep = lambda n: deep(n + 1)\n    deep(0)", "RecursionError"),
    ("raise ValueError('plain')", "ValueError"),
]


def _controller(tmp_path, where: str, stmt: str):
    """A controller file that runs ``stmt`` at import, in __init__ or in the 41st step."""
    body = {"import": f"if True:\n    {stmt}\n", "init": "", "step": ""}[where]
    init = f"        if True:\n            {stmt.replace(chr(10) + '    ', chr(10) + '            ')}\n" \
        if where == "init" else "        pass\n"
    step = f"        if self.n > 40:\n            {stmt.replace(chr(10) + '    ', chr(10) + '            ')}\n" \
        if where == "step" else ""
    code = body + textwrap.dedent("""\
        class C:
            def __init__(self, sc):
                self.n = 0
        """) + init + "    def step(self, obs):\n        self.n += 1\n" + step + "        return (0.5, -0.5)\n"
    p = tmp_path / f"ctl_{where}.py"
    p.write_text(code)
    return p


@pytest.mark.parametrize("stmt,name", RAISES, ids=[n for _, n in RAISES])
@pytest.mark.parametrize("where", ["import", "init"])
def test_a_failure_while_loading_is_bad_input_naming_file_and_object(tmp_path, capsys, where, stmt, name):
    p = _controller(tmp_path, where, stmt)
    code = cli.main(["run", "case1_fair", "--set", "duration=0.02", "--controller", f"{p}:C",
                     "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert str(p) in lines[0] and name in lines[0] and ("'C'" in lines[0] or ":C" in lines[0])


@pytest.mark.parametrize("stmt,name", RAISES, ids=[n for _, n in RAISES])
def test_a_failure_at_step_is_controller_error_with_the_samples_before_it(tmp_path, capsys, stmt, name):
    p = _controller(tmp_path, "step", stmt)
    out = tmp_path / "out"
    code = cli.main(["run", "case1_fair", "--set", "duration=0.5", "--controller", f"{p}:C", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "controller_error"
    assert 0.02 < m["end_time"] < 0.5  # the samples before the failure are kept
    assert name in m["message"] and f"{p}:" in m["message"]  # the last frame: file and line
    assert f'File "{p}"' in m["controller_traceback"]
    assert f"{p}:" in printed  # printed too
    # --strict: any status but a completed run is a non-zero exit
    assert cli.main(["run", "case1_fair", "--set", "duration=0.05", "--controller", f"{p}:C", "--out", str(out),
                     "--strict"]) == 3


@pytest.mark.parametrize("stmt,name", RAISES[:3], ids=[n for _, n in RAISES[:3]])
def test_compare_and_sweep_go_on_after_a_failing_controller(tmp_path, capsys, stmt, name):
    from heli2dof.analysis.sweep import execute, load_table, parse_spec

    p = _controller(tmp_path, "step", stmt)
    out = tmp_path / "cmp"
    assert cli.main(["compare", "case1_fair", "--controllers", f"proposed,{p}:C", "--set", "duration=0.05",
                     "--out", str(out)]) == 0
    csv = (out / "comparison.csv").read_text()
    assert "controller_error" in csv and "completed" in csv
    spec = tmp_path / "spec.toml"
    spec.write_text(f'scenario = "case1_fair"\ncontrollers = ["proposed", "{p.name}:C"]\n[set]\nduration = 0.05\n')
    s = execute(parse_spec(spec), tmp_path / "sw", workers=1, progress=False)
    assert s.complete
    rows = {r["controller"]: r for r in load_table(tmp_path / "sw").to_pylist()}
    assert rows[f"{p.name}:C"]["status"] == "controller_error" and name in rows[f"{p.name}:C"]["message"]
    assert rows[f"{p.name}:C"]["controller_path"] == f"{p}:C"  # as written, and resolved in its own column
    assert rows["proposed"]["status"] == "completed"


def test_a_real_ctrl_c_during_step_still_interrupts(tmp_path, capsys):
    """The same KeyboardInterrupt, but delivered by the operating system: exit 130."""
    p = tmp_path / "sig.py"
    p.write_text("import os, signal\nclass C:\n    def __init__(self, sc):\n        self.n = 0\n"
                 "    def step(self, obs):\n        self.n += 1\n        if self.n == 3:\n"
                 "            os.kill(os.getpid(), signal.SIGINT)\n        return (0.0, 0.0)\n")
    before = signal.getsignal(signal.SIGINT)  # SIG_IGN in a background job, default_int_handler otherwise
    if before is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        code = cli.main(["run", "case1_fair", "--set", "duration=0.05", "--controller", f"{p}:C",
                         "--out", str(tmp_path / "out")])
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handlers are restored
    finally:
        signal.signal(signal.SIGINT, before)
    assert code == 130
    assert capsys.readouterr().err.startswith("heli2dof: interrupted")


def test_the_python_api_treats_a_user_raised_keyboard_interrupt_as_the_controllers_failure():
    from heli2dof import load_scenario, override, simulate

    class C:
        def __init__(self, sc):
            self.n = 0

        def step(self, obs):
            self.n += 1
            if self.n > 2:
                raise KeyboardInterrupt
            return (0.0, 0.0)

    r = simulate(override(load_scenario("case1_fair"), {"duration": 0.05}), controller=C)
    assert r.status == "controller_error" and "KeyboardInterrupt" in r.message and r.traceback
