"""Report figures: the feasibility report's figure and files.

The figure of one run (Fig. 3-5), the time-shift function (Fig. 2) and the shared style
(colours, :func:`legend`, atomic :func:`save`) live in :mod:`heli2dof.sim.figures`, because a
run's result files include its figure; they are re-exported here under their old names.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import storage
from ..scenario.signals import constraint_arrays, reference_arrays
from ..sim.figures import (  # noqa: F401 - re-exported
    C_BOUND, C_EVENT, C_REF, C_SIG, _has_display, _plt, legend, plot_run, plot_time_shift, save,
)
from ..sim.results import write_json


def plot_feasibility(report, path: str | Path | None = None):
    """Reachable intervals of z1 against the bounds; feed-forward input against saturation.

    Top: the certificate's verified interval of the error z1 every admissible input can
    reach (shaded), the constraint -Q_g/omega < z1 < Q_f/omega, the error of the
    optimal-control solution and the certificate time. Middle: the optimal-control
    error over its whole horizon. Bottom: feed-forward input u_ff against u_min, u_max.
    """
    plt = _plt()
    sc = report.scenario
    fig, axes = plt.subplots(3, 2, figsize=(11, 9))
    opt = report.optimal
    for col in (0, 1):
        name = ("pitch", "yaw")[col]
        ax = axes[0, col]
        r = report.reach
        if r is not None:
            t = r["t"]
            ax.fill_between(t, r["z_lo"][:, col], r["z_hi"][:, col], color="tab:blue", alpha=0.2,
                            label="reachable z1 (every admissible input)")
            om = r["omega"]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                up = np.where(om > 1e-3, r["Qf"][:, col] / om, np.nan)
                lo = np.where(om > 1e-3, -r["Qg"][:, col] / om, np.nan)
            ax.plot(t, up, color=C_BOUND, lw=1.0, label="Q_f/omega, -Q_g/omega")
            ax.plot(t, lo, color=C_BOUND, lw=1.0)
            if opt is not None:
                m = opt["t"] <= t[-1]
                xd = reference_arrays(sc, opt["t"][m])
                ax.plot(opt["t"][m], opt["x"][m, col] - xd[:, col], color="k", lw=1.0, label="optimal-control z1")
            span = max(0.3, 3 * float(np.nanmax(np.abs(np.concatenate([r["Qf"][:, col], r["Qg"][:, col]])))))
            ax.set_ylim(-span, span)
            ax.set_xlim(0, t[-1])
        else:
            ax.text(0.5, 0.5, "no certificate: input unbounded", ha="center", va="center", transform=ax.transAxes)
        if report.certificate is not None:
            tc = report.certificate["earliest_violation_time"]
            ax.axvline(tc, color=C_EVENT, ls=":", lw=1.2)
            ax.annotate(f"every input violates ({report.certificate['axis']})\nat t = {tc:.4f} s", (tc, 1.0),
                        xycoords=("data", "axes fraction"), xytext=(3, -3), textcoords="offset points",
                        va="top", fontsize=7, color=C_EVENT)
        ax.set_title(f"({'ab'[col]}) {name}: reachable error, first "
                     f"{report.reach['horizon'] if report.reach else 0:g} s", fontsize=9)
        ax.set_ylabel("z1 (rad)")
        legend(ax, fontsize=7, loc="lower left")

        ax = axes[1, col]
        if opt is not None:
            xd = reference_arrays(sc, opt["t"])
            om, qf, qg = constraint_arrays(sc, opt["t"])
            z = opt["x"][:, col] - xd[:, col]
            ax.plot(opt["t"], om * z, color="k", lw=1.0, label="omega z1 of the optimal input")
            ax.plot(opt["t"], qf[:, col], color=C_BOUND, lw=1.0, label="Q_f, -Q_g")
            ax.plot(opt["t"], -qg[:, col], color=C_BOUND, lw=1.0)
            v = opt["violation"]
            ax.set_title(f"({'cd'[col]}) best achievable: " + (f"every input violates by at least {v:.4f} rad" if v > 0
                         else f"met with {-v:.4f} rad to spare"), fontsize=9)
            legend(ax, fontsize=7)
        else:
            ax.text(0.5, 0.5, "optimal control skipped" if report.optimal_skipped else "no active constraint",
                    ha="center", va="center", transform=ax.transAxes)
            ax.set_title(f"({'cd'[col]}) best achievable", fontsize=9)
        ax.set_ylabel("omega z1 (rad)")

        ax = axes[2, col]
        ff = report.feedforward
        ax.plot(ff["t"], ff["u"][:, col], lw=1.0, label=f"u_ff{col + 1}")
        for b in (sc.plant.u_min[col], sc.plant.u_max[col]):
            if math.isfinite(b):
                ax.axhline(b, color=C_BOUND, lw=1.0)
        ax.set_title(f"({'ef'[col]}) feed-forward input for exact tracking, {name} channel", fontsize=9)
        ax.set_ylabel("u_ff (V)")
        ax.set_xlabel("t (s)")
        legend(ax, fontsize=7)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    per = report.periods()
    p = per["prescribed"]
    fig.suptitle(f"{sc.name}, {report.plant}: prescribed period "
                 + ("none" if p["window"] is None else f"[{p['window'][0]:g}, {p['window'][1]:g}] s feasible = "
                    f"{p['feasible']}") + f"; full tube feasible = {per['full_tube']['feasible']}\n"
                 f"({per['full_tube']['basis']})", fontsize=9)
    fig.tight_layout()
    if path is not None:
        save(fig, path)
    return fig


#: The files of ``heli2dof feasibility``; feasibility.json last.
FEASIBILITY_FILES = ("feasibility.png", "feasibility.pdf", "feasibility.json")


def write_feasibility(report, out_dir: str | Path, extra: dict | None = None) -> tuple[dict, object]:
    """feasibility.json and feasibility.png/.pdf of a feasibility report, as one locked set.

    Returns ``(json, figure)``; the caller closes the figure. ``extra`` is merged into the JSON.
    """
    out = Path(out_dir)
    with storage.OutputFolder(out, FEASIBILITY_FILES, what="output folder") as folder:
        j = {**report.to_json(), **(extra or {})}
        fig = plot_feasibility(report)
        with folder.writing():
            save(fig, out / "feasibility")
            write_json(j, out / "feasibility.json")
    return j, fig
