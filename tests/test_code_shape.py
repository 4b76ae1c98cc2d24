"""The code stays readable: no module over about 600 lines, no function over about 100 lines,
outside the compiled kernels (``@kernel``, numba) and the paper's law, unless the module's
docstring gives the one-line reason (a line ``Long: NAME - why``); and every public name has
a docstring of its own."""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "heli2dof"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 100


def _reasons(tree: ast.Module) -> set[str]:
    doc = ast.get_docstring(tree) or ""
    return {line.split("Long:", 1)[1].split("-", 1)[0].strip() for line in doc.splitlines() if "Long:" in line}


def _compiled(node) -> bool:
    """Decorated ``@kernel`` or ``@njit(...)``: compiled by numba, written as one frame for speed."""
    names = {getattr(d, "id", None) or getattr(getattr(d, "func", None), "id", None) for d in node.decorator_list}
    return bool(names & {"kernel", "njit"})


def too_long(src: Path = SRC) -> list[tuple[str, int]]:
    """``(module or "module: function()", lines)`` of everything over the limits without a reason."""
    found = []
    for path in sorted(src.rglob("*.py")):
        text = path.read_text()
        tree = ast.parse(text)
        allowed = _reasons(tree)
        rel = path.relative_to(src.parent)
        if text.count("\n") > MAX_MODULE_LINES and "module" not in allowed:
            found.append((f"{rel}", text.count("\n")))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _compiled(node):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES and node.name not in allowed:
                    found.append((f"{rel}: {node.name}()", n))
    return found


def test_no_long_module_or_function_without_a_stated_reason():
    assert too_long() == []


def test_a_long_function_is_caught_and_a_stated_reason_accepted(tmp_path):
    pkg = tmp_path / "heli2dof"
    pkg.mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES + 1))
    (pkg / "a.py").write_text(f'"""A module."""\n\n\ndef long_one():\n{body}\n')
    assert too_long(pkg) == [("heli2dof/a.py: long_one()", MAX_FUNCTION_LINES + 1 + 1)]
    (pkg / "a.py").write_text(f'"""A module.\n\nLong: long_one - one frame on purpose.\n"""\n\n\ndef long_one():\n{body}\n')
    assert too_long(pkg) == []


def _public_module(rel: Path) -> bool:
    """No part of the path (relative to the package) starts with ``_``, ``__init__.py`` aside."""
    return not any(part.startswith("_") and part != "__init__.py" for part in rel.parts)


def undocumented(src: Path = SRC) -> list[str]:
    """``path:line name`` of every public name without a docstring: the module-level functions and
    classes not starting with ``_``, and the methods and properties not starting with ``_`` of those
    classes, in the modules of :func:`_public_module`. An override gets no pass: what the base
    method's docstring says is not what this implementation does."""
    defs = (ast.FunctionDef, ast.AsyncFunctionDef)
    found = []
    for path in sorted(src.rglob("*.py")):
        if not _public_module(path.relative_to(src)):
            continue
        rel = path.relative_to(src.parent)
        for node in ast.parse(path.read_text()).body:
            if not isinstance(node, (*defs, ast.ClassDef)) or node.name.startswith("_"):
                continue
            if ast.get_docstring(node) is None:
                found.append(f"{rel}:{node.lineno} {node.name}")
            if isinstance(node, ast.ClassDef):
                found += [f"{rel}:{m.lineno} {node.name}.{m.name}" for m in node.body
                          if isinstance(m, defs) and not m.name.startswith("_") and ast.get_docstring(m) is None]
    return found


def test_every_public_name_has_a_docstring():
    missing = undocumented()
    assert not missing, f"{len(missing)} public names without a docstring:\n" + "\n".join(missing)


def test_a_public_name_without_a_docstring_is_caught_and_private_ones_are_not(tmp_path):
    pkg = tmp_path / "heli2dof"
    (pkg / "_private").mkdir(parents=True)
    (pkg / "__init__.py").write_text("def top():\n    pass\n")
    (pkg / "_hidden.py").write_text("def f():\n    pass\n")
    (pkg / "_private" / "m.py").write_text("def f():\n    pass\n")
    (pkg / "a.py").write_text(textwrap.dedent('''\
        """A module."""


        class Base:
            """A base."""

            def step(self):
                """Base step."""


        class Child(Base):
            """A child."""

            def step(self):
                return 1

            @property
            def value(self):
                return 2

            def _helper(self):
                pass

            def __init__(self):
                pass


        class _Private:
            def step(self):
                pass


        def _helper():
            pass


        def documented():
            """Yes."""


        async def fetch():
            pass
        '''))
    assert undocumented(pkg) == ["heli2dof/__init__.py:1 top", "heli2dof/a.py:14 Child.step",
                                 "heli2dof/a.py:18 Child.value", "heli2dof/a.py:41 fetch"]
