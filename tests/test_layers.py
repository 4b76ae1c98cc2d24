"""The layer contract of pyproject.toml ``[tool.importlinter]``, checked on every import statement.

Every ``import`` and ``from ... import`` in ``src/heli2dof`` counts, including those inside
functions (a lazy import is still a dependency). The checks: no module imports from a layer
above its own, siblings marked independent (``a | b``) do not import each other, every module
belongs to a layer, and there is no import cycle between files (within a layer either).
"""

from __future__ import annotations

import ast
import shutil
import sys
from collections import defaultdict
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = "heli2dof"


def declared_layers(pyproject: Path = ROOT / "pyproject.toml") -> list[tuple[list[str], bool]]:
    """The contract's layers, top first: ``(modules, independent)`` each."""
    contract = tomllib.loads(pyproject.read_text())["tool"]["importlinter"]["contracts"][0]
    assert contract["type"] == "layers"
    out = []
    for layer in contract["layers"]:
        sep = "|" if "|" in layer else ":"
        out.append(([m.strip() for m in layer.split(sep)], sep == "|"))
    return out


def module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(src: Path = SRC) -> dict[str, set[str]]:
    """Module -> the heli2dof modules (or ``module.name`` for ``from pkg import name``) it imports."""
    out: dict[str, set[str]] = defaultdict(set)
    for path in sorted((src / PACKAGE).rglob("*.py")):
        mod = module_name(path, src)
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                out[mod].update(a.name for a in node.names if a.name.split(".")[0] == PACKAGE)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.split(".")[0] != PACKAGE:
                    continue
                # ``from heli2dof.sim import results``: results may be a module of sim
                out[mod].update(f"{target}.{a.name}" for a in node.names)
        out.setdefault(mod, set())
    return out


def _owner(name: str, modules: set[str]) -> str | None:
    """The longest existing module prefix of ``name`` (``heli2dof.sim.results.write_run`` -> ``heli2dof.sim.results``)."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        cand = ".".join(parts[:k])
        if cand in modules:
            return cand
    return None


def layer_of(mod: str, layers) -> tuple[int, str] | None:
    """``(index from the top, sibling)`` of the layer that holds ``mod``."""
    for i, (members, _) in enumerate(layers):
        for m in members:
            if mod == m or mod.startswith(m + "."):
                return i, m
    return None


def violations(src: Path = SRC, layers=None) -> list[str]:
    layers = declared_layers() if layers is None else layers
    graph = imports(src)
    modules = set(graph)
    found = []
    for mod, targets in sorted(graph.items()):
        if mod == PACKAGE:  # the package root re-exports the public API lazily: the top of everything
            continue
        here = layer_of(mod, layers)
        if here is None:
            found.append(f"{mod}: in no layer of the contract")
            continue
        for name in sorted(targets):
            target = _owner(name, modules)
            if target is None or target == mod:
                continue
            if target == PACKAGE:
                found.append(f"{mod} imports from the package root ({name}): import from the defining module")
                continue
            there = layer_of(target, layers)
            if there is None:
                continue  # reported as a module in no layer
            if there[0] < here[0]:
                found.append(f"{mod} imports {target}: upward ({layers[here[0]][0]} -> {layers[there[0]][0]})")
            elif there[0] == here[0] and layers[here[0]][1] and there[1] != here[1]:
                found.append(f"{mod} imports {target}: independent siblings {here[1]} and {there[1]}")
    return sorted(set(found))


def file_cycles(src: Path = SRC) -> list[list[str]]:
    """Strongly connected components (size > 1) of the module import graph (Tarjan)."""
    graph = imports(src)
    modules = set(graph)
    edges = {m: {t for t in (_owner(n, modules) for n in ts) if t and t != m and t != PACKAGE}
             for m, ts in graph.items()}
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_no_module_imports_from_a_higher_layer_even_inside_functions():
    assert violations() == []


def test_no_import_cycle_between_files():
    assert file_cycles() == []


def test_no_import_cycle_between_packages():
    graph = imports(SRC)
    modules = set(graph)

    def pkg(m):
        return ".".join(m.split(".")[:2])

    edges = defaultdict(set)
    for m, ts in graph.items():
        for n in ts:
            t = _owner(n, modules)
            if t and t != PACKAGE and m != PACKAGE and pkg(t) != pkg(m):
                edges[pkg(m)].add(pkg(t))
    # a package graph without cycles has a topological order
    seen, done = set(), []

    def dfs(v, path):
        assert v not in path, f"package cycle: {' -> '.join([*path, v])}"
        if v in seen:
            return
        seen.add(v)
        for w in sorted(edges[v]):
            dfs(w, [*path, v])
        done.append(v)

    for v in sorted(edges):
        dfs(v, [])


def _copy(tmp_path: Path) -> Path:
    src = tmp_path / "src"
    shutil.copytree(SRC / PACKAGE, src / PACKAGE, ignore=shutil.ignore_patterns("__pycache__"))
    return src


def test_an_upward_import_inside_a_function_is_caught(tmp_path):
    src = _copy(tmp_path)
    plant = src / PACKAGE / "model" / "plant.py"
    plant.write_text(plant.read_text() + "\n\ndef _sneaky():\n    from ..cli import main\n    return main\n")
    assert any("heli2dof.model.plant imports heli2dof.cli: upward" in v for v in violations(src))


def test_an_import_between_independent_siblings_is_caught(tmp_path):
    src = _copy(tmp_path)
    env = src / PACKAGE / "envs" / "__init__.py"
    env.write_text(env.read_text() + "\nfrom ..rig import twin  # noqa\n")
    assert any("independent siblings heli2dof.envs and heli2dof.rig" in v for v in violations(src))


def test_a_cycle_between_two_files_of_one_layer_is_caught(tmp_path):
    src = _copy(tmp_path)
    a, b = src / PACKAGE / "model" / "plant.py", src / PACKAGE / "model" / "barrier.py"
    a.write_text(a.read_text() + "\nfrom . import barrier  # noqa\n")
    b.write_text(b.read_text() + "\n\ndef _back():\n    from . import plant\n    return plant\n")
    assert ["heli2dof.model.barrier", "heli2dof.model.plant"] in file_cycles(src)


def test_a_new_module_outside_every_layer_is_caught(tmp_path):
    src = _copy(tmp_path)
    (src / PACKAGE / "stray.py").write_text("x = 1\n")
    assert "heli2dof.stray: in no layer of the contract" in violations(src)


@pytest.mark.parametrize("name", ["numba", "gymnasium", "numpy", "matplotlib"])
def test_importing_the_package_loads_no_heavy_dependency(name):
    import subprocess

    code = f"import heli2dof, sys; print({name!r} in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_import_linter_keeps_the_same_contract():
    """The contract read by import-linter itself (the `test` extra installs it)."""
    import subprocess

    tool = Path(sys.executable).with_name("lint-imports")
    if not tool.exists():
        pytest.skip("import-linter is not installed (pip install -e '.[test]')")
    out = subprocess.run([str(tool), "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "1 kept, 0 broken" in out.stdout
