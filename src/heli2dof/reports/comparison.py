"""docs/COMPARISON.md: Fig. 6 and 7, ablations and the rig owners' controllers, with verdicts.

Written by ``heli2dof reproduce`` from its own runs. The verdict rules are stated once
(:data:`MATERIAL`, :func:`better`) and printed in the document.
"""

from __future__ import annotations

from pathlib import Path

from functools import partial

from ..analysis.compare import markdown_table, plot_overlay, run_all, write_csv
from ..sim.results import fmt

#: A difference counts when the proposed method's metric is at least 5 % lower.
MATERIAL = 0.05

ABLATIONS = ("proposed", "no_observer", "no_network", "no_barrier", "commanded", "applied")
BASELINES = ("proposed", "pid", "lqr")


def better(a, b) -> str:
    """Per-axis comparison of metric pairs ``a`` (proposed) and ``b`` (other), lower is better.

    ``"both"``: a is at least 5 % lower on both axes; ``"neither"``: on no axis;
    ``"mixed"`` otherwise; ``"n/a"`` when either is missing.
    """
    if a is None or b is None or any(v is None for v in (*a, *b)):
        return "n/a"
    wins = [ai < (1 - MATERIAL) * bi for ai, bi in zip(a, b)]
    return "both" if all(wins) else ("neither" if not any(wins) else "mixed")


def _row(rows, name):
    return next(r for r in rows if r["controller"] == name)


def _pct(a, b) -> str:
    if a is None or b is None:
        return "-"
    return " / ".join("-" if (x is None or y is None or y == 0) else f"{100 * (x - y) / y:+.1f} %"
                      for x, y in zip(a, b))


_f = partial(fmt, digits=3)


def _runs_completed(*rows) -> bool:
    return all(r["result"] is not None and r["status"] == "ok" for r in rows)


def _verdict_fig6(rows) -> tuple[str, str]:
    p, f = _row(rows, "proposed"), _row(rows, "fls")
    if not _runs_completed(p, f):
        return "undecided", f"proposed: {p['status']}, fls: {f['status']}: no completed runs to compare"
    iae = better(p["metrics"]["iae"], f["metrics"]["iae"])
    mx = better(p["metrics"]["max_abs_error"], f["metrics"]["max_abs_error"])
    ev = (f"IAE proposed {_f(p['metrics']['iae'])} vs FLS {_f(f['metrics']['iae'])} (difference "
          f"{_pct(p['metrics']['iae'], f['metrics']['iae'])}); max |e| {_f(p['metrics']['max_abs_error'])} vs "
          f"{_f(f['metrics']['max_abs_error'])}")
    if iae == "both" and mx == "both":
        return "confirmed", ev
    if iae == "neither" and mx == "neither":
        return "refuted", ev + ": the proposed method is not materially better on either axis"
    return "undecided", ev + ": mixed"


def _verdict_fig7(rows) -> tuple[str, str]:
    p, a = _row(rows, "proposed"), _row(rows, "atvblf")
    if a["result"] is None:
        return "undecided", f"ATVBLF cannot start here ({a['message']})"
    if not _runs_completed(p, a):
        return "undecided", f"proposed: {p['status']}, atvblf: {a['status']}"
    st = better(p["metrics"]["itae"], a["metrics"]["itae"])
    osc = better(p["metrics"]["error_total_variation"], a["metrics"]["error_total_variation"])
    ev = (f"convergence (ITAE) proposed {_f(p['metrics']['itae'])} vs ATVBLF {_f(a['metrics']['itae'])} "
          f"({_pct(p['metrics']['itae'], a['metrics']['itae'])}; settling times {_f(p['metrics']['settling_time'])} "
          f"vs {_f(a['metrics']['settling_time'])} s); oscillation (error total variation) "
          f"{_f(p['metrics']['error_total_variation'])} vs {_f(a['metrics']['error_total_variation'])} rad "
          f"({_pct(p['metrics']['error_total_variation'], a['metrics']['error_total_variation'])})")
    if st == "both" and osc == "both":
        return "confirmed", ev
    if st == "neither" and osc == "neither":
        return "refuted", ev + ": neither faster nor less oscillatory by 5 %"
    return "undecided", ev + f": convergence {st}, oscillation {osc}"


def _ablation_lines(rows) -> list[str]:
    p = _row(rows, "proposed")
    out = []
    for r in rows:
        if r["controller"] == "proposed":
            continue
        if p["result"] is None or r["result"] is None:
            out.append(f"- `{r['controller']}`: cannot compare ({r['status']}).")
            continue
        change = "with this change" if r["controller"] in ("commanded", "applied") else "without it"
        if p["status"] == "ok" and r["status"] != "ok":
            out.append(f"- `{r['controller']}`: **matters**: {change} the run ends {r['status']} at "
                       f"t = {r['result'].event_time:.4g} s.")
            continue
        pm, rm = p["metrics"], r["metrics"]
        worse = better(pm["iae"], rm["iae"])
        viol = rm["violation_steps"] - pm["violation_steps"]
        if worse == "both" or viol > 0:
            state = "**matters**"
        elif better(rm["iae"], pm["iae"]) == "both":
            state = "**better without it**"
        else:
            state = "no material effect"
        out.append(f"- `{r['controller']}`: {state}: IAE {_f(rm['iae'])} vs {_f(pm['iae'])} "
                   f"({_pct(rm['iae'], pm['iae'])}); violation steps {rm['violation_steps']} vs {pm['violation_steps']}.")
    return out


def _baseline_lines(rows) -> list[str]:
    p = _row(rows, "proposed")
    out = []
    for name in ("pid", "lqr"):
        r = _row(rows, name)
        if p["result"] is None or r["result"] is None:
            out.append(f"- `{name}`: cannot compare.")
            continue
        pm, rm = p["metrics"], r["metrics"]
        if p["status"] != "ok":
            out.append(f"- `{name}` vs proposed: the proposed method stops ({p['status']} at "
                       f"t = {p['result'].event_time:.4g} s); {name} runs on with {rm['violation_steps']} steps outside "
                       f"the constraint and IAE {_f(rm['iae'])}.")
            continue
        b, w = better(pm["iae"], rm["iae"]), better(rm["iae"], pm["iae"])
        fewer = pm["violation_steps"] <= rm["violation_steps"]
        if b == "both" and fewer:
            v = "**the proposed method is better**"
        elif w == "both" and rm["violation_steps"] <= pm["violation_steps"]:
            v = f"**{name} is better**"
        else:
            v = "**comparable**"
        out.append(f"- `{name}`: {v}: IAE {_f(rm['iae'])} vs proposed {_f(pm['iae'])} ({_pct(rm['iae'], pm['iae'])}); "
                   f"violation steps {rm['violation_steps']} vs {pm['violation_steps']}; total variation of S(u) "
                   f"{_f(rm['total_variation_u'])} vs {_f(pm['total_variation_u'])} V. After the start-up transient "
                   f"(t >= 5 s, not part of the verdict): IAE {_f(rm['iae_steady'])} vs proposed "
                   f"{_f(pm['iae_steady'])} ({_pct(rm['iae_steady'], pm['iae_steady'])}).")
    return out


def write_comparison(docs: Path, out: Path, log=print, overrides=()) -> dict:
    """Run every comparison, write results into ``out/compare_*`` and ``docs/COMPARISON.md``."""
    import matplotlib.pyplot as plt

    from ..scenario import files as scenario
    from .plots import save
    from ..scenario.variants import start_on_reference

    fig_dir = docs / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)

    def run(sc, names, tag):
        rows = run_all(sc, list(names), log=lambda s: None)
        d = out / f"compare_{tag}"
        d.mkdir(parents=True, exist_ok=True)
        write_csv(rows, d / "comparison.csv")
        fig = plot_overlay(rows, d / "tracking", title=f"{sc.name}: {', '.join(names)}")
        save(fig, fig_dir / f"compare_{tag}", formats=("png",), dpi=70)
        plt.close(fig)
        log(f"compare {tag}: wrote {d}")
        return rows

    case1 = scenario.load("case1", overrides)
    fair1 = scenario.load("case1_fair", overrides)
    from dataclasses import replace

    onref = replace(start_on_reference(fair1), name="case1_fair_on_reference")
    x1, x2 = onref.initial.x1, onref.initial.x2
    onref_cmd = (f"heli2dof compare case1_fair --controllers proposed,atvblf --set 'initial.x1=[{x1[0]!r}, {x1[1]!r}]' "
                 f"--set 'initial.x2=[{x2[0]!r}, {x2[1]!r}]'")
    res = {
        "fig6_case1": run(case1, ("proposed", "fls"), "fig6_case1"),
        "fig6_fair": run(fair1, ("proposed", "fls"), "fig6_case1_fair"),
        "fig7_case1": run(case1, ("proposed", "atvblf"), "fig7_case1"),
        "fig7_fair": run(fair1, ("proposed", "atvblf"), "fig7_case1_fair"),
        "fig7_onref": run(onref, ("proposed", "atvblf"), "fig7_case1_fair_on_reference"),
        "all_case1": run(case1, ABLATIONS + ("pid", "lqr", "fls", "atvblf"), "all_case1"),
    }
    for c in ("case1", "case2", "case3"):
        res[f"ablation_{c}"] = run(scenario.load(f"{c}_fair", overrides), ABLATIONS, f"ablation_{c}_fair")
        res[f"baseline_{c}"] = run(scenario.load(f"{c}_fair", overrides), BASELINES, f"baseline_{c}_fair")

    v6 = [("case1 as printed", *_verdict_fig6(res["fig6_case1"])), ("case1_fair", *_verdict_fig6(res["fig6_fair"]))]
    v7 = [("case1 as printed", *_verdict_fig7(res["fig7_case1"])), ("case1_fair", *_verdict_fig7(res["fig7_fair"])),
          ("case1_fair started on the reference", *_verdict_fig7(res["fig7_onref"]))]

    L = ["# Comparisons: FLS, ATVBLF, ablations, PID and LQR", "",
         "*Generated by `heli2dof reproduce` (`make reproduce`); do not edit by hand. Every number comes from the run "
         "that wrote this file. `heli2dof compare SCENARIO --controllers ...` reruns any table.*", "",
         "All controllers run on the same scenario: the same true plant (default uncertainty), disturbance, "
         "reference, constraint and +-24 V saturation (`heli2dof/controllers.py` lists what each one changes). "
         "The paper runs its comparisons \"with the same design parameters as case 1\", so Fig. 6 and 7 are "
         "reproduced on case 1 as printed first. Where a method cannot run there, that is its result, and the "
         "comparison continues on the nearest fair variant (docs/REPRODUCTION.md).", "",
         "Verdict rules: a metric counts as better when it is at least "
         f"{100 * MATERIAL:g} % lower on both axes. A claim is **confirmed** when every metric it names is better, "
         "**refuted** when none is better on either axis, and **undecided** otherwise, or when a run cannot be "
         "compared. Fig. 7's \"faster convergence\" is measured by ITAE (the integral of t |e1|, which weighs late errors), "
         "with the settling time (from when on |e1| < 0.01 rad) reported beside it, and its \"smaller oscillations\" "
         "by the error total variation. Metrics (`heli2dof/metrics.py`): IAE, ISE, ITAE; settling time; "
         "error total variation, the sum of |Delta e1| between samples (oscillation); total variation of S(u) "
         "(chattering); violation steps, outside the scenario's constraint.", "",
         "## Verdicts on the paper's claims", "",
         "| claim | setting | verdict | evidence |", "|---|---|---|---|"]
    for s_, v, e in v6:
        L.append(f"| Fig. 6: proposed tracks better than FLS, with consistently smaller errors | {s_} | **{v}** | {e} |")
    for s_, v, e in v7:
        L.append(f"| Fig. 7: proposed converges faster, with smaller oscillations, than ATVBLF | {s_} | **{v}** | {e} |")
    L += ["", "## Fig. 6: proposed vs FLS", "", "Case 1 as printed (`heli2dof compare case1 --controllers proposed,fls`):",
          "", markdown_table(res["fig6_case1"]), "![fig6 case1](figures/compare_fig6_case1.png)", "",
          "Fair variant (`heli2dof compare case1_fair --controllers proposed,fls`):", "",
          markdown_table(res["fig6_fair"]), "![fig6 fair](figures/compare_fig6_case1_fair.png)", "",
          "## Fig. 7: proposed vs ATVBLF", "",
          "ATVBLF keeps its bounds active from t = 0, so an initial error outside (-Q_g(0), Q_f(0)) prevents it from "
          "starting. Case 1's initial yaw error is 0.2 rad against Q_f(0) = 0.08:", "",
          "Case 1 as printed (`heli2dof compare case1 --controllers proposed,atvblf`):", "",
          markdown_table(res["fig7_case1"]), "",
          "Fair variant (`heli2dof compare case1_fair --controllers proposed,atvblf`):", "",
          markdown_table(res["fig7_fair"]), "",
          "The nearest setting in which ATVBLF can start is the fair variant started on the reference (rule 3 of "
          f"`heli2dof/variants.py`, applied here because ATVBLF needs it): `{onref_cmd}`", "",
          markdown_table(res["fig7_onref"]), "![fig7](figures/compare_fig7_case1_fair_on_reference.png)", "",
          "## Ablations: what each component contributes", "",
          "On the fair variants, where the proposed method meets its constraint (`heli2dof compare caseN_fair "
          f"--controllers {','.join(ABLATIONS)}`). `commanded` restores the observer input as printed.", ""]
    for c in ("case1", "case2", "case3"):
        L += [f"### {c}_fair", "", markdown_table(res[f"ablation_{c}"])]
        L += _ablation_lines(res[f"ablation_{c}"])
        L += [""]
    L += ["## PID and LQR: the controllers rig owners already use", "",
          "Tuned once by the procedure of `heli2dof/tuning.py` (`heli2dof tune`): Nelder-Mead on the ISE of the "
          "shipped `train` scenario, a different reference from every compared case, under the same saturation, "
          "with closed-loop poles bounded by 60 rad/s, the paper's largest gain. They are not retuned per case. "
          "The verdict uses the IAE of the whole run, which the start-up transient dominates when a case starts "
          "off the reference; the IAE after 5 s is given beside it, and the bottom row of each figure shows the "
          "errors after 5 s on their own scale.", ""]
    for c in ("case1", "case2", "case3"):
        L += [f"### {c}_fair (`heli2dof compare {c}_fair --controllers {','.join(BASELINES)}`)", "",
              markdown_table(res[f"baseline_{c}"])]
        L += _baseline_lines(res[f"baseline_{c}"])
        L += ["", f"![baseline {c}](figures/compare_baseline_{c}_fair.png)", ""]
    L += ["### Case 1 as printed, every controller", "",
          "(`heli2dof compare case1 --controllers " + ",".join(ABLATIONS + ("pid", "lqr", "fls", "atvblf")) + "`)", "",
          markdown_table(res["all_case1"]),
          "Controllers without a barrier (`no_barrier`, `pid`, `lqr`) do not stop when they leave the band; their "
          "violation steps count how long they stay outside.", ""]
    (docs / "COMPARISON.md").write_text("\n".join(L) + "\n")
    log(f"comparison: wrote {docs}/COMPARISON.md")
    return {"fig6": v6, "fig7": v7, **res}


__all__ = ["write_comparison", "better", "MATERIAL"]
