"""MkDocs hooks: the reference pages generated from the code at build time, so they cannot drift.

Generated pages (added to the site's files, never written into docs/):

* ``reference/cli.md``: every subcommand's ``--help``, from :func:`heli2dof.cli.build_parser`;
* ``reference/api.md``: mkdocstrings directives for every public name of ``heli2dof`` (its
  ``_PUBLIC`` table, so a moved name follows its module) and the extension modules;
* ``changelog.md``: the repository's CHANGELOG.md.

Markers replaced inside hand-written pages (``<!-- gen:NAME -->``):

* ``scenario-keys``: every key with its type, meaning and case 1 value (:mod:`heli2dof.keydoc`,
  the metadata ``heli2dof show`` prints);
* ``statuses``: the statuses of ``sim.simulate.STATUSES``;
* ``columns``: the trajectory.csv columns (the loop's signals and each law's own);
* ``layers``: the layer diagram from the ``layers`` contract in pyproject.toml;
* ``claims``: the claim rules C1-C5 (:data:`heli2dof.analysis.rules.CLAIM_RULES`);
* ``equations``: where each numbered equation of the paper is cited in a docstring.

Everything here is plain text generation; :func:`generated_pages` and :func:`fill_markers` are
what the tests call.
"""

from __future__ import annotations

import ast
import importlib
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
if str(SRC) not in sys.path:  # build from a clone without installing: the source tree's package
    sys.path.insert(0, str(SRC))

MARKER = re.compile(r"<!-- gen:([a-z-]+) -->")

#: Modules documented in full beside the top-level names: the extension points a user codes against.
API_MODULES = (
    ("Your own controller", "heli2dof.controllers.user"),
    ("gymnasium environment", "heli2dof.envs.helicopter"),
    ("python-control", "heli2dof.interop.control"),
    ("Sweeps", "heli2dof.analysis.sweep"),
    ("Paired tests", "heli2dof.analysis.paired"),
    ("Safety metrics", "heli2dof.analysis.safety_metrics"),
)


# ------------------------------------------------------------------ generators
def cli_page() -> str:
    from heli2dof.cli import build_parser

    parser = build_parser()
    parser.prog = "heli2dof"
    out = ["# Command line", "",
           "Generated from the argument parser (`heli2dof.cli.build_parser`) when the site is built: "
           "every subcommand's `--help`, as `heli2dof SUBCOMMAND --help` prints it. The exit "
           "statuses are on [Scenarios and overrides](../guides/scenarios.md#exit-status).", "",
           "```text", _wide(parser.format_help).rstrip(), "```", ""]
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, sp in sub.choices.items():
        out += [f"## heli2dof {name}", "", "```text", _wide(sp.format_help).rstrip(), "```", ""]
    return "\n".join(out)


def _wide(fmt) -> str:
    import os

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps at $COLUMNS: the same text on every machine
    try:
        return fmt()
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def scenario_keys_table() -> str:
    from heli2dof import keydoc, load_scenario

    sc = load_scenario("case1")
    rows = ["| key | type | meaning | case1 |", "|---|---|---|---|"]
    for key, typ in keydoc.keys():
        value = sc
        for part in key.split("."):
            value = getattr(value, part)
        rows.append(f"| `{key}` | {_cell(typ)} | {_cell(keydoc.meaning(key))} | {_cell(_value(value))} |")
    return "\n".join(rows)


def _value(v) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, str):
        return f'"{v}"'
    return repr(v)


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def statuses_table() -> str:
    from heli2dof.sim import simulate

    rows = ["| status | stopped the run early |", "|---|---|"]
    for s in simulate.STATUSES:
        rows.append(f"| `{s}` | {'yes' if s in simulate.STOPPED else 'no'} |")
    old = ", ".join(f"`{k}` -> `{v}`" for k, v in simulate.LEGACY_STATUSES.items())
    return "\n".join(rows) + f"\n\nNames read from older files and mapped by `status_name`: {old}."


def columns_table() -> str:
    from heli2dof.controllers.registry import LAWS
    from heli2dof.sim.loop import LOOP_SIGNALS
    from heli2dof.sim.results import LEADING_COLUMNS

    lines = ["trajectory.csv starts with " + ", ".join(f"`{c}`" for c in LEADING_COLUMNS)
             + " (those the run recorded), then the loop's other signals and the law's own.", "",
             "| source | columns |", "|---|---|",
             "| the loop (every run) | " + ", ".join(f"`{c}`" for c in LOOP_SIGNALS) + " |"]
    for law, spec in LAWS.items():
        sig = ", ".join(f"`{c}`" for c in spec.signals) or "(none)"
        lines.append(f"| `controller.law = \"{law}\"` | {sig} |")
    return "\n".join(lines)


def layers_diagram() -> str:
    """The layers contract of pyproject.toml as a top-to-bottom diagram and a table."""
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    linter = data.get("tool", {}).get("importlinter", {})
    contracts = [c for c in linter.get("contracts", []) if c.get("type") == "layers"]
    if not contracts:
        raise RuntimeError("pyproject.toml has no [[tool.importlinter.contracts]] of type 'layers': "
                           "the architecture page draws its diagram from it")
    out = []
    for c in contracts:
        root = c.get("containers", [linter.get("root_package", "heli2dof")])
        layers = c["layers"]
        out += [f"**{c.get('name', 'layers')}** (container {', '.join(f'`{r}`' for r in root)}, drawn from the "
                "`[tool.importlinter]` contract of pyproject.toml, which `tests/test_layers.py` checks): a module "
                "imports only from its own layer or those below it. In a layer, `a | b` are independent (neither "
                "imports the other) and `a : b` may import each other.", "", "```text"]
        width = max(len(_layer_text(layer)) for layer in layers) + 4
        for i, layer in enumerate(layers):
            text = _layer_text(layer)
            out.append("+" + "-" * width + "+")
            out.append("|" + text.center(width) + "|")
            out.append("+" + "-" * width + "+")
            if i < len(layers) - 1:
                out.append(" " * (width // 2) + " |  imports")
                out.append(" " * (width // 2) + " v")
        out += ["```", ""]
    return "\n".join(out)


def _layer_text(layer: str, root: str = "heli2dof") -> str:
    """One layer as the diagram shows it: module names without the root package, import-linter's
    separators kept ("a | b": independent siblings; "a : b": siblings that may import each other)."""
    parts = re.split(r"\s*([|:])\s*", layer.strip())
    return " ".join(p.removeprefix(f"{root}.") if p not in "|:" else p for p in parts)


_EQ = re.compile(r"(?<![\w.^])\((\d{1,2})\)(?:\s*[-\u2013]\s*\((\d{1,2})\))?")
#: The paper's numbered equations run from (1) to (62).
N_EQUATIONS = 62


def equation_map() -> dict[int, list[str]]:
    """Equation number -> the documented objects whose docstring cites it, e.g. ``(16)`` or ``(25)-(26)``."""
    found: dict[int, set[str]] = {}
    pkg = SRC / "heli2dof"
    for path in sorted(pkg.rglob("*.py")):
        mod = ".".join(path.relative_to(SRC).with_suffix("").parts).removesuffix(".__init__")
        tree = ast.parse(path.read_text())
        for qual, node in _documented(tree, mod):
            doc = ast.get_docstring(node) or ""
            for m in _EQ.finditer(doc):
                lo = int(m.group(1))
                hi = int(m.group(2)) if m.group(2) else lo
                if 1 <= lo <= hi <= N_EQUATIONS and hi - lo <= 10:
                    for n in range(lo, hi + 1):
                        found.setdefault(n, set()).add(qual)
    return {n: sorted(v) for n, v in sorted(found.items())}


def _documented(tree, mod):
    yield mod, tree
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_"):
            yield f"{mod}.{node.name}", node
            if isinstance(node, ast.ClassDef):
                for sub in node.body:
                    if isinstance(sub, ast.FunctionDef) and not sub.name.startswith("_"):
                        yield f"{mod}.{node.name}.{sub.name}", sub


def equations_table() -> str:
    rows = ["| equation | cited in the docstring of |", "|---|---|"]
    for n, where in equation_map().items():
        rows.append(f"| ({n}) | " + ", ".join(f"`{w}`" for w in where) + " |")
    return "\n".join(rows)


def api_page() -> str:
    import heli2dof

    out = ["# Python API", "",
           "Generated from the numpydoc docstrings when the site is built. `import heli2dof` gives "
           "the names below (loaded on first use); the sections after them are the modules a "
           "controller, an agent or a study codes against.", "", "## `heli2dof`", ""]
    for name in heli2dof.__all__:
        module, attr = heli2dof._PUBLIC[name]
        out += [f"::: heli2dof{module}.{attr}", "    options:", "      heading_level: 3",
                f"      show_root_full_path: false", ""]
    for title, module in API_MODULES:
        importlib.import_module(module)  # a moved module fails the build here, by name
        out += [f"## {title}", "", f"::: {module}", "    options:", "      heading_level: 3",
                "      show_root_heading: false", ""]
    return "\n".join(out)


def claims_table() -> str:
    from heli2dof.analysis.rules import CLAIM_RULES

    rows = ["| claim | rule |", "|---|---|"]
    rows += [f"| {k} | {_cell(v)} |" for k, v in CLAIM_RULES.items()]
    return "\n".join(rows)


GENERATED_MARKERS = {
    "claims": claims_table,
    "scenario-keys": scenario_keys_table,
    "statuses": statuses_table,
    "columns": columns_table,
    "layers": layers_diagram,
    "equations": equations_table,
}


def generated_pages() -> dict[str, str]:
    """Site path -> content of every page generated whole."""
    return {"reference/cli.md": cli_page(), "reference/api.md": api_page(),
            "changelog.md": (ROOT / "CHANGELOG.md").read_text()}


def fill_markers(markdown: str) -> str:
    """``markdown`` with every ``<!-- gen:NAME -->`` replaced by its generated text (unknown: an error)."""
    def one(m):
        name = m.group(1)
        if name not in GENERATED_MARKERS:
            raise KeyError(f"unknown generated section <!-- gen:{name} -->; known: {sorted(GENERATED_MARKERS)}")
        return GENERATED_MARKERS[name]()

    return MARKER.sub(one, markdown)


# ------------------------------------------------------------------ MkDocs events
def on_files(files, config):
    from mkdocs.structure.files import File

    for path, content in generated_pages().items():
        files.append(File.generated(config, path, content=content))
    return files


def on_page_markdown(markdown, page, config, files):
    return fill_markers(markdown)


_HREF = re.compile(r'(?:href|src)="([^"#?]+)[^"]*"')


def broken_links(site: Path) -> list[str]:
    """``page: target`` for every relative link or image of the built site whose target is missing.

    MkDocs validates the links of Markdown pages; the tutorials are rendered from notebooks,
    whose links it does not see, so the built HTML is checked as a whole.
    """
    bad = []
    for page in sorted(site.rglob("*.html")):
        for target in _HREF.findall(page.read_text(errors="replace")):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith(("/", "data:")):
                continue
            dest = (page.parent / target).resolve()
            if not (dest.is_file() or (dest / "index.html").is_file()):
                bad.append(f"{page.relative_to(site)}: {target}")
    return bad


def on_post_build(config):
    import logging

    log = logging.getLogger("mkdocs.hooks.heli2dof")
    for item in broken_links(Path(config["site_dir"])):
        log.warning("broken link in the built site: %s", item)  # strict mode turns this into a failure
