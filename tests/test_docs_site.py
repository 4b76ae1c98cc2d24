"""The documentation site: its generated pages follow the code, and `make docs`'s strict build passes."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "tools" / "docs_hooks.py")
hooks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(hooks)


def test_cli_page_has_every_subcommand_and_option():
    from heli2dof.cli import build_parser

    page = hooks.cli_page()
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, parser in sub.choices.items():
        assert f"## heli2dof {name}\n" in page, name
        for action in parser._actions:
            for flag in action.option_strings:
                assert flag in page, (name, flag)


def test_scenario_keys_page_lists_every_key_with_its_meaning():
    from heli2dof import keydoc

    table = hooks.scenario_keys_table()
    for key, _ in keydoc.keys():
        row = next((ln for ln in table.splitlines() if ln.startswith(f"| `{key}` |")), None)
        assert row is not None, key
        assert hooks._cell(keydoc.meaning(key)) in row, key


def test_statuses_and_columns_follow_the_code():
    from heli2dof.controllers.registry import LAWS
    from heli2dof.sim.loop import LOOP_SIGNALS
    from heli2dof.sim.simulate import STATUSES

    statuses = hooks.statuses_table()
    assert all(f"| `{s}` |" in statuses for s in STATUSES)
    columns = hooks.columns_table()
    assert all(f"`{c}`" in columns for c in LOOP_SIGNALS)
    for law, spec in LAWS.items():
        assert f'`controller.law = "{law}"`' in columns and all(f"`{c}`" in columns for c in spec.signals)


def test_claims_are_quoted_from_the_rules():
    from heli2dof.analysis.rules import CLAIM_RULES

    table = hooks.claims_table()
    assert all(f"| {k} | {hooks._cell(v)} |" in table for k, v in CLAIM_RULES.items())


def test_layer_diagram_is_drawn_from_the_pyproject_contract(tmp_path, monkeypatch):
    import tomllib

    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    layers = [c for c in data["tool"]["importlinter"]["contracts"] if c.get("type") == "layers"]
    assert layers, "pyproject.toml declares the layers"
    text = hooks.layers_diagram()
    for contract in layers:
        positions = [text.index(hooks._layer_text(layer)) for layer in contract["layers"]]
        assert positions == sorted(positions), "drawn top to bottom in the declared order"
    # without the declaration the page cannot be built (no silent fallback)
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    monkeypatch.setattr(hooks, "ROOT", tmp_path)
    with pytest.raises(RuntimeError, match="layers"):
        hooks.layers_diagram()


def test_equation_map_finds_the_cited_equations():
    eq = hooks.equation_map()
    assert any(w.startswith("heli2dof.model.time_shift") for w in eq[16])   # the time shift (16)
    assert any(w.startswith("heli2dof.model.barrier") for w in eq[33])      # the barrier's partials (33)
    assert any("backstepping" in w for w in eq[45])                         # the control law (45)
    assert 25 in eq and 26 in eq                                            # "(25)-(26)" counts both
    assert all(1 <= n <= hooks.N_EQUATIONS for n in eq)
    # "omega(0)" is a value, not an equation
    assert not hooks._EQ.search("omega(0) = 0") and hooks._EQ.search("see (16).")


def test_api_page_names_every_public_name_where_it_is_defined():
    import heli2dof

    page = hooks.api_page()
    for name in heli2dof.__all__:
        module, attr = heli2dof._PUBLIC[name]
        assert f"::: heli2dof{module}.{attr}\n" in page, name


def test_unknown_marker_is_an_error():
    assert hooks.fill_markers("a <!-- gen:statuses --> b").startswith("a | status |")
    with pytest.raises(KeyError, match="gen:nonsense"):
        hooks.fill_markers("<!-- gen:nonsense -->")


def test_broken_links_of_the_built_site_are_found(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "index.html").write_text('<a href="../b/">b</a> <img src="x.png"> <a href="https://x.org">')
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "index.html").write_text('<a href="../a/#top">a</a> <a href="../c/">c</a>')
    assert hooks.broken_links(tmp_path) == ["a/index.html: x.png", "b/index.html: ../c/"]


def test_every_page_is_in_the_navigation():
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_multi_constructor("!", lambda loader, suffix, node: None)  # !ENV tags
    config = yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=Loader)

    def walk(nav):
        for item in nav:
            for v in (item.values() if isinstance(item, dict) else [item]):
                yield from (walk(v) if isinstance(v, list) else [v])

    in_nav = set(walk(config["nav"]))
    on_disk = {p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md")}
    on_disk |= {p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs" / "tutorials").glob("*.py")}
    generated = set(hooks.generated_pages())
    assert on_disk | generated == in_nav


def test_strict_build_passes(tmp_path):
    """`make docs` in strict mode (here without executing the tutorials, which test_tutorials runs)."""
    pytest.importorskip("mkdocs", reason="the docs extra is not installed: pip install -e '.[docs]' (make docs does)")
    pytest.importorskip("mkdocstrings")
    pytest.importorskip("mkdocs_jupyter")
    env = {**os.environ, "HELI2DOF_DOCS_EXECUTE": "false", "NO_MKDOCS_2_WARNING": "1",
           "PYTHONPATH": os.pathsep.join(p for p in (str(ROOT / "src"), os.environ.get("PYTHONPATH")) if p)}
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "site" / "reference" / "cli" / "index.html").is_file()
    api = (tmp_path / "site" / "reference" / "api" / "index.html").read_text()
    assert "id=\"heli2dof.sim.simulate.SimulationResult\"" in api or "SimulationResult\"" in api
    assert (tmp_path / "site" / "tutorials" / "01_paper_in_ten_minutes" / "index.html").is_file()
    assert (tmp_path / "site" / "figures" / "case1_fair.png").is_file()
