"""``heli2dof compare``: several controllers on one scenario, one table, overlay figures.

Each controller of :mod:`heli2dof.controllers` is a configuration of the same closed
loop, run on the same scenario. A controller that cannot start (ATVBLF with an initial
error outside its bounds) is a row with status ``infeasible_initial_condition``, not an
error. Writes ``comparison.csv``, ``comparison.md``, and ``tracking.png/.pdf`` laid out
like Fig. 6 and 7 ((a) Theta, (b) Psi with x_d, (c) e11, (d) e12).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..sim.metrics import _trapezoid
from .named_controllers import CONTROLLERS, configure
from ..scenario.config import Scenario

#: Per-axis metrics written as <name>_pitch, <name>_yaw; then scalars.
PAIR_METRICS = ("worst_violation", "worst_tube_violation", "iae", "iae_steady", "ise", "itae", "rmse", "max_abs_error", "max_abs_error_constrained", "final_max_abs_error",
                "settling_time", "saturation_fraction", "control_energy", "total_variation_u", "error_total_variation",
                "max_abs_u")
SCALAR_METRICS = ("violation_steps",)
#: Start of the zoomed error panels of the overlay figure, s.
ZOOM_FROM = 5.0


def early_iae(r, window: float | None = None) -> list[float]:
    """IAE per axis over ``[0, window]`` s (default :data:`heli2dof.analysis.rules.EARLY_WINDOW`)."""
    from .rules import EARLY_WINDOW

    w = r.t <= (EARLY_WINDOW if window is None else window)
    t = r.t[w]
    return [_trapezoid(np.abs(r[e][w]), t) for e in ("e11", "e12")]


def run_all(sc: Scenario, names: list[str], log=print) -> list[dict]:
    """Simulate each controller; returns rows ``{controller, status, ..., result, metrics}``.

    The metrics are those of :func:`heli2dof.analysis.metrics.compute` plus ``iae_early`` (:func:`early_iae`).
    """
    from .metrics import compute
    from ..sim.results import headline
    from ..sim.simulate import InfeasibleInitialCondition, simulate

    from ..sim.headline import loop_text
    from ..sim.simulate import as_sampled

    rows = []
    for name in names:
        user = is_user_controller(name)
        cfg = None if user else configure(sc, name)  # once: for the loop's text and the run
        loop = loop_text(as_sampled(sc) if user else cfg)
        try:
            if user:
                from ..controllers.user import load_controller
                from ..sim.simulate import simulate_python

                factory, label = load_controller(name)
                r = simulate_python(sc, factory, name=label)
            else:
                r = simulate(cfg)
        except InfeasibleInitialCondition as exc:
            rows.append({"controller": name, "status": "infeasible_initial_condition", "message": str(exc),
                         "result": None, "metrics": None, "loop": loop})
            log(f"{sc.name} / {name}: cannot start: {exc}")
            continue
        m = compute(r)
        m["iae_early"] = early_iae(r)
        rows.append({"controller": name, "status": r.status, "result": r, "metrics": m, "loop": loop})
        log(f"{sc.name} / {name}: {headline(r, m)}; status {r.status}")
    return rows


def _flat(row: dict) -> dict:
    m = row["metrics"]
    out = {"controller": row["controller"], "status": row["status"], "loop": row.get("loop"),
           "event_time": None if m is None else m["event_time"],
           "constraint_met": None if m is None else m["constraint_met"],
           "first_violation_time": None if m is None else m["first_violation_time"],
           "violation_axis": None if m is None else m["violation_axis"]}
    for k in SCALAR_METRICS:
        out[k] = None if m is None else m[k]
    for k in PAIR_METRICS:
        v = None if m is None else m[k]
        out[f"{k}_pitch"] = None if v is None else v[0]
        out[f"{k}_yaw"] = None if v is None else v[1]
    return out


def write_csv(rows: list[dict], path: Path) -> None:
    """comparison.csv: one row per controller, per-axis metrics as ``<name>_pitch``, ``<name>_yaw``."""
    from ..storage import atomic_path

    flat = [_flat(r) for r in rows]
    with atomic_path(path, "w") as fh:
        w = csv.DictWriter(fh, fieldnames=list(flat[0]))
        w.writeheader()
        for r in flat:
            w.writerow({k: "" if v is None else (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def markdown_table(rows: list[dict], keys=("iae", "max_abs_error_constrained", "settling_time", "error_total_variation",
                                           "total_variation_u", "saturation_fraction")) -> str:
    """A Markdown table of the rows with the metrics ``keys`` (per axis as ``pitch / yaw``)."""
    from ..sim.results import fmt

    def f(v):
        return fmt(v, 3)

    from .metrics import constraint_cell

    head = ["controller", "status", "constraint in [T_x, T_y)", "worst violation in [T_x, T_y) (pitch / yaw)",
            "first violation (s)", "violation steps", *[f"{k} (pitch / yaw)" for k in keys]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        m = r["metrics"]
        stopped = m is not None and m["status"] != "completed"
        status = r["status"] + (f" at {m['event_time']:.4g} s" if stopped and m["event_time"] is not None else "")

        def score(v):  # a stopped run's scores cover a shorter run: marked, not read as a completed run's
            return f"({f(v)}, stopped)" if stopped and v is not None else f(v)

        cells = [r["controller"], status, "-" if m is None else constraint_cell(m["constraint_met"]),
                 f(None if m is None else m["worst_violation"]),
                 f(None if m is None else m["first_violation_time"]),
                 f(None if m is None else m["violation_steps"]), *[score(None if m is None else m[k]) for k in keys]]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_overlay(rows: list[dict], path: Path | None = None, title: str = ""):
    """Fig. 6/7 layout: (a) Theta, (b) Psi with x_d; (c) e11, (d) e12; one line per controller.

    A third row, (e) and (f), shows the errors after :data:`ZOOM_FROM` s on their own scale,
    where the start-up transient no longer hides the differences between controllers.
    The error panels draw Q_f and -Q_g over [T_x, T_y) and, where 0 < omega < 1, the limits
    Q_f/omega and -Q_g/omega that a barrier enforces and that the reported tube violations are
    measured against. The title's last line names the sensor and the actuator lag, and a legend
    names each controller's loop when they differ.
    """
    from ..sim.figures import _effective_limits, _plt, actuator_text, legend, save, sensor_text
    from ..sim.headline import loop_text

    plt = _plt()
    fig, axes3 = plt.subplots(3, 2, figsize=(11, 10))
    axes = axes3[:2]
    styles = ["-", "--", "-.", ":"]
    ran = [r for r in rows if r["result"] is not None]
    loops = {r["controller"]: loop_text(r["result"].scenario) for r in ran}
    mixed = len(set(loops.values())) > 1

    def name(r):
        return f"{r['controller']} ({loops[r['controller']]})" if mixed else r["controller"]

    # the reference and the bounds are the scenario's: drawn from the longest run
    longest = max(ran, key=lambda r: float(r["result"].t[-1]) if r["result"].t.size else 0.0) if ran else None
    if ran:
        ref = longest["result"]
        for col, (x, xd) in enumerate((("theta", "theta_d"), ("psi", "psi_d"))):
            axes[0, col].plot(ref.t, ref[xd], color="k", lw=0.9, ls="--", label="x_d")
    for i, r in enumerate(ran):
        res = r["result"]
        ls = styles[i % len(styles)]
        for col, (x, e) in enumerate((("theta", "e11"), ("psi", "e12"))):
            axes[0, col].plot(res.t, res[x], ls=ls, lw=1.1, label=name(r))
            axes[1, col].plot(res.t, res[e], ls=ls, lw=1.1, label=name(r))
    if ran:
        ref = longest["result"]
        c = ref.scenario.constraint
        t = ref.t
        win = (t >= c.T_x) & (t < c.T_y)
        for col in (0, 1):
            if win.any():
                axes[1, col].plot(t[win], ref[f"Qf{col + 1}"][win], color="tab:red", lw=0.8, label="Q_f, -Q_g")
                axes[1, col].plot(t[win], -ref[f"Qg{col + 1}"][win], color="tab:red", lw=0.8)
            errors = np.concatenate([r["result"][f"e1{col + 1}"] for r in ran])
            _effective_limits(axes[1, col], ref, col + 1, errors[np.isfinite(errors)])
    for i, r in enumerate(ran):
        res = r["result"]
        late = res.t >= ZOOM_FROM
        for col, e in enumerate(("e11", "e12")):
            axes3[2, col].plot(res.t[late], res[e][late], ls=styles[i % len(styles)], lw=1.0, label=name(r))
    for col in (0, 1):
        axes3[2, col].set_title(f"({'ef'[col]}) e1{col + 1} after t = {ZOOM_FROM:g} s", fontsize=9)
        axes3[2, col].grid(alpha=0.3)
        axes3[2, col].set_xlabel("t (s)")
        axes3[2, col].set_ylabel(f"e1{col + 1} (rad)")
    cannot = [r["controller"] for r in rows if r["result"] is None]
    names = ("(a) tracking response of Theta", "(b) tracking response of Psi", "(c) trajectory of e11",
             "(d) trajectory of e12")
    for ax, n in zip(axes.flat, names):
        ax.set_title(n, fontsize=9)
        ax.grid(alpha=0.3)
    if ran:
        end = max(float(r["result"].t[-1]) if r["result"].t.size else 0.0 for r in ran)
        for ax in axes.flat:
            if end > 0:
                ax.set_xlim(0, end)
        if end > ZOOM_FROM:
            for ax in axes3[2]:
                ax.set_xlim(ZOOM_FROM, end)
        else:
            for ax in axes3[2]:
                ax.text(0.5, 0.5, f"the runs end before t = {ZOOM_FROM:g} s", ha="center", va="center",
                        transform=ax.transAxes, fontsize=9, color="0.4")
                ax.set_xlim(0, max(end, ZOOM_FROM))
    else:
        for ax in axes3.flat:
            ax.text(0.5, 0.5, "no controller could start", ha="center", va="center", transform=ax.transAxes,
                    fontsize=9, color="0.4")
    for ax in axes3.flat:
        legend(ax, fontsize=7)
    if cannot:
        title = (title + "\n" if title else "") + f"cannot start: {', '.join(cannot)} (initial error outside the bounds)"
    if ran:  # the sensor as the sampled runs see it (a continuous run reads the true state)
        sc = next((r["result"].scenario for r in ran if r["result"].scenario.loop.mode == "sampled"),
                  ran[0]["result"].scenario)
        title = (title + "\n" if title else "") + f"{sensor_text(sc)}; {actuator_text(sc)}"
    axes[0, 0].set_ylabel("Theta (rad)")
    axes[0, 1].set_ylabel("Psi (rad)")
    axes[1, 0].set_ylabel("e11 (rad)")
    axes[1, 1].set_ylabel("e12 (rad)")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    if path is not None:
        save(fig, path)
    return fig


#: The files of ``heli2dof compare``, in the order they are written.
COMPARE_FILES = ("tracking.png", "tracking.pdf", "scenario.toml", "comparison.md", "comparison.csv")


def compare(sc: Scenario, names: list[str], out: Path, log=print, what: str = "output folder",
            given: tuple[str, list[str]] | None = None) -> list[dict]:
    """Run, tabulate and plot; returns the rows.

    The folder holds what reruns it: ``scenario.toml`` (the scenario after every ``--set``) and,
    in comparison.md, the command as given (``given``: the scenario argument and the ``--set``
    options) and the command that reruns it from the folder's own scenario.toml. The table's
    ``loop`` column says in which loop each controller ran (a Python controller: sampled).

    The names are checked (known, no duplicates), the resource limits (all runs together)
    and the output folder before the first run; the folder is locked throughout and the
    files are written as one set (:mod:`heli2dof.storage`).
    """
    import matplotlib.pyplot as plt

    from .. import storage
    from ..sim.limits import check_resources
    from ..sim.figures import save

    names = parse_names(names) if isinstance(names, str) else parse_names(",".join(map(str, names)))
    for name in names:
        check_resources(sc if is_user_controller(name) else configure(sc, name), runs=len(names), where=f"{name}")
    out = Path(out)
    with storage.OutputFolder(out, COMPARE_FILES, what=what) as folder:
        rows = run_all(sc, names, log)
        import shlex

        from ..scenario.files import dumps, to_dict
        from ..sim.results import rerun_command

        target, sets = given if given is not None else (sc.name, [])
        command = " ".join(["heli2dof", "compare", shlex.quote(target), "--controllers", shlex.quote(",".join(names)),
                            *(a for s in sets for a in ("--set", shlex.quote(s)))])
        rerun = rerun_command("compare", str(out / "scenario.toml"), out,
                              ["--controllers", ",".join(_resolved(n) for n in names)])
        md = [f"# Comparison on {sc.name}", "", f"Command: `{command}`", "",
              f"Rerun from this folder: `{rerun}`", "", markdown_table(rows), ""]
        loops = {r["loop"] for r in rows}
        if len(loops) > 1:
            md += ["The controllers ran in different loops: " + "; ".join(
                f"{r['controller']}: {r['loop']}" for r in rows) + " (a Python controller runs in the sampled "
                "loop; the built-in laws in the scenario's loop.mode).", ""]
        for r in rows:
            if r["result"] is None:
                md.append(f"- {r['controller']}: {r['message']}")
        fig = plot_overlay(rows, title=f"{sc.name}: {', '.join(names)}")
        try:
            with folder.writing():
                save(fig, out / "tracking")
                storage.write_text(out / "scenario.toml", dumps(to_dict(sc)))
                storage.write_text(out / "comparison.md", "\n".join(md) + "\n")
                write_csv(rows, out / "comparison.csv")
        finally:
            plt.close(fig)
    log(f"wrote {out}")
    return rows


def _resolved(name: str) -> str:
    """A Python controller's ``PATH.py:NAME`` with the path made absolute (reruns from any folder)."""
    if not is_user_controller(name):
        return name
    from ..controllers.user import describe

    return describe(name)["controller_resolved"]


def is_user_controller(name: str) -> bool:
    """``PATH.py:NAME`` or ``package.module:NAME``: a Python controller, not a built-in name."""
    return ":" in name


def parse_names(text: str) -> list[str]:
    """``"proposed,pid,my.py:Mine"`` -> the names; unknown built-in names are a ScenarioError, and
    every Python controller is loaded once here so that a bad one fails before any run."""
    from ..errors import ScenarioError

    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ScenarioError("--controllers: give at least one name")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ScenarioError(f"--controllers: {', '.join(twice)} given more than once; each controller runs once")
    for n in names:
        if is_user_controller(n):
            from ..controllers.user import load_controller

            load_controller(n)
    bad = [n for n in names if n not in CONTROLLERS and not is_user_controller(n)]
    if bad:
        raise ScenarioError(f"--controllers: unknown controller(s) {', '.join(bad)}; expected {', '.join(CONTROLLERS)}")
    return names
