"""The code stays readable: no module over about 600 lines, no function over about 100 lines,
outside the compiled kernels (``@kernel``, numba) and the paper's law, unless the module's
docstring gives the one-line reason (a line ``Long: NAME - why``)."""

from __future__ import annotations

import ast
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
