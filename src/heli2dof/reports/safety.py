"""The safety-metrics table of docs/COMPARISON.md and docs/ROBUSTNESS.md (one row per group of runs).

The metrics are :mod:`heli2dof.analysis.safety_metrics` (safe-control-gym's definitions).
"""

from __future__ import annotations

from ..analysis.safety_metrics import safety_summary
from ..sim.results import fmt

HEAD = ("runs", "failure rate", "violating samples per run (mean, std)", "RMSE (pitch / yaw, rad)",
        "worst-case RMSE (worst half; pitch / yaw, rad)")

#: How the table's columns are computed, for the documents' text.
DEFINITIONS = ("Safety metrics as safe-control-gym reports them (`heli2dof.analysis.safety_metrics`): the failure "
               "rate is the share of runs with any constraint violation (worst violation > 0 on either axis at any "
               "plant step); violating samples per run is `violation_steps` (steps outside the scenario's "
               "constraint, plus the step that stops a barrier controller); RMSE is each run's root-mean-square "
               "tracking error, averaged over the runs; the worst-case RMSE is the mean of the worst half of the "
               "runs' RMSEs (safe-control-gym's `compute_cvar(rmse, 0.5)`, `-` with fewer than two runs). A "
               "barrier controller stops where it leaves its domain, so its RMSE is over the samples before.")


def safety_table(groups: dict, label: str = "controller") -> list[str]:
    """Markdown lines: one row per ``{name: [metrics dict, ...]}`` (empty groups left out).

    Parameters
    ----------
    groups : dict
        Row label -> the runs' metrics (:func:`heli2dof.analysis.metrics.compute`, or any
        dictionaries with ``worst_violation``, ``violation_steps`` and ``rmse``).
    label : str
        The first column's heading.
    """
    lines = [f"| {label} | " + " | ".join(HEAD) + " |", "|" + "---|" * (len(HEAD) + 1)]
    for name, runs in groups.items():
        if not runs:
            continue
        s = safety_summary(runs)
        wc = "-" if s["worst_case_rmse"] is None else fmt(s["worst_case_rmse"], 3)
        lines.append(f"| {name} | {s['runs']} | {s['failure_rate']:.2f} | {s['violation_steps_mean']:.4g}, "
                     f"{s['violation_steps_std']:.4g} | {fmt(s['rmse_mean'], 3)} | {wc} |")
    return lines
