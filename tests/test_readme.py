"""The README's examples run as written (shortened where they would take long)."""

import re
import subprocess
import sys
from pathlib import Path

README = (Path(__file__).parent.parent / "README.md").read_text()


def test_python_quick_start_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert blocks, "the README has a Python example"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "case1_nosat.png").is_file()
    assert (tmp_path / "results" / "case1_nosat" / "metrics.json").is_file()


def test_cli_quick_start_commands_parse_and_run(tmp_path):
    block = re.search(r"```sh\nheli2dof list(.*?)```", README, re.S).group(0)
    lines = [ln.split("#")[0].strip() for ln in block.splitlines()[1:-1]]
    cmds = [ln for ln in lines if ln.startswith("heli2dof ")]
    assert len(cmds) >= 8
    for cmd in cmds:
        args = cmd.split()[1:]
        if args[0] in ("reproduce", "tune"):
            # long runs: check they are accepted by the parser only
            r = subprocess.run([sys.executable, "-m", "heli2dof", *args, "--help"], capture_output=True, text=True)
            assert r.returncode == 0, (cmd, r.stderr)
            continue
        if "my_scenario.toml" in args:  # the user's own file: here, case 1 saved under that name
            from heli2dof import load_scenario, save_scenario

            save_scenario(load_scenario("case1"), tmp_path / "my_scenario.toml")
        if args[0] in ("run", "compare", "feasibility") and "--out" not in args:
            args += ["--out", str(tmp_path / f"o{len(list(tmp_path.iterdir()))}")]
        if args[0] in ("run", "compare"):
            args += ["--set", "duration=1"]
        if args[0] == "rig":  # real time: a short run
            args += ["--set", "duration=0.5", "--out", str(tmp_path / "rig")]
        if args[0] == "twin":  # waits rig.twin_timeout for a first packet, then stops by itself
            args += ["--port", "0", "--set", "rig.twin_timeout=0.5"]
        if args[0] == "feasibility":
            args += ["--set", "duration=1", "--ocp-step", "0.05"]
        r = subprocess.run([sys.executable, "-m", "heli2dof", *args], capture_output=True, text=True, cwd=tmp_path)
        assert r.returncode == 0, (cmd, r.stderr)


def test_rig_realism_example_runs(tmp_path):
    import shlex

    block = re.search(r"```sh\n(heli2dof run case1_fair --set 'loop.mode=.*?)```", README, re.S).group(1)
    args = shlex.split(block.replace("\\\n", " "))[1:]
    r = subprocess.run([sys.executable, "-m", "heli2dof", *args, "--set", "duration=0.5", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    head = (tmp_path / "o" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert {"y1", "y1_dot", "v1"} <= set(head)
