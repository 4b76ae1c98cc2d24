"""The tutorials (docs/tutorials/*.py, jupytext percent format) execute from top to bottom, each
within its time budget, so the notebooks the site renders cannot rot."""

import os
import time
from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext", reason="the tutorials need the test extra: pip install -e '.[test]'")
nbclient = pytest.importorskip("nbclient", reason="the tutorials need the test extra: pip install -e '.[test]'")
pytest.importorskip("ipykernel", reason="the tutorials need the test extra: pip install -e '.[test]'")

TUTORIALS = sorted((Path(__file__).resolve().parents[1] / "docs" / "tutorials").glob("[0-9][0-9]_*.py"))
#: Each tutorial runs in about a minute on the project's 2-core machine (the issue's budget); the
#: test allows twice that for a loaded machine.
BUDGET_S = 120


def test_there_are_four_tutorials():
    assert len(TUTORIALS) >= 4, [t.name for t in TUTORIALS]


# slow (1.5-3 min each on a loaded 2-core machine, a fifth of `make test`): CI's `make docs` executes every tutorial too
# (mkdocs-jupyter, allow_errors: false), so a tutorial that fails still fails CI; this test adds
# the time budget and the rule that a tutorial writes only into its own folder (`make test-all`)
@pytest.mark.slow
@pytest.mark.parametrize("path", TUTORIALS, ids=lambda p: p.stem)
def test_tutorial_executes(path, tmp_path, monkeypatch):
    nb = jupytext.read(path)
    assert any(c.cell_type == "markdown" for c in nb.cells) and any(c.cell_type == "code" for c in nb.cells)
    env_src = str(Path(__file__).resolve().parents[1] / "src")  # the kernel imports this checkout's heli2dof
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (env_src, os.environ.get("PYTHONPATH")) if p))
    client = nbclient.NotebookClient(nb, timeout=BUDGET_S, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    t0 = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - t0
    assert elapsed < BUDGET_S, f"{path.name} took {elapsed:.0f} s"
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    assert not list(tmp_path.iterdir()), "a tutorial writes only into its own temporary folder"
