"""Every ``heli2dof.x.y`` path that the sources name (docstrings, comments, the text the report
generators write into docs/*.md, the shipped scenarios' headers) resolves to a real module or
attribute, and every ``tests/test_*.py`` they name exists: no stale reference survives a move."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

import heli2dof

SRC = Path(heli2dof.__file__).resolve().parent
TESTS = SRC.parents[1] / "tests"
# a dotted path, not a file name such as .heli2dof.lock or heli2dof/analysis/variants.py
DOTTED = re.compile(r"(?<![\w./-])heli2dof(?:\.[A-Za-z_]\w*)+")
TEST_FILE = re.compile(r"(?<![\w/])tests/(test_\w+\.py)")


def resolves(dotted: str) -> bool:
    """Whether ``dotted`` is an importable module followed by attributes that exist."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for name in parts[i:]:
            if not hasattr(obj, name):
                return False
            obj = getattr(obj, name)
        return True
    return False


def _mentions(pattern):
    for path in sorted(SRC.rglob("*")):
        if path.suffix in (".py", ".toml"):
            text = path.read_text(encoding="utf-8")
            for m in pattern.finditer(text):
                yield f"{path.relative_to(SRC)}:{text.count(chr(10), 0, m.start()) + 1}", m


def test_every_dotted_module_path_in_the_sources_resolves():
    stale = [f"{where}: {m.group(0)}" for where, m in _mentions(DOTTED) if not resolves(m.group(0))]
    assert not stale, "stale module paths:\n" + "\n".join(stale)


def test_every_test_file_the_sources_name_exists():
    missing = [f"{where}: {m.group(0)}" for where, m in _mentions(TEST_FILE) if not (TESTS / m.group(1)).is_file()]
    assert not missing, "named test files that do not exist:\n" + "\n".join(missing)


@pytest.mark.parametrize("dotted, real", [("heli2dof.feasibility", False), ("heli2dof.reference", False),
                                          ("heli2dof.comparison_report.starts", False),
                                          ("heli2dof.analysis.feasibility.check", True),
                                          ("heli2dof.reports.comparison.starts", True),
                                          ("heli2dof.scenario.config.Scenario.n_steps", True)])
def test_the_check_tells_a_stale_path_from_a_real_one(dotted, real):
    assert resolves(dotted) is real
    assert DOTTED.fullmatch(dotted) and not DOTTED.search(".heli2dof.lock") and not DOTTED.search("heli2dof/x.py")
