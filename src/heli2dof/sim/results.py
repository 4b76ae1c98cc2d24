"""Result files of one run: trajectory.csv, metrics.json, scenario.toml, figure.png/.pdf.

Files are written to a unique temporary name and renamed, so an interrupted write never leaves
a truncated file under the final name; the folder is locked and marked while the set is
written (:mod:`heli2dof.storage`). A run that stopped early (constraint violated,
diverged) is written the same way, with the samples before the event; no NaN appears.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import storage
from . import metrics as _metrics
from ..scenario import files as _scenario
from .headline import _short, constraint_phrase, headline, loop_text  # noqa: F401 - re-exported: the one-line wording of a run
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
    """JSON without NaN or Infinity (``allow_nan=False``), written atomically (:func:`heli2dof.storage.write_json`)."""
    storage.write_json(path, obj)


def rerun_command(command: str, target: str, out: Path, options: list[str]) -> str:
    """``heli2dof COMMAND TARGET --out OUT OPTIONS...``, quoted for a POSIX shell: the command a
    folder records as the one that reruns it (TARGET is usually the folder's own scenario.toml)."""
    import shlex

    return " ".join(["heli2dof", command, shlex.quote(target), "--out", shlex.quote(str(out)),
                     *map(shlex.quote, options)])


#: The files of one run, in the order they are written; metrics.json last.
RUN_FILES = ("trajectory.csv", "figure.png", "figure.pdf", "scenario.toml", "metrics.json")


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
            from . import figures

            fig = figures.plot_run(result, metrics=m)
        try:
            with folder.writing():
                write_trajectory(result, out / "trajectory.csv")
                if fig is not None:
                    from . import figures

                    figures.save(fig, out / "figure")
                storage.write_text(out / "scenario.toml", toml)
                write_json(m, out / "metrics.json")
        finally:
            if fig is not None:
                import matplotlib.pyplot as plt

                plt.close(fig)
    return m


def run_scenario(sc, out: Path, quiet: bool = False, what: str = "output folder", controller=None,
                 record: dict | None = None) -> tuple:
    """Simulate one scenario with a progress bar and write its result files; returns (result, metrics).

    ``controller``: ``(factory, label)`` of a Python controller (``--controller``), or None.
    ``record``: what metrics.json also says (:func:`heli2dof.sim.results.write_run`).
    The resource limits and the output folder are checked, and the folder locked, before the
    simulation starts (:mod:`heli2dof.storage`).
    """
    from .limits import check_resources
    from ..progress import ProgressBar
    from .simulate import simulate, simulate_python

    check_resources(sc)
    with storage.OutputFolder(out, RUN_FILES, what=what):
        bar = ProgressBar(f"{sc.name}")
        try:
            if controller is None:
                res = simulate(sc, progress=bar)
            else:
                res = simulate_python(sc, controller[0], progress=bar, name=controller[1])
        finally:
            bar.close()
        m = write_run(res, out, extra=record)
    if not quiet:
        print(f"{sc.name}: {m['summary']}; status {res.status}; wrote {out}", flush=True)
    return res, m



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
