"""The README and the site's pages: their examples run as written (shortened where they would take
long), the README stays a short entry page, and nothing the long README said was lost."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
README = (ROOT / "README.md").read_text()
PAGES = {p.relative_to(ROOT / "docs").as_posix(): p.read_text() for p in (ROOT / "docs").rglob("*.md")}


def test_python_quick_start_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert blocks, "the README has a Python example"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "case1_nosat.png").is_file()
    assert (tmp_path / "results" / "case1_nosat" / "metrics.json").is_file()


def _commands(block: str) -> list[list[str]]:
    lines = [ln.split(" #")[0].split(" > ")[0].strip() for ln in block.replace("\\\n", " ").splitlines()]
    return [shlex.split(ln)[1:] for ln in lines if ln.startswith("heli2dof ")]  # a shell redirection is not an argument


def _cli(args: list[str], cwd: Path, capsys, monkeypatch) -> tuple[int, str, str]:
    """``heli2dof ARGS`` in this process, from ``cwd``: ``(exit status, stdout, stderr)``, as
    ``python -m heli2dof ARGS`` would give them (argparse's exit for --help and --version included).
    In-process saves the interpreter start and kernel loading per command (about 2.5 s each here);
    the real entry point is run by test_module_entry_point and test_rig_realism_example_runs.
    The signal handlers are checked to be left as they were."""
    import signal

    from heli2dof.cli import main

    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    capsys.readouterr()
    with monkeypatch.context() as m:
        m.chdir(cwd)
        try:
            rc = main(args)
        except SystemExit as exc:  # what the interpreter would make of it
            rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    out, err = capsys.readouterr()
    assert {s: signal.getsignal(s) for s in handlers} == handlers, args
    return rc, out, err


def test_cli_quick_start_commands_run(tmp_path, capsys, monkeypatch):
    block = re.search(r"```sh\n(heli2dof list.*?)```", README, re.S).group(1)
    cmds = _commands(block)
    assert len(cmds) >= 5
    for args in cmds:
        # a path into the repository (examples/...) is meant from the clone's root
        args = [str(ROOT / a.split(":")[0]) + ":" + a.split(":", 1)[1] if a.startswith("examples/") else
                ",".join(str(ROOT / x) if x.startswith("examples/") else x for x in a.split(",")) for a in args]
        if args[0] in ("run", "compare", "feasibility") and "--out" not in args:
            args += ["--out", str(tmp_path / f"o{len(list(tmp_path.iterdir()))}")]
        if args[0] in ("run", "compare"):
            args += ["--set", "duration=1"]
        if args[0] == "feasibility":
            args += ["--set", "duration=1", "--ocp-step", "0.05"]
        rc, _, err = _cli(args, tmp_path, capsys, monkeypatch)
        assert rc == 0, (args, err)


def test_getting_started_commands_parse_and_run(tmp_path, capsys, monkeypatch):
    block = re.search(r"```sh\n(heli2dof list.*?)```", PAGES["getting-started.md"], re.S).group(1)
    cmds = _commands(block)
    assert len(cmds) >= 8
    for args in cmds:
        if args[0] in ("reproduce", "tune"):  # long runs: accepted by the parser only
            rc, out, err = _cli([*args, "--help"], ROOT, capsys, monkeypatch)
            assert rc == 0, (args, err)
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
        rc, _, err = _cli(args, tmp_path, capsys, monkeypatch)
        assert rc == 0, (args, err)


def test_getting_started_python_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", PAGES["getting-started.md"], re.S)
    assert blocks
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "getting-started.md", "exec"), {})
    assert (tmp_path / "results" / "case1_nosat" / "metrics.json").is_file()


def test_readme_is_a_short_entry_page():
    lines = README.splitlines()
    assert len(lines) <= 150, f"{len(lines)} lines"
    first_block = re.search(r"```sh\n(.*?)```", README, re.S).group(1)
    assert first_block.startswith("make reproduce") and "\nmake test" in first_block
    assert README.index("make reproduce") < README.index("## ")  # the two commands come first
    assert "pip install -e" in README
    assert "docs/figures/" in README and "![" in README  # one figure


@pytest.mark.parametrize("phrase", [r"before this version", r"as the issue asks", r"\bissue \d+", r"until issue",
                                    r"\(before[:)]", r"written before this change"])
def test_readme_has_no_project_history(phrase):
    assert not re.search(phrase, README, re.I), phrase


def test_claims_are_defined_where_first_used():
    first = README.index("C1")
    definition = README.index("**C1**")
    assert definition - first < 200, "C1-C5 are used before they are defined"
    for claim in ("C1", "C2", "C3", "C4", "C5"):
        assert f"**{claim}**" in README


def test_readme_links_resolve():
    for target in re.findall(r"\]\(([^)#]+)\)", README):
        if not re.match(r"[a-z]+:", target):
            assert (ROOT / target).exists(), target


#: A sentence of each section the long README had, and the page that now holds it.
MOVED = {
    "Quick start": ("guides/scenarios.md", "the value is parsed as"),
    "Results folder": ("reference/results.md", "`heli2dof run SCENARIO` writes into `results/<name>/`"),
    "Bad input and limits": ("reference/limits.md", "Everything below is checked before any work"),
    "What the literal cases show": ("science/literal-cases.md", "Numerics are not the cause."),
    "Comparisons": ("guides/comparisons.md", "runs several controllers on the same scenario"),
    "Your own controller": ("guides/own-controller.md", "Any class (or factory) that is called with the scenario"),
    "gymnasium": ("guides/gymnasium.md", "registers `heli2dof/Heli2DOF-v0`"),
    "python-control": ("guides/python-control.md", "is the plant as a `control.NonlinearIOSystem`"),
    "Preview control: the MPC": ("guides/mpc.md", "is a nonlinear model-predictive controller built with CasADi"),
    "What is implemented, where": ("architecture.md", "The mathematics are numba-compiled kernels"),
    "The loop as components": ("guides/sampled-loop.md", "A run composes three components"),
    "Real time": ("guides/rig.md", "runs any controller heli2dof runs"),
    "Readings of the paper": ("science/readings.md", "These are the readings adopted"),
    "Sweeps": ("guides/sweeps.md", "A spec (TOML"),
    "Speed": ("science/speed.md", "`make bench`"),
    "Extending": ("architecture.md", "**A new control law**"),
    "Dependencies": ("architecture.md", "Runtime: numpy, scipy, numba"),
}


@pytest.mark.parametrize("section", MOVED)
def test_each_former_readme_section_has_a_page(section):
    page, sentence = MOVED[section]
    assert page in PAGES, page
    assert sentence in " ".join(PAGES[page].split()), (page, sentence)


def _sh_blocks(text: str) -> list[str]:
    return re.findall(r"```sh\n(.*?)```", text, re.S)


@pytest.mark.parametrize("page", sorted(p for p, t in PAGES.items() if "```sh" in t))
def test_site_shell_snippets_parse(page):
    from heli2dof import cli

    cmds = [c for block in _sh_blocks(PAGES[page]) for c in _commands(block)]
    assert cmds, page
    for args in cmds:
        try:
            ns = cli.build_parser().parse_args(args)
        except SystemExit as exc:  # argparse exits on what it refuses; --version / --help exit 0
            assert exc.code == 0, (page, args)
        else:
            assert ns.func, (page, args)


def test_rig_realism_example_runs(tmp_path):
    block = re.search(r"```sh\n(heli2dof run case1_fair --set 'loop.mode=.*?)```", PAGES["guides/sampled-loop.md"], re.S)
    args = _commands(block.group(1))[0]
    r = subprocess.run([sys.executable, "-m", "heli2dof", *args, "--set", "duration=0.5", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    head = (tmp_path / "o" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert {"y1", "y1_dot", "v1"} <= set(head)


@pytest.mark.parametrize("page", ["guides/gymnasium.md", "guides/python-control.md"])
def test_site_python_snippets_run(page, tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", PAGES[page], re.S)
    assert blocks, page
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, page, "exec"), {})


def test_module_paths_on_the_site_resolve():
    """Every ``heli2dof.x.y`` a page names exists, so a page cannot keep a path a move made stale."""
    from tests.test_module_paths_in_docs_resolve import DOTTED, resolves

    generated = {"REPRODUCTION.md", "COMPARISON.md", "REALISM.md", "ROBUSTNESS.md", "BEYOND.md", "RIG.md"}
    # (the reports are rewritten by make reproduce; their generators are checked in the sources)
    texts = {"README.md": README, **{p: t for p, t in PAGES.items() if p not in generated},
             **{p.name: p.read_text() for p in (ROOT / "docs" / "tutorials").glob("*.py")}}
    stale = [f"{page}: {m.group(0)}" for page, text in texts.items() for m in DOTTED.finditer(text)
             if not resolves(m.group(0).rstrip("."))]
    assert not stale, stale
