"""``heli2dof reproduce``: the paper's experiments, written to one folder.

Writes ``fig2_time_shift.png/.pdf`` (Fig. 2), one folder per case of Section IV as
printed (``case1/``, ``case2/``, ``case3/``: the files of ``heli2dof run``) and
``summary.md`` with one metrics row per case.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

CASES = ("case1", "case2", "case3")


def reproduce(out: Path, overrides=(), log: Callable[[str], None] = print) -> dict[str, dict]:
    """Run Fig. 2 and cases 1-3; returns the metrics by case."""
    import matplotlib.pyplot as plt

    from . import plots, scenario
    from .cli import run_scenario
    from .results import summary_table

    out.mkdir(parents=True, exist_ok=True)
    plt.close(plots.plot_time_shift(out / "fig2_time_shift"))
    log(f"fig2: wrote {out}/fig2_time_shift.png")
    rows = {}
    for case in CASES:
        sc = scenario.load(case, overrides)
        rows[case] = run_scenario(sc, out / case)
    lines = [
        "# heli2dof reproduce: cases 1-3 of Section IV as printed",
        "",
        "Each row comes from `heli2dof run <case>` on the shipped scenario"
        + (f" with `--set {' --set '.join(overrides)}`" if overrides else "") + ".",
        "Errors are the tracking errors z1 = x1 - x_d (rad); 'saturated share' is the fraction of",
        "samples with the commanded input beyond a bound. A run that leaves the barrier's domain",
        "stops there: its metrics cover the simulated part only.",
        "",
        summary_table(list(rows.values())),
    ]
    (out / "summary.md").write_text("\n".join(lines))
    log(f"summary: wrote {out}/summary.md")
    return rows
