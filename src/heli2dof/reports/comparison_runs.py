"""The runs behind docs/COMPARISON.md and the verdicts on them (rules of :mod:`heli2dof.analysis.rules`).

:func:`run_comparisons` runs every comparison of the document (Fig. 6 and its sensitivity grid,
Fig. 7 from many starts, ablations, baselines, the dominance study over paired draws);
:func:`verdict_rows` and :func:`baseline_verdicts` decide the verdicts. The document's text is
written by :mod:`heli2dof.reports.comparison`.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np

from ..analysis import rules
from ..analysis.compare import plot_overlay, run_all, write_csv
from ..sim.results import fmt

ABLATIONS = ("proposed", "no_observer", "no_network", "no_barrier", "commanded", "applied")
BASELINES = ("proposed", "pid", "lqr", "smc", "pid_trained", "lqr_trained", "smc_trained")
#: The learned baseline (controllers/rl.py): trained per scenario, it runs where a policy was shipped for
#: the scenario (the same runs and rules as the baselines above) and is a "no policy" row elsewhere.
LEARNED = "rl"
#: Every controller of the baseline sections: the model-based baselines and the learned one.
COMPARED = BASELINES + (LEARNED,)
#: The Fig. 6 runs: the two approximators at the scenario's gains, the FLS at its own basis's scale
#: (:func:`heli2dof.analysis.named_controllers.fls_scale`), and the yardstick without a network.
FIG6_NAMES = ("proposed", "fls", "fls_scaled", "no_network")
#: The Fig. 7 runs at one start; ``no_barrier`` is the yardstick of the barriers' inertness.
FIG7_NAMES = ("proposed", "atvblf", "atvblf_wide", "atvblf_wide_p2", "no_barrier")
#: The tight variants (issue 17, shipped by their own rule): compared when shipped.
TIGHT = ("case1_tight", "case3_tight")
#: The RBF setting at which the network is active on case1_fair (the grid's one active cell).
ACTIVE = (0.02, 1500.0)
#: The FLS setting the second review reported as active (sigma_W, Lambda_W): checked, not a verdict.
REVIEW_FLS = (3.5e-5, 8.5e5)
#: The sensitivity grid of Fig. 6 (network.sigma x network.gain), fixed before it was run.
SIGMAS = (2.0, 0.2, 0.02)
GAINS = (15.0, 150.0, 1500.0)
#: Settings beyond the grid, added after the grid had been seen (FLS inert everywhere on it), to
#: ask whether any setting makes the FLS active. Reported, never part of a verdict.
EXTRA = ((0.02, 15000.0), (0.002, 15000.0), (0.002, 150000.0))
FIG7_ATVBLF = ("atvblf", "atvblf_p2")
#: Every controller on case 1 as printed (the learned one a "no policy" row unless trained for it).
ALL_CASE1 = ABLATIONS + BASELINES[1:] + ("fls", "atvblf", "atvblf_wide", LEARNED)

_f = partial(fmt, digits=3)


def runnable(sc, name: str) -> bool:
    """Can ``name`` run on ``sc``? Every named controller can, but :data:`LEARNED` only where a
    policy was trained for the scenario (:func:`heli2dof.controllers.rl.has_policy`)."""
    from ..controllers.rl import has_policy

    return name != LEARNED or has_policy(sc)


def no_policy_row(name: str) -> dict:
    """The row of a controller that did not run for want of a trained policy (said, not dropped)."""
    from .safety import NO_POLICY

    return {"controller": name, "status": NO_POLICY, "message": f"{name}: no trained policy for this scenario",
            "result": None, "metrics": None, "loop": "-"}


def run_rows(sc, names, log=lambda s: None) -> list[dict]:
    """:func:`heli2dof.analysis.compare.run_all` over ``names`` in their order, with a
    :func:`no_policy_row` for a controller that cannot run on ``sc`` (:func:`runnable`)."""
    ran = {r["controller"]: r for r in run_all(sc, [n for n in names if runnable(sc, n)], log=log)}
    return [ran[n] if n in ran else no_policy_row(n) for n in names]


def _row(rows, name):
    return next(r for r in rows if r["controller"] == name)


def _pct(a, b) -> str:
    if a is None or b is None:
        return "-"
    return " / ".join("-" if (x is None or y is None or y == 0) else f"{100 * (x - y) / y:+.1f} %"
                      for x, y in zip(a, b))


def _ok(row):
    return row["metrics"] if row["result"] is not None and row["status"] == "completed" else None


def smaller_share(rp, rf) -> list[float] | None:
    """Share of samples at which |e| of run ``rp`` is below that of ``rf``, per axis."""
    if rp["result"] is None or rf["result"] is None:
        return None
    a, b = rp["result"], rf["result"]
    n = min(a.t.size, b.t.size)
    return [float(np.mean(np.abs(a[e][:n]) < np.abs(b[e][:n]))) for e in ("e11", "e12")]


def fig6(rows, fls: str = "fls") -> tuple[str, str]:
    """Fig. 6 verdict (rule ``fig6``) from rows of proposed, the FLS run ``fls`` and no_network."""
    nn = next((r for r in rows if r["controller"] == "no_network"), None)
    p, f = _row(rows, "proposed"), _row(rows, fls)
    if _ok(p) is None or _ok(f) is None:
        return "undecided", f"proposed: {p['status']}, {fls}: {f['status']}: no completed runs of both to compare"
    v, ev = rules.fig6_verdict(_ok(p), _ok(f), None if nn is None else _ok(nn))
    share = smaller_share(p, f)
    return v, ev.replace("FLS", fls) + f"; proposed |e| below {fls}'s at {_f([100 * s for s in share])} % of samples"


def sensitivity(sc, log, points=None) -> list[dict]:
    """Fig. 6 on ``sc`` over :data:`SIGMAS` x :data:`GAINS`, or over ``points`` ``[(sigma, gain), ...]``
    (proposed, fls; one no_network run)."""
    from ..scenario.files import override

    nn = run_all(sc, ["no_network"], log=lambda s: None)[0]
    out = []
    for s, g in (points if points is not None else [(s, g) for s in SIGMAS for g in GAINS]):
        v = override(sc, {"network.sigma": s, "network.gain": g})
        rows = run_all(v, ["proposed", "fls"], log=lambda s_: None) + [nn]
        verdict, ev = fig6(rows)
        out.append({"sigma": s, "gain": g, "rows": rows, "verdict": verdict, "evidence": ev})
        log(f"fig6 sensitivity sigma={s:g} gain={g:g}: {verdict}")
    return out


def start_scenario(sc, fractions, name: str, phase: float | None = None):
    """``sc`` started with the error of each axis at ``fractions[axis]`` of the admissible bound at
    t = 0 on its side (Q_f(0) above, Q_g(0) below), the rates on the reference, and the
    disturbance ``phase`` (unchanged when ``None``); returns ``(scenario, [z0 pitch, z0 yaw])``."""
    from ..model.reference import reference
    from ..model.time_shift import constraint_bounds

    th, ps, thd, psd, _, _ = reference(0.0, sc.reference.vector())
    qf1, _, qf2, _, qg1, _, qg2, _ = constraint_bounds(0.0, sc.constraint.vector())
    z0 = [f * (qf if f > 0 else qg) for f, qf, qg in zip(fractions, (qf1, qf2), (qg1, qg2))]
    v = replace(sc, name=name, initial=replace(sc.initial, x1=(float(th) + z0[0], float(ps) + z0[1]),
                                                x2=(float(thd), float(psd))))
    if phase is not None:
        v = replace(v, disturbance=replace(v.disturbance, phase=float(phase)))
    return v, z0


def starts(sc) -> list[dict]:
    """The Fig. 7 starts (rule ``fig7``): the error on one axis at a fraction of the admissible
    bound at t = 0, everything else on the reference."""
    out = []
    for axis in (0, 1):
        for frac in rules.START_FRACTIONS:
            fr = [0.0, 0.0]
            fr[axis] = frac
            v, z0 = start_scenario(sc, fr, f"{sc.name}_start_{'pitch' if axis == 0 else 'yaw'}_{frac:+g}")
            out.append({"axis": axis, "fraction": frac, "z0": z0[axis], "scenario": v})
    return out


def multistart(sc, log) -> dict:
    """Run proposed and the ATVBLF variants :data:`FIG7_ATVBLF` from every start of :func:`starts`."""
    res = []
    for st in starts(sc):
        rows = run_all(st["scenario"], ["proposed", *FIG7_ATVBLF, "no_barrier"], log=lambda s: None)
        res.append({**st, "rows": rows})
    verdicts = {}
    for name in FIG7_ATVBLF:
        per = []
        for st in res:
            p, a = _ok(_row(st["rows"], "proposed")), _ok(_row(st["rows"], name))
            nb = _ok(_row(st["rows"], "no_barrier"))
            per.append(None if p is None or a is None else rules.fig7_start(p, a, st["axis"], nb))
        verdicts[name] = rules.fig7_verdict(per)
        log(f"fig7 multi-start vs {name}: {verdicts[name][0]}")
    return {"starts": res, "verdicts": verdicts}


def basis_norms(row) -> dict | None:
    """Range of |H(X)|^2 (RBF, the scenario's network) and |xi(X)|^2 (the 256-rule FLS) along a run."""
    from ..analysis.named_controllers import basis_norms_along

    r = row["result"]
    if r is None:
        return None
    X = np.column_stack([r[k] for k in ("theta", "psi", "theta_dot", "psi_dot", "theta_d", "psi_d",
                                         "theta_d_dot", "psi_d_dot")])
    a, b = basis_norms_along(r.scenario.network, X[::10])
    return {"rbf": (float(a.min()), float(a.max())), "fls": (float(b.min()), float(b.max()))}


#: Controllers in the baseline tables but not drawn in their overlay figures: a learned policy's
#: trajectory is the BEYOND section's subject, and its errors (it may leave the rig's range) would set
#: the figure's scale for every other controller.
FIGURE_LEFT_OUT = (LEARNED,)

BASELINE_KEYS = ("iae", "iae_steady", "control_energy", "total_variation_u", "max_abs_u", "saturation_fraction")


def baseline_verdicts(rows) -> list[tuple[str, str, str]]:
    """``(controller, outcome, evidence)`` of the single-run dominance rule, proposed vs each baseline."""
    p = _row(rows, "proposed")
    out = []
    for name in [r["controller"] for r in rows if r["controller"] != "proposed"]:
        r = _row(rows, name)
        pm, rm = _ok(p), (r["metrics"] if r["result"] is not None else None)
        if rm is None:
            out.append((name, "cannot compare", r["status"]))
            continue
        if pm is None:
            out.append((name, "proposed stops", f"the proposed method stops ({p['status']}); {name} runs on with "
                                                f"{rm['violation_steps']} steps outside the constraint"))
            continue
        d = rules.dominance(pm, rm)
        outcome = {"a": "proposed dominates", "b": f"{name} dominates", "trade-off": "trade-off"}[d]
        ev = "; ".join(f"{k} {_f(rm[k])} vs {_f(pm[k])} ({_pct(rm[k], pm[k])})"
                       for k in ("iae", "control_energy", "total_variation_u"))
        ev += f"; violation steps {rm['violation_steps']} vs {pm['violation_steps']}"
        ev += f"; after 5 s IAE {_f(rm['iae_steady'])} vs {_f(pm['iae_steady'])} (not part of the rule)"
        out.append((name, outcome, ev))
    return out


def draw_scenarios(sc) -> list[dict]:
    """The paired draws of rule ``dominance_runs`` on ``sc``: ``{k, phase, fractions, z0, scenario}``."""
    out = []
    for d in rules.dominance_draws():
        v, z0 = start_scenario(sc, d["fractions"], f"{sc.name}_draw{d['k']}", phase=d["phase"])
        out.append({**d, "z0": z0, "scenario": v})
    return out


def dominance_study(sc, names=COMPARED, log=print) -> dict:
    """Run every controller of ``names`` that can run on ``sc`` (:func:`runnable`; the others are
    listed in ``no_policy``) on every draw of :func:`draw_scenarios`, and decide rule
    ``dominance_runs`` for ``names[0]`` against each of the others. Per run only the metrics are
    kept: ``metrics`` those of a completed run (None otherwise: the rule's failure), ``all_metrics``
    those of any run that started (the safety metrics count its stop)."""
    draws = draw_scenarios(sc)
    skipped = [n for n in names if not runnable(sc, n)]
    names = [n for n in names if n not in skipped]
    per = {n: [] for n in names}
    for d in draws:
        for row in run_all(d["scenario"], list(names), log=lambda s: None):
            per[row["controller"]].append({"status": row["status"], "metrics": _ok(row), "all_metrics": row["metrics"]})
    out = {"scenario": sc.name, "draws": draws, "per": per, "versus": {}, "no_policy": skipped}
    for name in names[1:]:
        outcome, detail = rules.dominance_runs([x["metrics"] for x in per[names[0]]],
                                               [x["metrics"] for x in per[name]])
        out["versus"][name] = {"outcome": outcome, **detail}
    log(f"dominance over {len(draws)} draws on {sc.name}: "
        + ", ".join(f"{k} {v['outcome']}" for k, v in out["versus"].items()))
    return out


def _runner(out: Path, fig_dir: Path, log):
    """``run(sc, names, tag, figure=True)``: run, write ``out/compare_<tag>/`` and the overlay figure."""
    import matplotlib.pyplot as plt

    from .plots import save

    def run(sc, names, tag, figure=True, title=None):
        rows = run_rows(sc, list(names))
        d = out / f"compare_{tag}"
        d.mkdir(parents=True, exist_ok=True)
        write_csv(rows, d / "comparison.csv")
        if figure:  # the model-based controllers: the learned one's run is in the tables (FIGURE_LEFT_OUT)
            drawn = [r for r in rows if r["controller"] not in FIGURE_LEFT_OUT]
            fig = plot_overlay(drawn, d / "tracking",
                               title=title or f"{sc.name}: {', '.join(r['controller'] for r in drawn)}")
            save(fig, fig_dir / f"compare_{tag}", formats=("png",), dpi=70)
            plt.close(fig)
        log(f"compare {tag}: wrote {d}")
        return rows

    return run


def fig7_case(rows, name) -> tuple[str, str]:
    """Fig. 7 on one start (the scenario's own): rule ``fig7`` on both axes, with ``no_barrier`` as the
    yardstick of the barriers' inertness."""
    p, a = _row(rows, "proposed"), _row(rows, name)
    if a["result"] is None:
        return "undecided", f"{name} cannot start: {a['message']}"
    pm, am = _ok(p), _ok(a)
    if pm is None or am is None:
        return "undecided", f"proposed: {p['status']}, {name}: {a['status']}: no completed runs of both"
    nb = next((_ok(r) for r in rows if r["controller"] == "no_barrier"), None)
    per = [rules.fig7_start(pm, am, ax, nb) for ax in (0, 1)]
    v, ev = rules.fig7_verdict(per)
    iae_nb = f", no_barrier {_f(nb['iae'])}" if nb else ""
    return v, (f"{ev.replace('starts', 'axes').replace('start', 'axis')} (the start perturbs both axes); IAE "
               f"{_f(pm['iae'])} vs {_f(am['iae'])}{iae_nb}; settling {_f(pm['settling_time'])} vs "
               f"{_f(am['settling_time'])} s, IAE [0, {rules.EARLY_WINDOW:g}] s {_f(pm['iae_early'])} vs "
               f"{_f(am['iae_early'])}, error TV {_f(pm['error_total_variation'])} vs "
               f"{_f(am['error_total_variation'])} rad")


def run_comparisons(out: Path, fig_dir: Path, log, overrides=()) -> dict:
    """Every run of docs/COMPARISON.md; returns the rows, grids and studies by key."""
    from ..scenario import files as scenario

    run = _runner(out, fig_dir, log)
    case1 = scenario.load("case1", overrides)
    fair1 = scenario.load("case1_fair", overrides)
    tight = [c for c in TIGHT if c in scenario.shipped()]
    res = {"tight": tight,
           "fig6_case1": run(case1, FIG6_NAMES, "fig6_case1"),
           "fig6_fair": run(fair1, FIG6_NAMES, "fig6_case1_fair"),
           "fig7_case1": run(case1, FIG7_NAMES, "fig7_case1"),
           "fig7_fair": run(fair1, FIG7_NAMES, "fig7_case1_fair"),
           "all_case1": run(case1, ALL_CASE1, "all_case1")}
    for c in tight:
        sc = scenario.load(c, overrides)
        res[f"fig6_{c}"] = run(sc, FIG6_NAMES, f"fig6_{c}", figure=False)
        res[f"fig7_{c}"] = run(sc, FIG7_NAMES, f"fig7_{c}", figure=False)
    res["fig6_grid"] = sensitivity(fair1, log)
    res["fig6_extra"] = sensitivity(fair1, log, EXTRA)
    from ..scenario.files import override

    act = override(fair1, {"network.sigma": ACTIVE[0], "network.gain": ACTIVE[1]})
    res["fig6_active"] = run(act, FIG6_NAMES, "fig6_case1_fair_active",
                             title=f"case1_fair, sigma_W = {ACTIVE[0]:g}, Lambda_W = {ACTIVE[1]:g}")
    res["fig6_review_fls"] = run(override(fair1, {"network.sigma": REVIEW_FLS[0], "network.gain": REVIEW_FLS[1]}),
                                 ("fls", "no_network"), "fig6_case1_fair_review_fls", figure=False)
    res["fig7_multi"] = multistart(fair1, log)
    cases = [f"{c}_fair" for c in ("case1", "case2", "case3")] + tight
    res["cases"] = cases
    for c in cases:
        sc = scenario.load(c, overrides)
        res[f"ablation_{c}"] = run(sc, ABLATIONS, f"ablation_{c}")
        res[f"baseline_{c}"] = run(sc, COMPARED, f"baseline_{c}")
        res[f"dominance_{c}"] = dominance_study(sc, COMPARED, log)
    return res


def verdict_rows(res) -> tuple[list, list]:
    """``(fig6, fig7)``: ``(setting, verdict, evidence)`` rows of the verdict table."""
    grid = res["fig6_grid"]
    counts = {v: sum(g["verdict"] == v for g in grid) for v in ("confirmed", "refuted", "undecided", "untestable")}
    sig, gain = ACTIVE
    v6 = [("case1 as printed, sigma_W = 2, Lambda_W = 15", *fig6(res["fig6_case1"])),
          ("case1_fair, sigma_W = 2, Lambda_W = 15 (printed)", *fig6(res["fig6_fair"])),
          (f"case1_fair, sigma_W = {sig:g}, Lambda_W = {gain:g}, FLS at the same gains", *fig6(res["fig6_active"])),
          (f"case1_fair, RBF at sigma_W = {sig:g}, Lambda_W = {gain:g}; FLS at its own scale (`fls_scaled`)",
           *fig6(res["fig6_active"], "fls_scaled"))]
    for c in res["tight"]:
        v6.append((f"{c}, printed gains, FLS at its own scale (`fls_scaled`)", *fig6(res[f"fig6_{c}"], "fls_scaled")))
    v6.append((f"case1_fair, {len(grid)} settings of sigma_W x Lambda_W", "see the grid",
               ", ".join(f"{n} {k}" for k, n in counts.items() if n)))
    ms = res["fig7_multi"]
    v7 = [("case1 as printed, ATVBLF with bounds Q from t = 0", *fig7_case(res["fig7_case1"], "atvblf")),
          ("case1 as printed, wide-bound ATVBLF (p = 1)", *fig7_case(res["fig7_case1"], "atvblf_wide")),
          ("case1_fair, printed start, wide-bound ATVBLF (p = 1)", *fig7_case(res["fig7_fair"], "atvblf_wide")),
          ("case1_fair, printed start, wide-bound ATVBLF (p = 2)", *fig7_case(res["fig7_fair"], "atvblf_wide_p2"))]
    for c in res["tight"]:
        v7.append((f"{c}, printed start, wide-bound ATVBLF (p = 1)", *fig7_case(res[f"fig7_{c}"], "atvblf_wide")))
    for name, p_ in (("atvblf", 1), ("atvblf_p2", 2)):
        v7.append((f"case1_fair, {len(ms['starts'])} admissible starts, ATVBLF p = {p_}", *ms["verdicts"][name]))
    return v6, v7
