"""docs/REALISM.md: the rig-realism study of :mod:`heli2dof.analysis.realism`, with figures."""

from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path

from ..analysis import realism
from ..sim.results import fmt
from ..storage import write_json

CLAIMS = realism.CLAIMS


def _sel(rows, **keys):
    return [r for r in rows if all(r[k] == v for k, v in keys.items())]


def _spread(values) -> str:
    values = [float(v) for v in values]
    if len(values) == 1:
        return fmt(values[0], 3)
    return f"{fmt(statistics.mean(values), 3)} ± {fmt(statistics.stdev(values), 2)}"


def _status(sel) -> str:
    counts: dict[str, int] = {}
    for r in sel:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    if len(sel) == 1:
        return sel[0]["status"]
    return ", ".join(f"{k} {v}/{len(sel)}" for k, v in counts.items())


def _claims(sel) -> str:
    out = []
    for k in CLAIMS:
        v = sorted({r["claims"][k] for r in sel})
        out.append(v[0] if len(v) == 1 else "/".join(v))
    return " · ".join(out)


def _met(sel) -> str:
    """How many runs kept the output constraint over [T_x, T_y) (undecided: stopped before)."""
    n = len(sel)
    met = sum(r["constraint_met"] is True for r in sel)
    bad = sum(r["constraint_met"] is False for r in sel)
    und = n - met - bad
    parts = [f"met {met}/{n}"] + ([f"**not met {bad}/{n}**"] if bad else []) + ([f"undecided {und}/{n}"] if und else [])
    return ", ".join(parts)


def _completed_spread(sel, value) -> str:
    """The spread over the runs that completed; a stopped run's score covers a shorter run and is
    not averaged with theirs: the cell says how many stopped."""
    done = [value(r) for r in sel if r["status"] == "completed"]
    stopped = len(sel) - len(done)
    if not done:
        return "stopped"
    return _spread(done) + (f" ({stopped}/{len(sel)} stopped, not included)" if stopped else "")


def _cells(sel) -> list[str]:
    fv = [r["first_violation_time"] for r in sel if r["first_violation_time"] is not None]
    ev = [r["event_time"] for r in sel if r["event_time"] is not None]
    wv = [max(r["worst_violation"]) for r in sel if r["worst_violation"] is not None]
    return [
        _status(sel) + (f" (t = {fmt(min(ev), 3)} s)" if ev else ""),
        _met(sel),
        fmt(min(fv), 3) if fv else "-",
        fmt(max(wv), 3) if wv else "-",
        _completed_spread(sel, lambda r: sum(r["iae"])),
        _completed_spread(sel, lambda r: max(r["final_max_abs_error"])),
        fmt(max(max(r["saturation_fraction"]) for r in sel), 2),
        _spread(max(r["max_abs_u"]) for r in sel),
        _completed_spread(sel, lambda r: sum(r["total_variation_u"])),
        _claims(sel),
    ]


HEAD = ["status", "constraint in [T_x, T_y)", "first violation (s)", "worst violation in [T_x, T_y) (rad)",
        "IAE (pitch + yaw), completed runs", "final max abs e (rad)", "saturated share", "max abs u (V)",
        "total variation of S(u) (V)", "C1 · C2 · C3"]


def _table(first: str, keys, rows, label) -> list[str]:
    lines = ["| " + " | ".join([first, *HEAD]) + " |", "|" + "---|" * (len(HEAD) + 1)]
    for k in keys:
        sel = rows(k)
        if sel:
            lines.append("| " + " | ".join([label(k), *_cells(sel)]) + " |")
    return lines


def write_csv(res: dict, path: Path) -> None:
    """Every run of the study, one row each."""
    from ..sim.results import atomic_text

    cols = ["case", "controller", "step", "lag", "seed", "status", "event_time", "constraint_met", "first_violation_time"]
    pairs = ["worst_violation", "iae", "final_max_abs_error", "saturation_fraction", "max_abs_u", "total_variation_u"]
    import io

    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(cols + [f"{p}_{a}" for p in pairs for a in ("pitch", "yaw")] + list(CLAIMS))
    for kind in ("rows", "lags", "diagnostics"):
        for r in res[kind]:
            w.writerow([r.get(c, "") if r.get(c) is not None else "" for c in cols]
                       + [("" if v is None else f"{v:.6g}") for p in pairs for v in (r[p] or [None, None])]
                       + [r["claims"][k] for k in CLAIMS])
    atomic_text(path, buf.getvalue())


def _failures(ax, xs, color) -> None:
    """Failure markers (a run stopped) at the top of the axes, at the x positions ``xs``."""
    if xs:
        ax.plot(xs, [0.97] * len(xs), "X", color=color, ms=9, transform=ax.get_xaxis_transform(), clip_on=False)


def ladder_series(res: dict, case: str, ctl: str):
    """``(mean, min, max, failed)`` of the ladder figure: the IAE over the completed runs of each
    step (NaN where none completed) and the step indices where some run stopped. A stopped run's
    IAE covers a shorter run: it is a failure, never a (good) score."""
    y, lo, hi, failed = [], [], [], []
    for i, s in enumerate(st for st, _, _ in realism.LADDER):
        sel = _sel(res["rows"], case=case, controller=ctl, step=s)
        v = [sum(r["iae"]) for r in sel if r["status"] == "completed"]
        y.append(statistics.mean(v) if v else math.nan)
        lo.append(min(v) if v else math.nan)
        hi.append(max(v) if v else math.nan)
        if len(v) < len(sel):
            failed.append(i)
    return y, lo, hi, failed


def lag_series(res: dict, case: str, ctl: str):
    """``(worst, failed)`` of the lag figure: per lag the worst violation in [T_x, T_y) over the
    completed runs (NaN where none completed: a stopped run shows no violation after its stop, which
    is not a zero) and the lags at which some run stopped."""
    wv, failed = [], []
    for lag in realism.LAGS:
        sel = _sel(res["lags"], case=case, controller=ctl, lag=lag)
        v = [max(r["worst_violation"]) for r in sel if r["status"] == "completed" and r["worst_violation"]]
        wv.append(max(v) if v else math.nan)
        if any(r["status"] != "completed" for r in sel):
            failed.append(lag)
    return wv, failed


def _figure(res: dict, fig_dir: Path, out: Path, cases, controllers) -> list[str]:
    import matplotlib.pyplot as plt
    import numpy as np

    from .plots import save

    steps = [s for s, _, _ in realism.LADDER]
    names = []
    fig, axes = plt.subplots(1, len(cases), figsize=(14, 4.2), sharey=False)
    for ax, case in zip(np.atleast_1d(axes), cases):
        for ctl, marker in zip(controllers, "osd"):
            y, lo, hi, failed = ladder_series(res, case, ctl)
            x = np.arange(len(steps))
            line, = ax.plot(x, y, marker=marker, label=ctl)
            ax.fill_between(x, lo, hi, alpha=0.2)
            _failures(ax, failed, line.get_color())
        ax.set_yscale("log")
        ax.set_xticks(range(len(steps)), steps, rotation=35, ha="right", fontsize=8)
        ax.set_title(case, fontsize=10)
        ax.set_ylabel("IAE, pitch + yaw (rad s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("IAE over the completed runs as realism is added (band: min-max over seeds; X at the top: some run "
                 "stopped, a failure, not included)", fontsize=10)
    fig.tight_layout()
    save(fig, out / "realism_ladder", formats=("png",), dpi=90)
    save(fig, fig_dir / "realism_ladder", formats=("png",), dpi=70)
    plt.close(fig)
    names.append("realism_ladder.png")

    fig, axes = plt.subplots(1, len(cases), figsize=(14, 4.0))
    for ax, case in zip(np.atleast_1d(axes), cases):
        for ctl, marker in zip(controllers, "osd"):
            wv, failed = lag_series(res, case, ctl)
            line, = ax.plot(realism.LAGS, wv, marker=marker, label=ctl)
            _failures(ax, failed, line.get_color())
        ax.set_xlabel("actuator time constant (s)")
        ax.set_ylabel("worst violation, max over seeds (rad)")
        ax.set_title(case, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Worst violation in [T_x, T_y) over the completed runs against the actuator lag (1 kHz, encoders, "
                 "filtered velocity, noise; X at the top: some run stopped, a failure)", fontsize=10)
    fig.tight_layout()
    save(fig, out / "realism_lag", formats=("png",), dpi=90)
    save(fig, fig_dir / "realism_lag", formats=("png",), dpi=70)
    plt.close(fig)
    names.append("realism_lag.png")
    return names


def _diagnosis(res, case, step) -> list[str]:
    """What the ablations at ``step`` say, in words, with their numbers."""
    diag = [r for r in res["diagnostics"] if r["case"] == case and r["step"] == step]
    if not diag:
        return []
    lines = [f"Ablations of the proposed controller at the step `{step}` (same realism, same seeds):", "",
             "| controller | " + " | ".join(HEAD) + " |", "|" + "---|" * (len(HEAD) + 1)]
    for name in realism.DIAGNOSTICS:
        sel = _sel(diag, controller=name)
        if sel:
            lines.append(f"| {name} | " + " | ".join(_cells(sel)) + " |")
    holds = lambda sel: all(realism.kept(r["claims"][k]) for r in sel for k in CLAIMS)  # noqa: E731
    tv = {n: statistics.mean(sum(r["total_variation_u"]) for r in _sel(diag, controller=n))
          for n in realism.DIAGNOSTICS if _sel(diag, controller=n)}
    ideal = _sel(res["rows"], case=case, controller="proposed", step="zoh_1khz")
    before = (f" against {fmt(statistics.mean(sum(r['total_variation_u']) for r in ideal), 3)} V at `zoh_1khz`"
              if ideal else "")
    p = _sel(diag, controller="proposed")
    lines.append("")
    lines.append(f"- Total variation of S(u) (chattering): {fmt(tv['proposed'], 3)} V{before}; " + ", ".join(f"without {n[3:]}: {fmt(v, 3)} V" for n, v in tv.items() if n != "proposed")
                 + ".")
    best = min((n for n in tv if n != "proposed"), key=lambda n: tv[n])
    if tv[best] < 0.5 * tv["proposed"]:
        lines.append(f"- Removing `{best[3:]}` halves the chattering or more: that term is what amplifies this step's "
                     "realism.")
    else:
        lines.append("- No single term removed halves the chattering: it comes from the gains of the whole law "
                     "acting on the sampled, quantised measurement.")
    stops = [r for r in p if r["status"] == "barrier_singular"]
    if stops:
        met = [r["constraint_met"] for r in stops]
        lines.append(f"- The proposed controller stops in {len(stops)} of {len(p)} runs because the *measured* error "
                     f"left its barrier's domain (the law is infinite there): a failure to carry on. The true "
                     f"output constraint was violated before the stop in {met.count(False)} of them; "
                     f"{met.count(None)} stopped before or inside [T_x, T_y) without a violation (undecided).")
    if not holds(p):
        saved = [n for n in realism.DIAGNOSTICS[1:] if holds(_sel(diag, controller=n))]
        if saved:
            lines.append(f"- Without {', '.join(f'`{s[3:]}`' for s in saved)} C1-C3 hold again at this step: that term "
                         "is what this step of realism breaks.")
        else:
            lines.append("- No single ablation restores C1-C3 at this step: no one term is at fault; the loop as a "
                         "whole cannot cope with the added realism.")
    return lines + [""]


def _lag_phase(case: str) -> str:
    """The phase a lag adds at the rate the case's gains set (first-order lag: -atan(w T))."""
    import math

    from ..scenario import load

    sc = load(case)
    w = max(max(sc.controller.k1), max(sc.controller.k2))
    parts = [f"{math.degrees(math.atan(w * lag)):.0f} deg at T = {lag:g} s" for lag in realism.LAGS if lag > 0]
    return (f"On {case} the gains k1, k2 set error dynamics at about {w:g} rad/s, where a first-order lag adds a "
            f"phase lag of " + ", ".join(parts) + ".")


def write_realism(docs: Path, out: Path, log=print, **study) -> dict:
    """Run the study, write ``out/realism.csv``, docs/REALISM.md and its figures; returns the runs.

    ``study`` goes to :func:`heli2dof.analysis.realism.run` (cases, controllers, base_overrides).
    """
    from ..sim.results import atomic_text

    out.mkdir(parents=True, exist_ok=True)
    fig_dir = docs / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    res = realism.run(log=log, **study)
    cases = study.get("cases", realism.CASES)
    controllers = study.get("controllers", realism.CONTROLLERS)
    write_csv(res, out / "realism.csv")
    figs = _figure(res, fig_dir, out, cases, controllers)
    steps = {s: d for s, d, _ in realism.LADDER}
    L = ["# Rig realism: does the controller survive a rig?", "",
         "*Generated by `heli2dof reproduce` (`make reproduce`); do not edit by hand. Every number comes from the run "
         "that wrote this file; `results/realism/realism.csv` has every run.*", "",
         "The paper's loop is continuous: the controller reads the true state and acts instantly. A Quanser AERO "
         "samples its encoders at 1 kHz, holds the command between samples, estimates velocity with a filter, and "
         "its rotors follow the voltage with a lag. This study adds that realism one step at a time (each step keeps "
         "the ones before it) to the fair variants, where the proposed controller meets its claims in the ideal loop, "
         "and reports what each controller keeps. The claims C1-C3 are those of docs/REPRODUCTION.md "
         "(`heli2dof/analysis/study.py`). Steps with noise ran "
         f"{len(realism.SEEDS)} seeds ({', '.join(map(str, realism.SEEDS))}); their cells give mean ± standard "
         "deviation, the worst violation the maximum and the statuses the counts. The steps, seeds and lags were "
         "fixed before any result was seen (`heli2dof/analysis/realism.py`).", "",
         "| step | what is added | `--set` (cumulative) |", "|---|---|---|"]
    for s, d, _ in realism.LADDER:
        L.append(f"| `{s}` | {d} | `{realism.set_arguments(realism.ladder_overrides(s)) or '(none)'}` |")
    L += ["", "Reproduce any cell with `heli2dof run CASE <the controller's --set> <the step's --set>` (add "
          "`--set seed=N` for the noise seeds; the lag rows: the `noise` step's `--set` and "
          "`--set 'actuator.time_constant=[T, T]'`). The controllers' `--set` (PID and LQR with their matched gains, "
          "which `controller.law` alone does not give):", "",
          "| case | controller | `--set` |", "|---|---|---|"]
    for case in cases:
        for ctl in controllers:
            L.append(f"| {case} | {ctl} | `{realism.rerun_arguments(case, ctl, {}, 0, study.get('base_overrides'))[len(case) + 1:] or '(none)'}` |")
    L += ["", "A stopped run (any status but `completed`) is a failure: its IAE, final error and chattering cover "
          "only the part before the stop, so the tables average them over the completed runs only and say how many "
          "stopped, and the figures mark a stopped run with an X instead of a score. `constraint in [T_x, T_y)` "
          "counts the runs whose true error kept -Q_g < e1 < Q_f at every plant step of the constrained period.", "",
          "## Where each controller first loses a claim", "",
          "| case | " + " | ".join(controllers) + " |", "|" + "---|" * (len(controllers) + 1)]
    for case in cases:
        cells = []
        for ctl in controllers:
            lost = realism.first_lost(res["rows"], case, ctl)
            cells.append("keeps C1-C3 throughout" if lost is None else f"`{lost}` ({steps[lost]})")
        L.append(f"| {case} | " + " | ".join(cells) + " |")
    L += ["", f"![ladder](figures/{figs[0]})", ""]
    for case in cases:
        L += [f"## {case}", ""]
        for ctl in controllers:
            L += [f"### {ctl}", ""]
            L += _table("step", [s for s, _, _ in realism.LADDER],
                        lambda s: _sel(res["rows"], case=case, controller=ctl, step=s), lambda s: f"`{s}`")
            L.append("")
        lost = realism.first_lost(res["rows"], case, "proposed")
        for step in dict.fromkeys([realism.QUANTISATION_STEP] + ([lost] if lost else [])):
            L += _diagnosis(res, case, step)
    L += ["## Actuator lag", "",
          "At 1 kHz with encoders, filtered velocity and noise (the `noise` step), the actuator time constant from 0 "
          f"to {max(realism.LAGS):g} s, {len(realism.SEEDS)} seeds each. "
          + " ".join(_lag_phase(c) for c in cases), "", f"![lag](figures/{figs[1]})", ""]
    for case in cases:
        L += [f"### {case}", ""]
        for ctl in controllers:
            L += [f"{ctl}:", ""]
            L += _table("lag (s)", realism.LAGS, lambda lag: _sel(res["lags"], case=case, controller=ctl, lag=lag),
                        lambda lag: f"{lag:g}")
            L.append("")
    atomic_text(docs / "REALISM.md", "\n".join(L) + "\n")
    write_json(out / "realism.json", {k: res[k] for k in ("rows", "lags", "diagnostics")}, indent=1)
    log(f"realism: wrote {docs}/REALISM.md and {out}")
    return res
