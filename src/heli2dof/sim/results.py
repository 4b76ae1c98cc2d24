"""Result files of one run: trajectory.csv, metrics.json, scenario.toml, figure.png/.pdf.

Files are written to a unique temporary name and renamed, so an interrupted write never leaves
a truncated file under the final name; the folder is locked and marked while the set is
written (:mod:`heli2dof.storage`). A run that stopped early (constraint violated,
diverged) is written the same way, with the samples before the event; no NaN appears.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .. import storage
from ..analysis import metrics as _metrics
from ..scenario import files as _scenario
from .simulate import AXES, SimulationResult

#: The leading columns of trajectory.csv, in this order; every other signal follows.
LEADING_COLUMNS = ("t", "theta", "psi", "theta_d", "psi_d", "e11", "e12", "u1", "u2", "su1", "su2", "omega")


def csv_columns(result: SimulationResult) -> list[str]:
    """The columns of trajectory.csv: those of :data:`LEADING_COLUMNS` the run recorded, then every other signal."""
    have = list(result.columns)
    lead = [c for c in LEADING_COLUMNS if c in have]
    return [*lead, *(c for c in have if c not in lead)]


def atomic_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (unique temporary file, then rename)."""
    storage.write_text(Path(path), text)


def write_trajectory(result: SimulationResult, path: Path) -> None:
    """trajectory.csv with a header row, written atomically; refuses to write a non-finite value."""
    cols = csv_columns(result)
    data = np.column_stack([result[c] for c in cols]) if cols else np.zeros((0, 0))
    if not np.all(np.isfinite(data)):
        raise ValueError("internal error: non-finite value in trajectory")
    with storage.atomic_path(path, "w") as fh:
        np.savetxt(fh, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")


def write_json(obj, path: Path) -> None:
    """JSON without NaN or Infinity (``allow_nan=False``), written atomically."""
    text = json.dumps(obj, indent=2, allow_nan=False) + "\n"
    storage.write_text(path, text)


def rerun_command(command: str, target: str, out: Path, options: list[str]) -> str:
    """``heli2dof COMMAND TARGET --out OUT OPTIONS...``, quoted for a POSIX shell: the command a
    folder records as the one that reruns it (TARGET is usually the folder's own scenario.toml)."""
    import shlex

    return " ".join(["heli2dof", command, shlex.quote(target), "--out", shlex.quote(str(out)),
                     *map(shlex.quote, options)])


def loop_text(scenario) -> str:
    """``continuous`` or ``sampled at 1000 Hz``: the loop a run of ``scenario`` ran in."""
    return "continuous" if scenario.loop.mode == "continuous" else f"sampled at {scenario.loop.rate:g} Hz"


#: The files of one run, in the order they are written; metrics.json last.
RUN_FILES = ("trajectory.csv", "figure.png", "figure.pdf", "scenario.toml", "metrics.json")


def _short(x: float) -> str:
    """``4.2e7`` rather than ``4.2e+07``; ``76.3`` as is."""
    s = f"{x:.2g}" if abs(x) >= 1e4 else f"{x:.3g}"
    if "e" in s:
        mant, exp = s.split("e")
        s = f"{mant}e{int(exp)}"
    return s


def constraint_phrase(result: SimulationResult, m: dict) -> str | None:
    """What the output constraint did over ``[T_x, T_y)`` (from ``constraint_met``), e.g.
    ``constraint not met: worst violation 0.6 rad on pitch from t = 10.2 s``; None without a
    constrained period."""
    from .simulate import constrained_period

    c = result.scenario.constraint
    met = m.get("constraint_met")
    if constrained_period(result.scenario) is None:
        return None
    if met is True:
        return f"constraint met over [{c.T_x:g}, {c.T_y:g}) s"
    if met is False:
        wv = m["worst_violation"]
        ax = 0 if wv[0] >= wv[1] else 1
        return (f"constraint not met: worst violation {_short(wv[ax])} rad on {AXES[ax]}, first at "
                f"t = {m['first_violation_time']:.4g} s")
    if result.event_time is not None and result.event_time < c.T_x:
        return f"constraint undecided (stopped before T_x = {c.T_x:g} s)"
    return "constraint undecided (stopped inside [T_x, T_y) before any violation)"


def headline(result: SimulationResult, m: dict | None = None) -> str:
    """One line that says what happened, beyond ``status``.

    For example ``completed (50 s); constraint not met: worst violation 0.6 rad on pitch from
    t = 10.2 s; max |e| 75.9 rad on pitch; command peaked at 4.1e7 V against a 24 V limit`` or
    ``stopped at t = 4.51 s of 50 s: pitch barrier singular (omega z1 past its bound by 0.0012 rad);
    constraint undecided (stopped before T_x = 10 s); ...``.
    """
    m = _metrics.compute(result) if m is None else m
    sc = result.scenario
    st = result.status
    if st == "completed":
        parts = [f"completed ({_short(result.end_time)} s)"]
    elif st == "barrier_singular":
        amount = "" if result.event_amount is None else f" (omega z1 past its bound by {_short(result.event_amount)} rad)"
        parts = [f"stopped at t = {result.event_time:.4g} s of {sc.duration:g} s: "
                 f"{result.event_axis} barrier singular{amount}"]
    elif st == "out_of_range":
        i = AXES.index(result.event_axis)
        lo, hi = (sc.plant.pitch_range, sc.plant.yaw_range)[i]
        parts = [f"stopped at t = {result.event_time:.4g} s of {sc.duration:g} s: {result.event_axis} angle "
                 f"{_short(result.event_amount)} rad outside the rig's range [{lo:.4g}, {hi:.4g}]"]
    elif st == "diverged":
        parts = [f"stopped at t = {result.event_time:.4g} s of {sc.duration:g} s: diverged (non-finite state)"]
    elif st == "safety_stop":
        when = "" if result.event_time is None else f" at t = {result.event_time:.4g} s of {sc.duration:g} s"
        parts = [f"safety stop{when}: {result.message or 'no reason recorded'}"]
    elif st == "controller_error":
        when = "" if result.event_time is None else f"at t = {result.event_time:.4g} s of {sc.duration:g} s"
        msg = getattr(result, "message", None)
        parts = [f"stopped {when}: controller error" + (f" ({msg})" if msg else "")]
    else:
        parts = [st]
    said = constraint_phrase(result, m)
    if said:
        parts.append(said)
    e = m.get("max_abs_error")
    if e and None not in e:
        ax = 0 if e[0] >= e[1] else 1
        parts.append(f"max |e| {_short(e[ax])} rad on {AXES[ax]}" + (" before it" if st != "completed" else ""))
    u, frac = m.get("max_abs_u"), m.get("saturation_fraction")
    bounds = [max(abs(lo), abs(hi)) for lo, hi in zip(sc.plant.u_min, sc.plant.u_max)]
    if u and None not in u:
        wound = [i for i in (0, 1) if math.isfinite(bounds[i]) and u[i] > 10 * bounds[i]]
        if wound:
            i = max(wound, key=lambda j: u[j] / bounds[j])
            parts.append(f"command peaked at {_short(u[i])} V against a {bounds[i]:g} V limit")
        elif frac and max(frac) > 0:
            parts.append(f"input saturated {100 * max(frac):.0f} % of the time")
    return "; ".join(parts)


def write_run(result: SimulationResult, out_dir: str | Path, figure: bool = True, extra: dict | None = None) -> dict:
    """Write every result file of ``result`` into ``out_dir``; returns the metrics.

    ``extra``: keys added to metrics.json (the timing of a real-time run, :mod:`heli2dof.rig`; the
    command that reruns the run, the Python controller's path and hash); its ``command`` also heads
    scenario.toml as a comment, so the scenario file says which controller ran on it.

    The folder is locked and marked ``.incomplete`` while the set is written (see
    :mod:`heli2dof.storage`); the previous set in it is replaced as a whole.
    """
    out = Path(out_dir)
    with storage.OutputFolder(out, RUN_FILES, what="output folder") as folder:
        m = _metrics.compute(result)
        m["summary"] = headline(result, m)
        if result.traceback:  # the user's controller raised: where, for its author
            m["controller_traceback"] = result.traceback
        m.update(extra or {})
        toml = _scenario.dumps(_scenario.to_dict(result.scenario))
        if result.controller is not None:
            toml = (f"# run with the Python controller {result.controller} (not controller.law)"
                    + (f", sha256 {m['controller_sha256']}" if m.get("controller_sha256") else "")
                    + (f":\n# {m['command']}" if m.get("command") else "") + "\n" + toml)
        fig = None
        if figure:
            from ..reports import plots

            fig = plots.plot_run(result, metrics=m)
        try:
            with folder.writing():
                write_trajectory(result, out / "trajectory.csv")
                if fig is not None:
                    from ..reports import plots

                    plots.save(fig, out / "figure")
                storage.write_text(out / "scenario.toml", toml)
                write_json(m, out / "metrics.json")
        finally:
            if fig is not None:
                import matplotlib.pyplot as plt

                plt.close(fig)
    return m


#: The files of ``heli2dof feasibility``; feasibility.json last.
FEASIBILITY_FILES = ("feasibility.png", "feasibility.pdf", "feasibility.json")


def write_feasibility(report, out_dir: str | Path, extra: dict | None = None) -> tuple[dict, object]:
    """feasibility.json and feasibility.png/.pdf of a feasibility report, as one locked set.

    Returns ``(json, figure)``; the caller closes the figure. ``extra`` is merged into the JSON.
    """
    from ..reports import plots

    out = Path(out_dir)
    with storage.OutputFolder(out, FEASIBILITY_FILES, what="output folder") as folder:
        j = {**report.to_json(), **(extra or {})}
        fig = plots.plot_feasibility(report)
        with folder.writing():
            plots.save(fig, out / "feasibility")
            write_json(j, out / "feasibility.json")
    return j, fig


def fmt(v, digits: int = 4) -> str:
    """A value for a Markdown table: ``-`` for None, ``a / b`` for per-axis pairs."""
    if v is None:
        return "-"
    if isinstance(v, (list, tuple)):
        return " / ".join(fmt(x, digits) for x in v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:.{digits}g}"
    return str(v)


SUMMARY_COLUMNS = (
    ("scenario", "scenario"), ("status", "status"), ("event_time", "stopped at (s)"),
    ("constraint_met", "constraint met"), ("worst_violation", "worst violation in [T_x, T_y) (pitch / yaw, rad)"),
    ("first_violation_time", "first violation (s)"), ("max_abs_error", "max abs e (pitch / yaw, rad)"),
    ("max_abs_error_constrained", "max abs e in [T_x, T_y)"), ("rmse", "RMSE"),
    ("final_max_abs_error", "max abs e, last 5 s"), ("saturation_fraction", "saturated share"),
    ("max_abs_u", "max abs u (V)"),
)


def summary_table(rows: list[dict]) -> str:
    """A Markdown table with one metrics row per run."""
    head = "| " + " | ".join(h for _, h in SUMMARY_COLUMNS) + " |"
    sep = "|" + "|".join("---" for _ in SUMMARY_COLUMNS) + "|"
    body = ["| " + " | ".join(fmt(r.get(k)) for k, _ in SUMMARY_COLUMNS) + " |" for r in rows]
    return "\n".join([head, sep, *body]) + "\n"
