"""Golden-file regression of a short case-1 run (1 s, every 100th step, every column it holds).

Regenerate deliberately, after a change that is meant to alter results, with
``HELI2DOF_REGEN_GOLDEN=1 pytest tests/test_golden.py`` and say why in the commit.
"""

import csv
import os
from pathlib import Path

import numpy as np

from heli2dof import load_scenario, simulate
from heli2dof.sim.results import csv_columns, write_trajectory

GOLDEN = Path(__file__).parent / "golden" / "case1_1s.csv"
OVERRIDES = ["duration=1", "record_every=100"]


def test_case1_short_matches_golden(tmp_path):
    r = simulate(load_scenario("case1", OVERRIDES))
    if os.environ.get("HELI2DOF_REGEN_GOLDEN"):
        write_trajectory(r, GOLDEN)
    with open(GOLDEN) as fh:
        rows = list(csv.reader(fh))
    # The golden file predates the component loop (which added y, v columns and orders the
    # controller's own signals last): every column it holds must still be there, unchanged.
    assert set(rows[0]) <= set(csv_columns(r))
    want = np.array(rows[1:], dtype=float)
    got = np.column_stack([r[c] for c in rows[0]])
    assert got.shape == want.shape
    # 10 significant digits are stored; allow for LLVM/libm differences across machines.
    np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-9)
