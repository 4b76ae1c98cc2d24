"""The safety-metrics table of docs/COMPARISON.md, docs/ROBUSTNESS.md and BEYOND's RL section
(one row per group of runs).

The metrics are :mod:`heli2dof.analysis.safety_metrics` (safe-control-gym's definitions; a
stopped run counts as a failure), one column each.
"""

from __future__ import annotations

from ..analysis.safety_metrics import safety_summary
from ..sim.results import fmt

HEAD = ("runs", "stopped", "failure rate (violation or stop)", "violating samples per run (mean, std)",
        "RMSE (pitch / yaw, rad)", "worst-case RMSE (worst half; pitch / yaw, rad)")

#: What a row says for a controller that was not run on the group's scenario because it has no
#: trained policy there (the learned baseline ``rl``, trained per scenario).
NO_POLICY = "no policy"

#: How the table's columns are computed, for the documents' text.
DEFINITIONS = ("Safety metrics as safe-control-gym reports them (`heli2dof.analysis.safety_metrics`, the one "
               "definition every table uses): the failure rate is the share of runs that violated the constraint "
               "(worst violation > 0 on either axis at any plant step of [T_x, T_y)) or stopped before their "
               "duration (`stopped`: out of the rig's range, diverged, a singular barrier; the constraint is judged "
               "on [T_x, T_y) only, so a run that stops before it would otherwise read as safe); violating samples "
               "per run is `violation_steps` (steps outside the scenario's constraint, plus the step that stops a "
               "barrier controller); RMSE is each run's root-mean-square tracking error, averaged over the runs (a "
               "stopped run's over its samples before the stop); the worst-case RMSE is the mean of the worst half "
               "of the runs' RMSEs (safe-control-gym's `compute_cvar(rmse, 0.5)`, `-` with fewer than two runs). "
               f"`{NO_POLICY}`: the learned baseline `rl` has no trained policy for that scenario and did not run.")


def safety_row(name: str, runs) -> str:
    """One Markdown row: the safety metrics of ``runs``, or ``runs`` itself when it is a reason
    (a string such as :data:`NO_POLICY`) why there are none."""
    if isinstance(runs, str):
        return f"| {name} | {runs} |" + " - |" * (len(HEAD) - 1)
    s = safety_summary(runs)
    wc = "-" if s["worst_case_rmse"] is None else fmt(s["worst_case_rmse"], 3)
    return (f"| {name} | {s['runs']} | {s['stopped']} | {s['failure_rate']:.2f} | {s['violation_steps_mean']:.4g}, "
            f"{s['violation_steps_std']:.4g} | {fmt(s['rmse_mean'], 3)} | {wc} |")


def safety_table(groups: dict, label: str = "controller") -> list[str]:
    """Markdown lines: one row per ``{name: [metrics dict, ...]}`` (empty groups left out).

    Parameters
    ----------
    groups : dict
        Row label -> the runs' metrics (:func:`heli2dof.analysis.metrics.compute`, or any
        dictionaries with ``status``, ``worst_violation``, ``violation_steps`` and ``rmse``), or
        a string saying why that row has no runs (:data:`NO_POLICY`).
    label : str
        The first column's heading.
    """
    lines = [f"| {label} | " + " | ".join(HEAD) + " |", "|" + "---|" * (len(HEAD) + 1)]
    lines += [safety_row(name, runs) for name, runs in groups.items() if runs]
    return lines
