"""Result files of one run: trajectory.csv, metrics.json, scenario.toml, figure.png/.pdf.

Files are written to a temporary name and renamed, so an interrupted write never leaves
a truncated file under the final name. A run that stopped early (constraint violated,
diverged) is written the same way, with the samples before the event; no NaN appears.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from ..analysis import metrics as _metrics
from ..scenario import files as _scenario
from .simulate import SimulationResult

#: The leading columns of trajectory.csv, in this order; every other signal follows.
LEADING_COLUMNS = ("t", "theta", "psi", "theta_d", "psi_d", "e11", "e12", "u1", "u2", "su1", "su2", "omega")


def csv_columns(result: SimulationResult) -> list[str]:
    """The columns of trajectory.csv: :data:`LEADING_COLUMNS`, then every other signal."""
    rest = [c for c in result.columns if c not in LEADING_COLUMNS]
    return [*LEADING_COLUMNS, *rest]


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def atomic_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temporary file, then rename)."""
    _atomic_write(Path(path), text)


def write_trajectory(result: SimulationResult, path: Path) -> None:
    """trajectory.csv with a header row; refuses to write a non-finite value."""
    cols = csv_columns(result)
    data = np.column_stack([result[c] for c in cols])
    if not np.all(np.isfinite(data)):
        raise ValueError("internal error: non-finite value in trajectory")
    tmp = path.with_name(path.name + ".tmp")
    np.savetxt(tmp, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
    os.replace(tmp, path)


def write_json(obj, path: Path) -> None:
    """JSON without NaN or Infinity (``allow_nan=False``), written atomically."""
    _atomic_write(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def write_run(result: SimulationResult, out_dir: str | Path, figure: bool = True) -> dict:
    """Write every result file of ``result`` into ``out_dir``; returns the metrics."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = _metrics.compute(result)
    write_trajectory(result, out / "trajectory.csv")
    write_json(m, out / "metrics.json")
    _atomic_write(out / "scenario.toml", _scenario.dumps(_scenario.to_dict(result.scenario)))
    if figure:
        from ..reports import plots

        fig = plots.plot_run(result, out / "figure")
        import matplotlib.pyplot as plt

        plt.close(fig)
    return m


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
    ("scenario", "scenario"), ("status", "status"), ("first_violation_time", "first violation (s)"),
    ("violation_axis", "axis"), ("max_abs_error", "max abs e (pitch / yaw, rad)"),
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
