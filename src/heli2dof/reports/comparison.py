"""docs/COMPARISON.md: Fig. 6 and 7, ablations and the rig owners' controllers, with verdicts.

Written by ``heli2dof reproduce`` from its own runs. Every rule that decides a verdict is in
:mod:`heli2dof.analysis.rules` and is quoted in the document with the note of when it was fixed.
"""

from __future__ import annotations

from pathlib import Path

from ..analysis import rules
from ..analysis.compare import markdown_table
from ..analysis.rules import better  # noqa: F401  (re-exported: the rule lives in heli2dof.analysis.rules)
from ..storage import write_text
from .comparison_runs import (  # noqa: F401  (re-exported: the runs and verdicts are read from here too)
    ABLATIONS, ACTIVE, ALL_CASE1, BASELINE_KEYS, BASELINES, COMPARED, EXTRA, FIG6_NAMES, FIG7_ATVBLF, FIG7_NAMES, GAINS,
    LEARNED, REVIEW_FLS, SIGMAS, TIGHT, _f, _ok, _pct, _row, baseline_verdicts, basis_norms, dominance_study,
    draw_scenarios, fig6, fig7_case, multistart, run_comparisons, runnable, sensitivity, smaller_share, start_scenario,
    starts, verdict_rows,
)

MATERIAL = rules.MATERIAL


# ----------------------------------------------------------------------------- Fig. 6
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


# ----------------------------------------------------------------------------- dominance over many runs
def _spread(v) -> str:
    return "-" if v is None else f"{v[1]:.3g} [{v[0]:.3g}, {v[2]:.3g}]"


def _dominance_outcome(name, outcome, first="proposed") -> str:
    return {"a": f"{first} dominates", "b": f"{name} dominates"}.get(outcome, outcome)


def _dominance_table(study) -> list[str]:
    n = len(study["draws"])
    L = [f"| vs | outcome | successes (proposed / it, of {n}) | McNemar | single-run rule per draw (proposed / it / "
         "trade-off) | IAE proposed: median [min, max] | IAE it | Wilcoxon IAE | energy Wilcoxon | S(u) TV Wilcoxon |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for name, v in study["versus"].items():
        mc = v["success"]
        wins = v["single_run_wins"]
        m = v["metrics"]

        def w(key):
            x = m[key]
            lower = f"lower {x['a_lower']} / {x['b_lower']} of {x['n']}"
            return f"{lower}, median ratio {x['median_ratio']:.3g}, p = {x['p_value']:.3g}" if x["n"] else "no pair"

        L.append(f"| `{name}` | **{_dominance_outcome(name, v['outcome'])}** | "
                 f"{mc['both_succeed'] + mc['a_only']} / {mc['both_succeed'] + mc['b_only']} | "
                 f"{mc['a_only']}-{mc['b_only']} discordant, p = {mc['p_value']:.3g} | "
                 f"{wins['a']} / {wins['b']} / {wins['trade-off']}"
                 + (f" ({wins['not both completed']} not both completed)" if wins["not both completed"] else "")
                 + f" | {_spread(m['iae']['spread_a'])} | {_spread(m['iae']['spread_b'])} | {w('iae')} | "
                 f"{w('control_energy')} | {w('total_variation_u')} |")
    return L


def _draws_table(study) -> list[str]:
    L = ["| draw | phase (rad) | z0 pitch / yaw (rad) | " + " | ".join(f"IAE {n}" for n in study["per"]) + " |",
         "|" + "---|" * (3 + len(study["per"]))]
    for i, d in enumerate(study["draws"]):
        cells = [str(d["k"]), f"{d['phase']:.4g}", f"{d['z0'][0]:+.4g} / {d['z0'][1]:+.4g}"]
        for n, runs in study["per"].items():
            x = runs[i]
            cells.append(x["status"] if x["metrics"] is None else f"{sum(x['metrics']['iae']):.3g}")
        L.append("| " + " | ".join(cells) + " |")
    return L


# ----------------------------------------------------------------------------- document
def _intro_and_rules(v6, v7) -> list[str]:
    L = ["# Comparisons: FLS, ATVBLF, ablations, PID, LQR, sliding mode and a safe RL agent", "",
         "*Generated by `heli2dof reproduce` (`make reproduce`); do not edit by hand. Every number comes from the run "
         "that wrote this file. `heli2dof compare SCENARIO --controllers ... [--set KEY=VALUE]` reruns any table.*", "",
         "All controllers run on the same scenario: the same true plant (default uncertainty), disturbance, "
         "reference, constraint and +-24 V saturation (`heli2dof/analysis/named_controllers.py` lists what each one "
         "changes). The paper runs its comparisons \"with the same design parameters as case 1\", so Fig. 6 and 7 are "
         "run on case 1 as printed first, then on its fair variant `case1_fair` (docs/REPRODUCTION.md), where the "
         "proposed method completes. Every verdict below is from one deterministic run per controller and "
         "setting unless it says otherwise; the dominance verdicts are also decided over "
         f"{rules.DOMINANCE_DRAWS} paired draws (section 'Dominance over {rules.DOMINANCE_DRAWS} draws').", "",
         "## The rules", "",
         "Stated once in `heli2dof/analysis/rules.py`, quoted here; each with when it was fixed relative to the "
         "results it decides:", ""]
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
    return L


def _fig6_section(res, n, overrides) -> list[str]:
    from ..analysis.named_controllers import fls_scale
    from ..controllers.approximators import fls_width
    from ..scenario import files as scenario

    width = fls_width(2, n.centre_min, n.centre_max)
    grid = res["fig6_grid"]
    names = ",".join(FIG6_NAMES)
    L = ["", "## Fig. 6: proposed vs FLS", "",
         f"The FLS (`fls`, `heli2dof/controllers/approximators.py: fls_basis`) is a standard Wang fuzzy logic system on "
         f"the same 8 inputs X = [x1, x2, x_d, x_d']: 2 Gaussian membership functions per input, centred at the ends "
         f"of the RBF network's centre range ({n.centre_min:g} and {n.centre_max:g}; |x_d| and |x_d'| stay below about "
         f"1.1), with standard deviation {width:g} (half their spacing); 2^8 = 256 rules (every combination), firing "
         "strength the product of the memberships, normalised by the sum over the rules; centre-average "
         "defuzzifier W^T xi(X) with the same adaptive law (46), the same Lambda_W, sigma_W and M_D. "
         "(Before issue 13, `fls` meant the RBF network's 32 diagonal centres normalised, which was nearly "
         "uniform; that basis is gone.) `no_network` leaves W^T H out: it is the yardstick of the inertness rule. "
         "`fls_scaled` is the FLS at its own basis's scale (below).",
         "", f"Case 1 as printed (`heli2dof compare case1 --controllers {names}`):", "",
         markdown_table(res["fig6_case1"]), "",
         f"`case1_fair` at the printed sigma_W = 2, Lambda_W = 15 (`heli2dof compare case1_fair --controllers {names}`):",
         "", markdown_table(res["fig6_fair"]),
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
    bn = basis_norms(_row(res["fig6_fair"], "proposed"))
    fair1 = scenario.load("case1_fair", overrides)
    act = res["fig6_active"]
    c = fls_scale(_row(act, "proposed")["result"].scenario) if _row(act, "proposed")["result"] is not None \
        else fls_scale(fair1)
    sig, gain = ACTIVE
    L += ["", "Why the FLS is inert at every setting of the grid: where W follows (46) quasi-statically, "
          "W ~ H e2 / (sigma_W M_D), and the network term M_D^-1 W^T H of (45) adds about |H(X)|^2 / (sigma_W M_D^2) to "
          "the gain k2 on e2. At sigma_W = 2, M_D = 10 that is |H|^2 / 200 against k2 = 15; at sigma_W = 0.02 it is "
          "|H|^2 / 2, but W follows that fast only when Lambda_W sigma_W is (30 /s at Lambda_W = 1500; 0.3 and 3 /s "
          "at 15 and 150, where the RBF network stays inert). The 256 normalised firing strengths of the FLS sum to "
          "1, so |xi(X)|^2 is small"
          + (f": along the proposed run on `case1_fair`, |xi(X)|^2 lies in [{bn['fls'][0]:.3g}, {bn['fls'][1]:.3g}] "
             f"against |H(X)|^2 in [{bn['rbf'][0]:.3g}, {bn['rbf'][1]:.3g}] for the RBF network (32 unnormalised "
             "Gaussians of variance 16)" if bn else "")
          + ". With the same Lambda_W and sigma_W the FLS's output is that much weaker: its gains are scaled for "
          "the RBF basis.", "",
          "### Each approximator where it is active", "",
          "**Scaling rule** (`heli2dof/analysis/named_controllers.py: fls_scale`, fixed before the scaled FLS was "
          "run): c = mean |H(X)|^2 / mean |xi(X)|^2 along the reference (x on x_d, every "
          "0.01 s of the run), and `fls_scaled` runs the FLS at sigma_W / c and Lambda_W c. Then its quasi-static "
          "added gain |xi|^2 / (sigma_W M_D^2) equals the RBF network's at (sigma_W, Lambda_W) and its adaptation "
          f"rate Lambda_W sigma_W is the same. On `case1_fair` c = {c:.4g}: at the RBF's active setting "
          f"sigma_W = {sig:g}, Lambda_W = {gain:g} the FLS runs at sigma_W = {sig / c:.3g}, Lambda_W = {gain * c:.4g} "
          f"(`heli2dof compare case1_fair --controllers {names} --set network.sigma={sig:g} --set "
          f"network.gain={gain:g}`):", "", markdown_table(act),
          "![fig6 active](figures/compare_fig6_case1_fair_active.png)", ""]
    rf = res["fig6_review_fls"]
    f_, nn = _row(rf, "fls"), _row(rf, "no_network")
    if _ok(f_) and _ok(nn):
        state = "active" if not rules.is_inert(_ok(f_)["iae"], _ok(nn)["iae"]) else "inert"
        L += [f"The setting the review reported (sigma_W = {REVIEW_FLS[0]:g}, Lambda_W = {REVIEW_FLS[1]:g}; "
              f"`heli2dof compare case1_fair --controllers fls,no_network --set network.sigma={REVIEW_FLS[0]:g} --set "
              f"network.gain={REVIEW_FLS[1]:g}`): FLS IAE {_f(_ok(f_)['iae'])} against {_f(_ok(nn)['iae'])} without a "
              f"network: **{state}** by the rule; it is near the rule's {sig / c:.3g}, {gain * c:.4g} "
              f"(c = {c:.4g} against the review's about {sig / REVIEW_FLS[0]:.0f}).", ""]
    return L


def _fig7_section(res, fair1) -> list[str]:
    ms = res["fig7_multi"]
    names = ",".join(FIG7_NAMES)
    L = ["## Fig. 7: proposed vs ATVBLF", "",
         "**Cannot start is a consequence of a choice.** The ATVBLF instance of NOTES (`atvblf`) keeps the bounds Q "
         "active from t = 0, so an initial error outside (-Q_g(0), Q_f(0)) = (-0.09, 0.08) rad is not admissible; "
         "case 1 starts 0.2 rad off in yaw. Tee, Ren and Ge allow any smooth time-varying bounds: `atvblf_wide` "
         f"uses k(t) = Q(t) + {rules.ATVBLF_WIDE:g} (1 - omega(t)) (equal to Q on [T_x, T_y], wider by up to "
         f"{rules.ATVBLF_WIDE:g} rad outside; its derivative is analytic and tested by finite differences), and "
         "starts on case 1. `no_barrier` (backstepping without a barrier) is the yardstick of the rule's "
         "inertness test: where both barrier laws are within 5 % of it in IAE, the comparison is untestable.", "",
         f"Case 1 as printed (`heli2dof compare case1 --controllers {names}`):", "",
         markdown_table(res["fig7_case1"]), "",
         f"`case1_fair` from its printed start (`heli2dof compare case1_fair --controllers {names}`):", "",
         markdown_table(res["fig7_fair"]), "![fig7 fair](figures/compare_fig7_case1_fair.png)", ""]
    for c in res["tight"]:
        L += [f"`{c}` from its printed start (`heli2dof compare {c} --controllers {names}`):", "",
              markdown_table(res[f"fig7_{c}"]), ""]
    L += ["### Multi-start on `case1_fair`", "",
          "Convergence can only be judged from a non-zero initial error (from the reference, the settling times are "
          f"0 and 0). Starts: the error of one axis at {', '.join(f'{f:+g}' for f in rules.START_FRACTIONS)} times "
          "the bound at t = 0 on its side (Q_f(0) above, Q_g(0) below, so every start is admissible for ATVBLF with "
          "the bounds active), the other axis and both rates on the reference; metrics on the started axis. "
          "Reproduce one: `heli2dof compare case1_fair --controllers proposed,atvblf,atvblf_p2,no_barrier --set "
          "'initial.x1=[THETA, PSI]' --set 'initial.x2=" + _x2(ms) + "'` with `initial.x1` from the table "
          "(`heli2dof.reports.comparison.starts` builds them).", ""]
    L += _multistart_table(ms)
    L += ["", *(f"- vs `{k}`: **{v}**: {e}." for k, (v, e) in ms["verdicts"].items()), "", _cross_term_note(fair1), ""]
    return L


def _ablation_section(res) -> list[str]:
    L = ["## Ablations: what each component contributes", "",
         "On the fair (and tight) variants (`heli2dof compare CASE --controllers "
         f"{','.join(ABLATIONS)}`). `commanded` restores the observer input as printed. "
         "`no_network` is run at the printed sigma_W = 2, where the network is inert (see Fig. 6).", ""]
    for c in res["cases"]:
        L += [f"### {c}", "", markdown_table(res[f"ablation_{c}"])]
        L += _ablation_lines(res[f"ablation_{c}"])
        L += [""]
    return L


def _ran(sc, names) -> str:
    """The ``--controllers`` list of a command that reruns a table: the names that ran on ``sc``
    (a controller without a trained policy there would make the command exit 2)."""
    return ",".join(n for n in names if runnable(sc, n))


def _learned_text() -> str:
    return (f"`{LEARNED}` is the safe RL baseline (a PPO-Lagrangian policy trained in the gymnasium environment with "
            "the constraint as a cost, `heli2dof train-rl`, run by a numpy forward pass of its shipped weights with "
            "the information of a Python controller: sensed angles and rates and the reference, at 100 Hz, inside "
            "the same saturation box; docs/BEYOND.md has its training budget). It is trained per scenario and runs "
            "under the same rules as the other baselines wherever a policy was shipped for the scenario (the draws "
            "of a scenario use its policy); elsewhere its row says `no policy` and it is not in the command. Its "
            "run is in the tables, not in the overlay figures.")


def _baseline_section(res, overrides) -> list[str]:
    from ..analysis.tuning import matched_lqr, matched_pid, matched_smc, proposed_bandwidth
    from ..scenario import files as scenario

    train = scenario.load("train", overrides)
    L = ["## PID, LQR and sliding mode: the controllers rig owners already use, and a model-based one", "",
         "**Tuned at a matched bandwidth, per case** (`heli2dof/analysis/tuning.py`): the proposed controller's "
         "linearised error dynamics have poles at -k1 and -k2, so its bandwidth is max(k1, k2) per axis (the paper's "
         "gains differ per case; each section below states them). `pid` puts a triple pole there; `lqr` scales the "
         "trained LQR weights until its largest closed-loop pole is there; `smc` (sliding mode on the nominal model: "
         "s = e' + lam e, desired acceleration x_d'' - lam e' - k s - eta sat(s / phi), inverted through the nominal "
         "B and N of (6)-(7)) puts a double pole there inside its boundary layer: lam = w, k = eta / phi = w / 2, "
         "eta the disturbance's acceleration bound. The gains are computed from the scenario when the comparison "
         "runs. `pid_trained`, `lqr_trained`, `smc_trained` are the gains of the training procedure (`heli2dof "
         "tune`, Nelder-Mead on the ISE of the `train` scenario; its 60 rad/s pole bound never binds), the same for "
         f"every case: SMC double poles {_f(list(train.smc.lam))} rad/s, eta {_f(list(train.smc.eta))} rad/s^2, "
         f"phi {_f(list(train.smc.phi))} rad/s.", "",
         "No winner is named where none dominates: the rule compares IAE, control energy and the total variation "
         "of S(u); lower error bought with more effort or chattering is a trade-off. The single-run verdicts come "
         "first; the many-run verdicts, which decide, follow in the next section.", "", _learned_text(), ""]
    for c in res["cases"]:
        sc_c = scenario.load(c, overrides)
        pid, lqr, smc = matched_pid(sc_c), matched_lqr(sc_c), matched_smc(sc_c)
        L += [f"### {c} (`heli2dof compare {c} --controllers {_ran(sc_c, COMPARED)}`)", "",
              f"Bandwidth {_f(list(proposed_bandwidth(sc_c)))} rad/s: PID kp {_f(list(pid.kp))}, ki {_f(list(pid.ki))}, "
              f"kd {_f(list(pid.kd))}; LQR q_angle {lqr.q_angle:.4g}, q_rate {lqr.q_rate:.4g}, q_integral "
              f"{lqr.q_integral:.4g}; SMC lam {_f(list(smc.lam))}, k {_f(list(smc.k))}, eta {_f(list(smc.eta))}, "
              f"phi {_f(list(smc.phi))}.", "",
              markdown_table(res[f"baseline_{c}"], keys=BASELINE_KEYS)]
        L += [f"- `{name}` vs proposed (one run): **{o}**: {e}." for name, o, e in baseline_verdicts(res[f"baseline_{c}"])]
        L += ["", f"![baseline {c}](figures/compare_baseline_{c}.png)", ""]
    return L


def _dominance_section(res) -> list[str]:
    n = rules.DOMINANCE_DRAWS
    L = [f"## Dominance over {n} draws", "",
         f"Rule `dominance_runs` above: every controller of the baseline comparison on the same {n} draws of start "
         "and disturbance phase (`heli2dof.reports.comparison.draw_scenarios` builds them; one is `heli2dof compare "
         f"CASE --controllers {','.join(COMPARED)} (without `{LEARNED}` where it has no policy) --set 'initial.x1=[...]' "
         "--set 'initial.x2=[...]' --set "
         "disturbance.phase=...` with the values of the draws table). 'successes': runs that complete with no "
         "violation step; 'lower a / b of n': draws on which the proposed / the other has the lower value (summed "
         "over both axes); 'median ratio': of proposed / the other per draw; p two-sided; IAE median [min, max] over the "
         "draws where the controller completes.", ""]
    for c in res["cases"]:
        st_ = res[f"dominance_{c}"]
        L += [f"### {c}", ""] + _dominance_table(st_)
        L += [f"| `{name}` | **no policy** (not run) | - | - | - | - | - | - | - | - |" for name in st_.get("no_policy", ())]
        L += ["", "IAE (pitch + yaw) per draw:", ""] + _draws_table(st_) + [""]
    return L


def safety_groups(res: dict, case: str) -> dict:
    """Per controller of :data:`COMPARED`, the metrics of its runs on ``case``: the printed start
    (the baseline section's run) and every draw of the dominance study, each run that started
    (a stopped one included: it counts as a failure); :data:`heli2dof.reports.safety.NO_POLICY`
    for a controller that had no policy for the case."""
    from .safety import NO_POLICY

    base, dom = res[f"baseline_{case}"], res[f"dominance_{case}"]
    groups = {}
    for name in COMPARED:
        row = _row(base, name)
        if row["status"] == NO_POLICY:
            groups[name] = NO_POLICY
            continue
        runs = [row["metrics"]] + [x["all_metrics"] for x in dom["per"].get(name, ())]
        groups[name] = [m for m in runs if m is not None]  # a run that could not start has no metrics
    return groups


def safety_section(res: dict) -> list[str]:
    """The safety metrics (reports/safety.py) of every controller of the baseline sections, one table per
    case of ``res["cases"]``, over its printed start and the draws of the dominance study."""
    from .safety import DEFINITIONS, safety_table

    L = ["## Safety metrics", "", DEFINITIONS + f" Per case, each controller's runs: the printed start (the baseline "
         f"section) and the {rules.DOMINANCE_DRAWS} draws of the dominance study, one run each (a run that could not "
         "start is left out).", ""]
    for c in res["cases"]:
        L += [f"### {c}", ""] + safety_table(safety_groups(res, c)) + [""]
    return L


def write_comparison(docs: Path, out: Path, log=print, overrides=()) -> dict:
    """Run every comparison, write results into ``out/compare_*`` and ``docs/COMPARISON.md``."""
    from ..scenario import files as scenario

    fig_dir = docs / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    res = run_comparisons(out, fig_dir, log, overrides)
    v6, v7 = verdict_rows(res)
    fair1 = scenario.load("case1_fair", overrides)
    L = _intro_and_rules(v6, v7)
    L += _fig6_section(res, fair1.network, overrides)
    L += _fig7_section(res, fair1)
    L += _ablation_section(res)
    L += _baseline_section(res, overrides)
    L += _dominance_section(res)
    L += safety_section(res)
    case1 = scenario.load("case1", overrides)
    L += ["## Case 1 as printed, every controller", "",
          "(`heli2dof compare case1 --controllers " + _ran(case1, ALL_CASE1) + "`)", "", markdown_table(res["all_case1"]),
          "Controllers without a barrier (`no_barrier`, `pid`, `lqr`, `smc`) do not stop when they leave the band; "
          "their violation steps count how long they stay outside.", ""]
    write_text(docs / "COMPARISON.md", "\n".join(L) + "\n")
    log(f"comparison: wrote {docs}/COMPARISON.md")
    return {"fig6": v6, "fig7": v7, **res}


__all__ = ["write_comparison", "better", "MATERIAL", "starts", "start_scenario", "multistart", "sensitivity", "fig6",
           "draw_scenarios", "dominance_study", "run_comparisons", "verdict_rows"]
