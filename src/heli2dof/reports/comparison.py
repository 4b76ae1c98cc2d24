"""docs/COMPARISON.md: Fig. 6 and 7, ablations and the rig owners' controllers, with verdicts.

Written by ``heli2dof reproduce`` from its own runs. Every rule that decides a verdict is in
:mod:`heli2dof.rules` and is quoted in the document with the note of when it was fixed.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np

from ..analysis import rules
from ..analysis.compare import markdown_table, plot_overlay, run_all, write_csv
from ..analysis.rules import better  # noqa: F401  (re-exported: the rule lives in heli2dof.analysis.rules)
from ..sim.results import fmt
from ..storage import write_text

MATERIAL = rules.MATERIAL
ABLATIONS = ("proposed", "no_observer", "no_network", "no_barrier", "commanded", "applied")
BASELINES = ("proposed", "pid", "lqr", "pid_trained", "lqr_trained")
#: The sensitivity grid of Fig. 6 (network.sigma x network.gain), fixed before it was run.
SIGMAS = (2.0, 0.2, 0.02)
GAINS = (15.0, 150.0, 1500.0)
#: Settings beyond the grid, added after the grid had been seen (FLS inert everywhere on it), to
#: ask whether any setting makes the FLS active. Reported, never part of a verdict.
EXTRA = ((0.02, 15000.0), (0.002, 15000.0), (0.002, 150000.0))
FIG7_ATVBLF = ("atvblf", "atvblf_p2")

_f = partial(fmt, digits=3)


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


# ----------------------------------------------------------------------------- Fig. 6
def fig6(rows) -> tuple[str, str]:
    """Fig. 6 verdict (rule ``fig6``) from rows of proposed, fls and no_network."""
    nn = next((r for r in rows if r["controller"] == "no_network"), None)
    p, f = _row(rows, "proposed"), _row(rows, "fls")
    if _ok(p) is None or _ok(f) is None:
        return "undecided", f"proposed: {p['status']}, fls: {f['status']}: no completed runs of both to compare"
    v, ev = rules.fig6_verdict(_ok(p), _ok(f), None if nn is None else _ok(nn))
    share = smaller_share(p, f)
    return v, ev + f"; proposed |e| below FLS's at {_f([100 * s for s in share])} % of samples"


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


def _inert_cell(row, nn) -> str:
    m = _ok(row)
    if m is None:
        return row["status"]
    return "inert" if rules.is_inert(m["iae"], _ok(nn)["iae"]) else "active"


def _sensitivity_table(grid) -> list[str]:
    L = ["| sigma_W | Lambda_W | IAE proposed | IAE FLS | IAE no network | RBF | FLS | verdict |",
         "|---|---|---|---|---|---|---|---|"]
    for g in grid:
        p, f, nn = (_row(g["rows"], n) for n in ("proposed", "fls", "no_network"))
        iae = lambda r: _f(r["metrics"]["iae"]) if _ok(r) else r["status"]  # noqa: E731
        L.append(f"| {g['sigma']:g} | {g['gain']:g} | {iae(p)} | {iae(f)} | {iae(nn)} | {_inert_cell(p, nn)} | "
                 f"{_inert_cell(f, nn)} | **{g['verdict']}** |")
    return L


# ----------------------------------------------------------------------------- Fig. 7
def starts(sc) -> list[dict]:
    """The Fig. 7 starts (rule ``fig7``): the error on one axis at a fraction of the admissible
    bound at t = 0, everything else on the reference."""
    from ..model.reference import reference
    from ..model.time_shift import constraint_bounds

    th, ps, thd, psd, _, _ = reference(0.0, sc.reference.vector())
    qf1, _, qf2, _, qg1, _, qg2, _ = constraint_bounds(0.0, sc.constraint.vector())
    out = []
    for axis, (qf, qg) in enumerate(((qf1, qg1), (qf2, qg2))):
        for frac in rules.START_FRACTIONS:
            z0 = frac * (qf if frac > 0 else qg)
            x1 = [float(th), float(ps)]
            x1[axis] += z0
            v = replace(sc, name=f"{sc.name}_start_{'pitch' if axis == 0 else 'yaw'}_{frac:+g}",
                        initial=replace(sc.initial, x1=tuple(x1), x2=(float(thd), float(psd))))
            out.append({"axis": axis, "fraction": frac, "z0": z0, "scenario": v})
    return out


def multistart(sc, log) -> dict:
    """Run proposed and the ATVBLF variants :data:`FIG7_ATVBLF` from every start of :func:`starts`."""
    res = []
    for st in starts(sc):
        rows = run_all(st["scenario"], ["proposed", *FIG7_ATVBLF], log=lambda s: None)
        res.append({**st, "rows": rows})
    verdicts = {}
    for name in FIG7_ATVBLF:
        per = []
        for st in res:
            p, a = _ok(_row(st["rows"], "proposed")), _ok(_row(st["rows"], name))
            per.append(None if p is None or a is None else rules.fig7_start(p, a, st["axis"]))
        verdicts[name] = rules.fig7_verdict(per)
        log(f"fig7 multi-start vs {name}: {verdicts[name][0]}")
    return {"starts": res, "verdicts": verdicts}


def _multistart_table(ms) -> list[str]:
    names = ("proposed", *FIG7_ATVBLF)
    head = ["axis", "z0 (rad)", "initial.x1"] + [f"{k} {n}" for k in ("settling (s)", f"IAE [0, {rules.EARLY_WINDOW:g}] s",
                                                          "error TV (rad)") for n in names]
    L = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for st in ms["starts"]:
        ax = st["axis"]
        x1 = st["scenario"].initial.x1
        cells = ["pitch" if ax == 0 else "yaw", f"{st['z0']:+.4g}", f"[{x1[0]!r}, {x1[1]!r}]"]
        for key in ("settling_time", "iae_early", "error_total_variation"):
            for n in names:
                m = _ok(_row(st["rows"], n))
                cells.append(_row(st["rows"], n)["status"] if m is None else _f(m[key][ax]))
        L.append("| " + " | ".join(cells) + " |")
    return L


def _x2(ms) -> str:
    x2 = ms["starts"][0]["scenario"].initial.x2
    return f"[{x2[0]!r}, {x2[1]!r}]"


def basis_norms(row) -> dict | None:
    """Range of |H(X)|^2 (RBF, the scenario's network) and |xi(X)|^2 (the 256-rule FLS) along a run."""
    from ..controllers.approximators import fls_basis, fls_width, grid_centres, rbf_basis

    r = row["result"]
    if r is None:
        return None
    n = r.scenario.network
    X = np.column_stack([r[k] for k in ("theta", "psi", "theta_dot", "psi_dot", "theta_d", "psi_d",
                                         "theta_d_dot", "psi_d_dot")])
    c_rbf, c_fls = n.centres(), grid_centres(2, n.centre_min, n.centre_max)
    var_fls = 2.0 * fls_width(2, n.centre_min, n.centre_max) ** 2
    h, xi = np.empty(c_rbf.shape[0]), np.empty(c_fls.shape[0])
    a, b = [], []
    for x in X[::10]:
        rbf_basis(x, c_rbf, n.variance, h)
        fls_basis(x, c_fls, var_fls, xi)
        a.append(float(h @ h))
        b.append(float(xi @ xi))
    return {"rbf": (min(a), max(a)), "fls": (min(b), max(b))}


def _cross_term_note(sc) -> str:
    """The size of the ATVBLF cross term near z = 0 for p = 1 and p = 2, at the bound Q_f(T_x)."""
    from ..controllers.atvblf import atvblf_cross
    from ..model.time_shift import constraint_bounds

    qf = constraint_bounds(sc.constraint.T_x, sc.constraint.vector())[0]
    qg = constraint_bounds(sc.constraint.T_x, sc.constraint.vector())[4]
    z = 0.001
    c1, c2 = atvblf_cross(z, qg, qf, 1.0), atvblf_cross(z, qg, qf, 2.0)
    return (f"Why p matters: the law cancels the cross term c = z^(2p-1) / (k^2p - z^2p) and so feeds it back. Near "
            f"z = 0 it is z / k^2 for p = 1 and z^3 / k^4 for p = 2: at z = {z:g} rad and k = Q_f(T_x) = {qf:.3g} rad, "
            f"c = {c1:.3g} for p = 1 (an extra linear gain of about {c1 / z:.0f} on z) and {c2:.3g} for p = 2 "
            f"({c2 / z:.2g} per rad). With p = 1 the barrier stiffens the loop on small errors everywhere; with p = 2 "
            "it acts only near the bounds, so ATVBLF p = 2 behaves almost like backstepping without a barrier.")


# ----------------------------------------------------------------------------- ablations, baselines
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
        if p["status"] == "completed" and r["status"] != "completed":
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


BASELINE_KEYS = ("iae", "iae_steady", "control_energy", "total_variation_u", "max_abs_u", "saturation_fraction")


def baseline_verdicts(rows) -> list[tuple[str, str, str]]:
    """``(controller, outcome, evidence)`` of the dominance rule, proposed vs each linear law."""
    p = _row(rows, "proposed")
    out = []
    for name in BASELINES[1:]:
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


# ----------------------------------------------------------------------------- document
def write_comparison(docs: Path, out: Path, log=print, overrides=()) -> dict:
    """Run every comparison, write results into ``out/compare_*`` and ``docs/COMPARISON.md``."""
    import matplotlib.pyplot as plt

    from ..analysis.tuning import matched_lqr, matched_pid, proposed_bandwidth
    from ..controllers.approximators import fls_width
    from ..scenario import files as scenario
    from .plots import save

    fig_dir = docs / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)

    def run(sc, names, tag, figure=True):
        rows = run_all(sc, list(names), log=lambda s: None)
        d = out / f"compare_{tag}"
        d.mkdir(parents=True, exist_ok=True)
        write_csv(rows, d / "comparison.csv")
        if figure:
            fig = plot_overlay(rows, d / "tracking", title=f"{sc.name}: {', '.join(names)}")
            save(fig, fig_dir / f"compare_{tag}", formats=("png",), dpi=70)
            plt.close(fig)
        log(f"compare {tag}: wrote {d}")
        return rows

    case1 = scenario.load("case1", overrides)
    fair1 = scenario.load("case1_fair", overrides)
    fig6_names = ("proposed", "fls", "no_network")
    fig7_names = ("proposed", "atvblf", "atvblf_wide", "atvblf_wide_p2")
    res = {
        "fig6_case1": run(case1, fig6_names, "fig6_case1"),
        "fig6_fair": run(fair1, fig6_names, "fig6_case1_fair"),
        "fig7_case1": run(case1, fig7_names, "fig7_case1"),
        "fig7_fair": run(fair1, fig7_names, "fig7_case1_fair"),
        "all_case1": run(case1, ABLATIONS + BASELINES[1:] + ("fls", "atvblf", "atvblf_wide"), "all_case1"),
    }
    res["fig6_grid"] = sensitivity(fair1, log)
    res["fig6_extra"] = sensitivity(fair1, log, EXTRA)
    active = next((g for g in res["fig6_grid"] if g["sigma"] == 0.02 and g["gain"] == 1500.0), None)
    if active is not None:
        res["fig6_active"] = active["rows"]
        d = out / "compare_fig6_case1_fair_sigma0.02_gain1500"
        d.mkdir(parents=True, exist_ok=True)
        write_csv(active["rows"], d / "comparison.csv")
        fig = plot_overlay(active["rows"], d / "tracking", title="case1_fair, sigma_W = 0.02, Lambda_W = 1500")
        save(fig, fig_dir / "compare_fig6_case1_fair_active", formats=("png",), dpi=70)
        plt.close(fig)
    res["fig7_multi"] = multistart(fair1, log)
    for c in ("case1", "case2", "case3"):
        res[f"ablation_{c}"] = run(scenario.load(f"{c}_fair", overrides), ABLATIONS, f"ablation_{c}_fair")
        res[f"baseline_{c}"] = run(scenario.load(f"{c}_fair", overrides), BASELINES, f"baseline_{c}_fair")

    def fig7_case(rows, name):
        """Fig. 7 on one start (the printed one): the wide-bound variant, if both complete."""
        p, a = _row(rows, "proposed"), _row(rows, name)
        if a["result"] is None:
            return "undecided", f"{name} cannot start: {a['message']}"
        pm, am = _ok(p), _ok(a)
        if pm is None or am is None:
            return "undecided", f"proposed: {p['status']}, {name}: {a['status']}: no completed runs of both"
        per = [rules.fig7_start(pm, am, ax) for ax in (0, 1)]
        v, ev = rules.fig7_verdict(per)
        return v, (f"{ev.replace('starts', 'axes')} (the printed start perturbs both axes); settling "
                   f"{_f(pm['settling_time'])} vs {_f(am['settling_time'])} s, IAE [0, {rules.EARLY_WINDOW:g}] s "
                   f"{_f(pm['iae_early'])} vs {_f(am['iae_early'])}, error TV {_f(pm['error_total_variation'])} vs "
                   f"{_f(am['error_total_variation'])} rad")

    grid = res["fig6_grid"]
    counts = {v: sum(g["verdict"] == v for g in grid) for v in ("confirmed", "refuted", "undecided", "untestable")}
    v6 = [("case1 as printed, sigma_W = 2, Lambda_W = 15", *fig6(res["fig6_case1"])),
          ("case1_fair, sigma_W = 2, Lambda_W = 15 (printed)", *fig6(res["fig6_fair"]))]
    if active is not None:
        v6.append(("case1_fair, sigma_W = 0.02, Lambda_W = 1500", active["verdict"], active["evidence"]))
    v6.append((f"case1_fair, {len(grid)} settings of sigma_W x Lambda_W", "see the grid",
               ", ".join(f"{n} {k}" for k, n in counts.items() if n)))
    ms = res["fig7_multi"]
    v7 = [("case1 as printed, ATVBLF with bounds Q from t = 0", *fig7_case(res["fig7_case1"], "atvblf")),
          ("case1 as printed, wide-bound ATVBLF (p = 1)", *fig7_case(res["fig7_case1"], "atvblf_wide")),
          ("case1_fair, printed start, wide-bound ATVBLF (p = 1)", *fig7_case(res["fig7_fair"], "atvblf_wide")),
          ("case1_fair, printed start, wide-bound ATVBLF (p = 2)", *fig7_case(res["fig7_fair"], "atvblf_wide_p2"))]
    for name, p_ in (("atvblf", 1), ("atvblf_p2", 2)):
        v7.append((f"case1_fair, {len(ms['starts'])} admissible starts, ATVBLF p = {p_}", *ms["verdicts"][name]))

    n = scenario.load("case1_fair", overrides).network
    width = fls_width(2, n.centre_min, n.centre_max)
    L = ["# Comparisons: FLS, ATVBLF, ablations, PID and LQR", "",
         "*Generated by `heli2dof reproduce` (`make reproduce`); do not edit by hand. Every number comes from the run "
         "that wrote this file. `heli2dof compare SCENARIO --controllers ... [--set KEY=VALUE]` reruns any table.*", "",
         "All controllers run on the same scenario: the same true plant (default uncertainty), disturbance, "
         "reference, constraint and +-24 V saturation (`heli2dof/analysis/named_controllers.py` lists what each one changes). "
         "The paper runs its comparisons \"with the same design parameters as case 1\", so Fig. 6 and 7 are "
         "run on case 1 as printed first, then on its fair variant `case1_fair` (docs/REPRODUCTION.md), where the "
         "proposed method completes.", "",
         "## The rules", "",
         "Stated once in `heli2dof/analysis/rules.py`, quoted here; each with when it was fixed relative to the results it "
         "decides:", ""]
    L += [f"- **{k}**: {v}." for k, v in rules.COMPARISON_RULES.items()]
    L += [""]
    L += [f"- *When fixed ({k})*: {v}." for k, v in rules.FIXED.items() if k != "C1-C5"]
    L += ["", "Metrics (`heli2dof/analysis/metrics.py`): IAE, ISE, ITAE; settling time (from when on |e1| < 0.01 rad); "
          "error total variation, the sum of |Delta e1| between samples (oscillation); total variation of S(u) "
          "(chattering); control energy, the integral of S(u)^2; violation steps, outside the scenario's constraint.",
          "", "## Verdicts on the paper's claims", "",
          "| claim | setting | verdict | evidence |", "|---|---|---|---|"]
    for s_, v, e in v6:
        L.append(f"| Fig. 6: proposed tracks better than FLS, with consistently smaller errors | {s_} | **{v}** | {e} |")
    for s_, v, e in v7:
        L.append(f"| Fig. 7: proposed converges faster, with smaller oscillations, than ATVBLF | {s_} | **{v}** | {e} |")
    L += ["", "## Fig. 6: proposed vs FLS", "",
          f"The FLS (`fls`, `heli2dof/controllers/approximators.py: fls_basis`) is a standard Wang fuzzy logic system on the same "
          f"8 inputs X = [x1, x2, x_d, x_d']: 2 Gaussian membership functions per input, centred at the ends of the "
          f"RBF network's centre range ({n.centre_min:g} and {n.centre_max:g}; |x_d| and |x_d'| stay below about 1.1), "
          f"with standard deviation {width:g} (half their spacing); 2^8 = 256 rules (every combination), firing "
          "strength the product of the memberships, normalised by the sum over the rules; centre-average "
          "defuzzifier W^T xi(X) with the same adaptive law (46), the same Lambda_W, sigma_W and M_D. "
          "(Before issue 13, `fls` meant the RBF network's 32 diagonal centres normalised, which was nearly "
          "uniform; that basis is gone.) `no_network` leaves W^T H out: it is the yardstick of the inertness rule.",
          "", "Case 1 as printed (`heli2dof compare case1 --controllers proposed,fls,no_network`):", "",
          markdown_table(res["fig6_case1"]), "",
          "`case1_fair` at the printed sigma_W = 2, Lambda_W = 15 "
          "(`heli2dof compare case1_fair --controllers proposed,fls,no_network`):", "",
          markdown_table(res["fig6_fair"]),
          "At sigma_W = 2 the leakage term of (46) dominates: W settles near H e2 / (sigma_W M_D), so W^T H is a "
          "small fraction of the k2 e2 term and the network is inert; the verdict is **untestable** there, not "
          "refuted.", "", "![fig6 fair](figures/compare_fig6_case1_fair.png)", "",
          "### Sensitivity: sigma_W x Lambda_W on `case1_fair`", "",
          "Each row: `heli2dof compare case1_fair --controllers proposed,fls,no_network --set network.sigma=S "
          "--set network.gain=G`. 'inert' / 'active' by the rule above (IAE within 5 % of `no_network` or not). "
          "A run whose state becomes non-finite is `diverged`.", ""]
    L += _sensitivity_table(grid)
    L += ["", "Evidence per setting:", ""]
    L += [f"- sigma_W = {g['sigma']:g}, Lambda_W = {g['gain']:g}: **{g['verdict']}**: {g['evidence']}." for g in grid]
    L += ["", "Beyond the grid (added after the grid had shown the FLS inert at every setting, to ask whether any "
          "setting activates it; not part of any verdict):", ""]
    L += _sensitivity_table(res["fig6_extra"])
    if active is not None:
        L += ["", "sigma_W = 0.02, Lambda_W = 1500 (`heli2dof compare case1_fair --controllers proposed,fls,no_network "
              "--set network.sigma=0.02 --set network.gain=1500`):", "", markdown_table(active["rows"]),
              "![fig6 active](figures/compare_fig6_case1_fair_active.png)", ""]
    bn = basis_norms(_row(res["fig6_fair"], "proposed"))
    L += ["Why: where W follows (46) quasi-statically, W ~ H e2 / (sigma_W M_D), and the network term "
          "M_D^-1 W^T H of (45) adds about |H(X)|^2 / (sigma_W M_D^2) to the gain k2 on e2. At sigma_W = 2, "
          "M_D = 10 that is |H|^2 / 200 against k2 = 15; at sigma_W = 0.02 it is |H|^2 / 2, but W follows that "
          "fast only when Lambda_W sigma_W is (30 /s at Lambda_W = 1500; 0.3 and 3 /s at 15 and 150, where the "
          "RBF network stays inert). The 256 normalised "
          "firing strengths of the FLS sum to 1, so |xi(X)|^2 is small"
          + (f": along the proposed run on `case1_fair`, |xi(X)|^2 lies in [{bn['fls'][0]:.3g}, {bn['fls'][1]:.3g}] "
             f"against |H(X)|^2 in [{bn['rbf'][0]:.3g}, {bn['rbf'][1]:.3g}] for the RBF network (32 unnormalised "
             "Gaussians of variance 16)" if bn else "")
          + ". With the same Lambda_W and sigma_W the FLS's output is that much weaker. The max |e| part of the rule is decided on the yaw axis by the "
          "initial error (0.2 rad at t = 0), which no controller can change.", "",
          "## Fig. 7: proposed vs ATVBLF", "",
          "**Cannot start is a consequence of a choice.** The ATVBLF instance of NOTES (`atvblf`) keeps the bounds Q "
          "active from t = 0, so an initial error outside (-Q_g(0), Q_f(0)) = (-0.09, 0.08) rad is not admissible; "
          "case 1 starts 0.2 rad off in yaw. Tee, Ren and Ge allow any smooth time-varying bounds: `atvblf_wide` "
          f"uses k(t) = Q(t) + {rules.ATVBLF_WIDE:g} (1 - omega(t)) (equal to Q on [T_x, T_y], wider by up to "
          f"{rules.ATVBLF_WIDE:g} rad outside; its derivative is analytic and tested by finite differences), and "
          "starts on case 1.", "",
          "Case 1 as printed (`heli2dof compare case1 --controllers " + ",".join(fig7_names) + "`):", "",
          markdown_table(res["fig7_case1"]), "",
          "`case1_fair` from its printed start (`heli2dof compare case1_fair --controllers " + ",".join(fig7_names)
          + "`):", "", markdown_table(res["fig7_fair"]), "![fig7 fair](figures/compare_fig7_case1_fair.png)", "",
          "### Multi-start on `case1_fair`", "",
          "Convergence can only be judged from a non-zero initial error (from the reference, the settling times are "
          f"0 and 0). Starts: the error of one axis at {', '.join(f'{f:+g}' for f in rules.START_FRACTIONS)} times "
          "the bound at t = 0 on its side (Q_f(0) above, Q_g(0) below, so every start is admissible for ATVBLF with "
          "the bounds active), the other axis and both rates on the reference; metrics on the started axis. "
          "Reproduce one: `heli2dof compare case1_fair --controllers proposed,atvblf,atvblf_p2 --set "
          "'initial.x1=[THETA, PSI]' --set 'initial.x2=" + _x2(ms) + "'` with `initial.x1` from the table "
          "(`heli2dof.comparison_report.starts` builds them).", ""]
    L += _multistart_table(ms)
    L += ["", *(f"- vs `{k}`: **{v}**: {e}." for k, (v, e) in ms["verdicts"].items()), "",
          _cross_term_note(fair1), "",
          "## Ablations: what each component contributes", "",
          "On the fair variants, where the proposed method meets its constraint (`heli2dof compare caseN_fair "
          f"--controllers {','.join(ABLATIONS)}`). `commanded` restores the observer input as printed. "
          "`no_network` is run at the printed sigma_W = 2, where the network is inert (see Fig. 6).", ""]
    for c in ("case1", "case2", "case3"):
        L += [f"### {c}_fair", "", markdown_table(res[f"ablation_{c}"])]
        L += _ablation_lines(res[f"ablation_{c}"])
        L += [""]
    L += ["## PID and LQR: the controllers rig owners already use", "",
          "**Tuned at a matched bandwidth, per case** (`heli2dof/analysis/tuning.py`): the proposed controller's linearised "
          "error dynamics have poles at -k1 and -k2, so its bandwidth is max(k1, k2) per axis (the paper's gains differ "
          "per case; each section below states them). `pid` puts a triple pole there; `lqr` scales the trained LQR weights until "
          "its largest closed-loop pole is there. The gains are computed from the scenario when the comparison runs. "
          "`pid_trained`, `lqr_trained` are the gains of the training procedure (`heli2dof tune`, Nelder-Mead on "
          "the ISE of the `train` scenario; its 60 rad/s pole bound never binds, the search without it returns the "
          "same gains), the same for every case.", "",
          "No winner is named where none dominates: the rule compares IAE, control energy and the total variation "
          "of S(u); lower error bought with more effort or chattering is a trade-off.", ""]
    for c in ("case1", "case2", "case3"):
        sc_c = scenario.load(f"{c}_fair", overrides)
        pid, lqr = matched_pid(sc_c), matched_lqr(sc_c)
        L += [f"### {c}_fair (`heli2dof compare {c}_fair --controllers {','.join(BASELINES)}`)", "",
              f"Bandwidth {_f(list(proposed_bandwidth(sc_c)))} rad/s: PID kp {_f(list(pid.kp))}, ki {_f(list(pid.ki))}, "
              f"kd {_f(list(pid.kd))}; LQR q_angle {lqr.q_angle:.4g}, q_rate {lqr.q_rate:.4g}, q_integral "
              f"{lqr.q_integral:.4g}.", "",
              markdown_table(res[f"baseline_{c}"], keys=BASELINE_KEYS)]
        L += [f"- `{name}` vs proposed: **{o}**: {e}." for name, o, e in baseline_verdicts(res[f"baseline_{c}"])]
        L += ["", f"![baseline {c}](figures/compare_baseline_{c}_fair.png)", ""]
    L += ["### Case 1 as printed, every controller", "",
          "(`heli2dof compare case1 --controllers " + ",".join(ABLATIONS + BASELINES[1:] + ("fls", "atvblf", "atvblf_wide"))
          + "`)", "", markdown_table(res["all_case1"]),
          "Controllers without a barrier (`no_barrier`, `pid`, `lqr`) do not stop when they leave the band; their "
          "violation steps count how long they stay outside.", ""]
    write_text(docs / "COMPARISON.md", "\n".join(L) + "\n")
    log(f"comparison: wrote {docs}/COMPARISON.md")
    return {"fig6": v6, "fig7": v7, **res}


__all__ = ["write_comparison", "better", "MATERIAL", "starts", "multistart", "sensitivity", "fig6"]
