"""The robustness study of ``heli2dof reproduce``: docs/ROBUSTNESS.md.

For the proposed controller on the fair variants, and PID and LQR on the same scenarios,
the share of runs that meet C1-C3 (:func:`heli2dof.analysis.study.claims`) as the relative error of
the plant parameters grows. At level r every uncertain parameter (all of the plant's but g)
is drawn independently, uniformly in [-r, r], replacing the scenario's fixed perturbation;
the disturbance amplitude (``disturbance.scale``, uniform in [0.5, 1.5]), its phase
(``disturbance.phase``, uniform in [0, 2 pi)) and the initial angles (uniform within +-0.05 rad
of the scenario's) are drawn too. The same draws (scaled
by r) serve every level and controller. Each study is one sweep (:mod:`heli2dof.analysis.sweep`), its
spec written beside its results, so every number here comes from a command anyone can rerun.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import fields
from pathlib import Path
from typing import Callable

from ..storage import write_bytes, write_text

LEVELS = (0.0, 0.1, 0.2, 0.3, 0.5)
STUDIES = (("case1_fair", 40), ("case3_fair", 40))
CONTROLLERS = ("proposed", "pid", "lqr")
#: The learned baseline (controllers/rl.py): in a study wherever a policy was shipped for its scenario
#: (the draws use it), a "no policy" row in the study's tables elsewhere.
LEARNED = "rl"
SEED = 2025
INITIAL_SPREAD = 0.05
DISTURBANCE = (0.5, 1.5)
DOC_DPI = 70


#: The step of the realism ladder (:data:`heli2dof.analysis.realism.LADDER`) the rig study runs at.
RIG_STEP = "noise"


def rig_overrides() -> dict | None:
    """The sampled loop and sensor of the rig (the realism ladder up to :data:`RIG_STEP`), if available."""
    try:
        from ..analysis.realism import ladder_overrides
    except ImportError:  # pragma: no cover - a build without the sampled loop
        return None
    return ladder_overrides(RIG_STEP)


def study_controllers(scenario: str) -> tuple[str, ...]:
    """The controllers of the study on ``scenario``: :data:`CONTROLLERS`, and :data:`LEARNED` where a
    policy was trained for the scenario."""
    from ..controllers.rl import has_policy
    from ..scenario.files import load as load_scenario

    return CONTROLLERS + ((LEARNED,) if has_policy(load_scenario(scenario)) else ())


def _missing(st: dict) -> list[str]:
    """The controllers of the design that did not run in this study for want of a policy."""
    return [c for c in (*CONTROLLERS, LEARNED) if c not in st["spec"].controllers]


def _params() -> list[str]:
    from ..model.plant import PlantParameters

    return [f.name for f in fields(PlantParameters) if f.name != "g_v"]


def initial_box(sc, spread: float = INITIAL_SPREAD) -> tuple[list[float], list[float]]:
    """``initial.x1`` +- ``spread`` per axis, shrunk (by 0.8 per try) where the barrier refuses the corner.

    Where the bounds are active at t = 0 (``T_x = 0``), a start near them is refused
    (:class:`~heli2dof.InfeasibleInitialCondition`); the box keeps every draw startable, so a
    failure is the controller's, not the draw's.
    """
    from ..errors import InfeasibleInitialCondition
    from ..scenario.files import override
    from ..analysis.named_controllers import simulate

    x1 = list(sc.initial.x1)
    probe = override(sc, {"duration": sc.dt * sc.substeps, "record_every": 1})  # one period: just the start
    lo, hi = [], []
    for axis in range(2):
        for sign, target in ((-1.0, lo), (1.0, hi)):
            s = spread
            for _ in range(40):
                x = list(x1)
                x[axis] = x1[axis] + sign * s
                try:
                    simulate(override(probe, {"initial.x1": x}))
                    break
                except InfeasibleInitialCondition:
                    s *= 0.8
            target.append(round(x1[axis] + sign * s, 6))
    return lo, hi


def spec_text(scenario: str, samples: int, extra_set: dict | None = None, seed: int = SEED) -> str:
    """The sweep specification of one study (also shipped as sweeps/robustness_<scenario>.toml)."""
    from ..scenario.files import load as load_scenario
    from ..scenario.files import toml_value

    sc = load_scenario(scenario)
    lines = [
        f"# Robustness study of docs/ROBUSTNESS.md on {scenario} (written by heli2dof.reports.robustness.spec_text).",
        "# At level relative_error = r each plant parameter but g is drawn uniformly in [-r, r] (replacing the",
        "# scenario's fixed perturbation); disturbance amplitude and phase and initial angles are drawn too.",
        f'description = "Robustness of {", ".join(study_controllers(scenario))} on {scenario} against relative '
        'parameter errors, disturbance amplitude and phase, and initial state"',
        f'scenario = "{scenario}"',
        f"controllers = {toml_value(list(study_controllers(scenario)))}",
        f"samples = {samples}",
        f"seed = {seed}",
        "",
        "[set]",
    ]
    for k, v in (extra_set or {}).items():
        lines.append(f'"{k}" = {toml_value(v)}')
    lines += ["", "[scale]", f"relative_error = {toml_value(list(LEVELS))}", "", "[vary]"]
    for p in _params():
        lines.append(f'"plant.uncertainty.{p}" = {{ uniform = [-1.0, 1.0], scale = "relative_error" }}')
    lines.append(f'"disturbance.scale" = {{ uniform = {toml_value(list(DISTURBANCE))} }}')
    lines.append(f'"disturbance.phase" = {{ uniform = [0.0, {toml_value(2 * math.pi)}] }}')
    lo, hi = initial_box(sc)
    lines.append(f'"initial.x1" = {{ uniform = [{toml_value(lo)}, {toml_value(hi)}] }}')
    return "\n".join(lines) + "\n"


def _save_fig(src: Path, dst: Path) -> Path:
    dst.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(dst, src.read_bytes())
    return dst


def run_study(name: str, text: str, out: Path, log: Callable[[str], None], workers: int | None = None,
              fresh: bool = True) -> dict:
    """Run one study's sweep into ``out/<name>/`` (afresh, or resuming with ``fresh=False``); its summary."""
    from ..analysis.sweep import execute, parse_spec
    from .sweep_report import report, summarise

    spec_path = out / f"{name}.toml"
    spec_path.parent.mkdir(parents=True, exist_ok=True)
    write_text(spec_path, text)
    folder = out / name
    if fresh and (folder / "manifest.json").is_file():
        shutil.rmtree(folder)  # results of an earlier build: rerun, do not resume
    spec = parse_spec(spec_path)
    log(f"robustness {name}: {spec.n_runs} runs ...")
    s = execute(spec, folder, workers=workers)
    log(s.line(spec))
    report(folder, figures_for=("relative_error", "disturbance.scale", "disturbance.phase"))
    return {"name": name, "spec": spec, "spec_path": spec_path, "folder": folder, "summary": summarise(folder),
            "wall_s": s.wall_s}


def _level_table(st: dict) -> list[str]:
    from .sweep_report import fmt_share

    entry = next(e for e in st["summary"]["by_key"] if e["column"] == "relative_error")
    lines = ["| relative error | controller | runs | C1 holds | C2 holds | C3 holds | C1-C3 all hold |",
             "|---|---|---|---|---|---|---|"]
    for r in entry["rows"]:
        lines.append(f"| {100 * float(r['bin']):.0f} % | {r['controller']} | {r['n']} | {fmt_share(r['C1'])} "
                     f"| {fmt_share(r['C2'])} | {fmt_share(r['C3'])} | {fmt_share(r['all'])} |")
    lines += [f"| every level | {c} | no policy (not run) | - | - | - | - |" for c in _missing(st)]
    return lines


def _headline(st: dict) -> str:
    entry = next(e for e in st["summary"]["by_key"] if e["column"] == "relative_error")
    rows = {(float(r["bin"]), r["controller"]): r for r in entry["rows"]}
    parts = []
    for c in st["spec"].controllers:
        a, b = rows[(LEVELS[0], c)]["all"], rows[(LEVELS[-1], c)]["all"]
        parts.append(f"{c} {a['k']}/{a['n']} at {100 * LEVELS[0]:.0f} % and {b['k']}/{b['n']} at "
                     f"{100 * LEVELS[-1]:.0f} %")
    parts += [f"{c}: no policy for this scenario, not run" for c in _missing(st)]
    return "C1-C3 (those that apply) all hold in: " + "; ".join(parts) + "."


def success(cols: dict):
    """Per row: the run completed and every claim C1-C3 that applies holds (a stopped run, with C2
    failing, is a failure whatever its scores)."""
    import numpy as np

    ok = np.logical_and.reduce([(cols[c] == "holds") | (cols[c] == "n/a") for c in ("C1", "C2", "C3")])
    return ok & (cols["status"] == "completed")


def paired_rows(cols: dict, a: str, b: str, level: float | None = None) -> tuple[list, list, list, list]:
    """``(success_a, success_b, iae_a, iae_b)`` over the draws (point, sample) both controllers ran,
    optionally at one ``relative_error`` level; the IAE (pitch + yaw) is None for a run that did not
    complete (a shorter run's IAE is not comparable)."""
    ok = success(cols)
    by = {}
    for i in range(cols["run"].size):
        if level is not None and float(cols["relative_error"][i]) != level:
            continue
        iae = float(cols["iae_pitch"][i] + cols["iae_yaw"][i]) if cols["status"][i] == "completed" else None
        by[(int(cols["point"][i]), int(cols["sample"][i]), cols["controller"][i])] = (bool(ok[i]), iae)
    draws = sorted({(p, s) for p, s, c in by if (p, s, a) in by and (p, s, b) in by})
    sa = [by[(p, s, a)][0] for p, s in draws]
    sb = [by[(p, s, b)][0] for p, s in draws]
    ia = [by[(p, s, a)][1] for p, s in draws]
    ib = [by[(p, s, b)][1] for p, s in draws]
    return sa, sb, ia, ib


def _paired(st: dict) -> list[str]:
    """Paired tests on the same draws (exact McNemar on success, Wilcoxon signed-rank on IAE), per
    level and over all levels, of the proposed controller against each baseline."""
    from ..analysis.paired import describe_mcnemar, describe_wilcoxon, mcnemar_exact, wilcoxon_signed_rank

    cols = st["summary"]["cols"]
    lines = ["The controllers ran on the same draws, so they are compared draw by draw: an exact McNemar test "
             "on success (the run completed and C1-C3 that apply hold; only the draws where exactly one of the two "
             "succeeds carry information) and a Wilcoxon signed-rank test on the IAE (pitch + yaw) of the draws "
             "where both completed. Over all levels the pairs share their base draws (scaled by r), so they are "
             "not independent: the per-level tests are the ones to read.", "",
             "| relative error | against | success (exact McNemar) | IAE (Wilcoxon signed-rank) |",
             "|---|---|---|---|"]
    for level in (*LEVELS, None):
        for other in st["spec"].controllers[1:]:
            sa, sb, ia, ib = paired_rows(cols, "proposed", other, level)
            if not sa:
                continue
            mc, wx = mcnemar_exact(sa, sb), wilcoxon_signed_rank(ia, ib)
            label = "all levels" if level is None else f"{100 * level:.0f} %"
            lines.append(f"| {label} | {other} | {describe_mcnemar(mc, 'proposed', other)} | "
                         f"{describe_wilcoxon(wx, 'proposed', other)} |")
    return lines


#: Failing draws whose feasibility is checked per study (one optimal-control problem each).
FEASIBILITY_MAX = 2


def failure_feasibility(st: dict, limit: int = FEASIBILITY_MAX, log: Callable[[str], None] = print) -> dict:
    """For the draws on which some controller failed (not :func:`success`), whether the draw was
    feasible: ``heli2dof feasibility``'s check (certificate and optimal control) on the draw's
    scenario, controller-free. At most ``limit`` draws (the first by run index); the rest are
    counted, not checked."""
    import time

    from ..analysis.feasibility import check
    from ..scenario import load, override
    from .sweep_report import run_overrides

    spec, cols = st["summary"]["spec"], st["summary"]["cols"]
    ok = success(cols)
    failing: dict = {}
    for i in range(cols["run"].size):
        if not ok[i]:
            failing.setdefault((int(cols["point"][i]), int(cols["sample"][i])), []).append((i, cols["controller"][i]))
    rows, t0 = [], time.perf_counter()
    for (point, sample), hits in sorted(failing.items())[:limit]:
        i = hits[0][0]
        over = run_overrides(spec, cols, i)
        sc = override(load(spec["scenario"]), {**spec["set"], **over})
        rep = check(sc)
        rows.append({"point": point, "sample": sample, "relative_error": float(cols["relative_error"][i]),
                     "failed": sorted({c for _, c in hits}), "feasible": rep.feasible, "basis": rep.basis,
                     "best_achievable_signed_violation": None if rep.optimal is None else rep.optimal["violation"]})
        log(f"robustness {st['name']}: feasibility of draw ({point}, {sample}): {rep.feasible}")
    return {"n_failing": len(failing), "checked": rows, "seconds": time.perf_counter() - t0}


def _feasibility_lines(f: dict) -> list[str]:
    if not f["n_failing"]:
        return ["No draw made any controller fail: no feasibility check was needed.", ""]
    rows = f["checked"]
    lines = [f"Is a failure the controller's? For {len(rows)} of the {f['n_failing']} draws on which some controller "
             f"failed (the first {len(rows)} by run index; {f['seconds']:.0f} s of optimal control), "
             "`heli2dof feasibility` on the draw's scenario (controller-free: can any admissible input keep the "
             "omega-weighted tube -Q_g < omega z1 < Q_f?). A failure on an infeasible draw is not the "
             "controller's.", "",
             "| relative error | draw (point, sample) | failed | feasible | basis | best achievable signed violation (rad) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        v = r["best_achievable_signed_violation"]
        lines.append(f"| {100 * r['relative_error']:.0f} % | ({r['point']}, {r['sample']}) | {', '.join(r['failed'])} "
                     f"| {r['feasible']} | {r['basis'] or '-'} | {'-' if v is None else f'{v:.3g}'} |")
    return lines + [""]


def _number(v) -> bool:
    return v is not None and math.isfinite(float(v))


def _safety(st: dict) -> list[str]:
    """The safety metrics (reports/safety.py) per level and controller, over the runs that ran."""
    import numpy as np

    from .safety import DEFINITIONS, NO_POLICY, safety_table

    cols = st["summary"]["cols"]
    groups = {}
    for lv in LEVELS:
        for c in st["spec"].controllers:
            idx = np.flatnonzero((np.asarray(cols["relative_error"], dtype=float) == lv) & (cols["controller"] == c))
            groups[f"{100 * lv:.0f} % / {c}"] = [
                {"worst_violation": [float(cols["worst_violation"][i])], "violation_steps": int(cols["violation_steps"][i]),
                 "rmse": [float(cols["rmse_pitch"][i]), float(cols["rmse_yaw"][i])], "status": str(cols["status"][i])}
                for i in idx if _number(cols["rmse_pitch"][i])]
        for c in _missing(st):
            groups[f"{100 * lv:.0f} % / {c}"] = NO_POLICY
    return (["Safety metrics per level (runs that could not start are left out). " + DEFINITIONS, ""]
            + safety_table(groups, label="relative error / controller"))


def write_robustness(docs: Path, out: Path, log: Callable[[str], None] = print, overrides=(),
                     studies=STUDIES, workers: int | None = None, fresh: bool = True,
                     feasibility_max: int = FEASIBILITY_MAX) -> Path:
    """Run the studies into ``out/robustness/`` and write ``docs/ROBUSTNESS.md`` (figures in docs/figures/)."""
    from ..scenario import parse_override
    from ..analysis.study import RULES

    extra = dict(parse_override(o) for o in overrides)
    base_dir = Path(out) / "robustness"
    fig_dir = Path(docs) / "figures"
    results = []
    for name, samples in studies:
        results.append(run_study(name, spec_text(name, samples, extra), base_dir, log, workers, fresh))
    name, samples = studies[0]  # the first study again, on the rig's sampled loop
    rig = rig_overrides()
    results.append(run_study(f"{name}_rig", spec_text(name, samples, {**extra, **rig}), base_dir, log, workers, fresh))
    lines = ["# Robustness: the claims under random plant errors, disturbances and initial states", "",
             "Generated by `heli2dof reproduce` (heli2dof/reports/robustness.py); every number below comes from a sweep",
             "whose spec and results are in `results/robustness/`, rerun with",
             "`heli2dof sweep results/robustness/<study>.toml --out DIR` and reported with `heli2dof sweep-report DIR`.",
             "", "## Design", "",
             "- **Controllers**: the proposed controller as configured in the fair variants, and PID and LQR as "
             "`heli2dof compare` configures them (`heli2dof.analysis.named_controllers`) on the same scenarios; and "
             f"the safe RL baseline `{LEARNED}` (its shipped policy, trained per scenario; docs/BEYOND.md) in every "
             "study whose scenario has a policy, under the same draws and rules; where none was trained, its rows "
             "say `no policy`.",
             f"- **Relative parameter error** r in {', '.join(f'{100 * v:.0f} %' for v in LEVELS)}: every plant "
             f"parameter but g ({', '.join(_params())}) is drawn independently, uniformly in [-r, r], and the true "
             "plant is the nominal one times (1 + draw). This replaces the scenario's fixed perturbation (at r = 0 "
             "the plant is the nominal model).",
             f"- **Disturbance**: its amplitude `disturbance.scale` uniform in [{DISTURBANCE[0]:g}, {DISTURBANCE[1]:g}]"
             + "; its phase `disturbance.phase` (added to the argument of each of its sinusoids) uniform in "
             "[0, 2 pi).",
             f"- **Initial state**: both angles uniform within +-{INITIAL_SPREAD:g} rad of the scenario's `initial.x1`, "
             "narrowed on a side where the barrier, active at t = 0 (T_x = 0, case 3), would refuse the start "
             "(`robustness.initial_box`; the boxes are in the specs).",
             "- **Sampling**: the same draws (scaled by r) are used at every level and for every controller, so the "
             "levels and the controllers are compared on the same perturbations. Seed "
             f"{SEED}; a run's draws depend only on the seed and its sample index.",
             "- **Shares** are of runs in which the claim holds by the rules of docs/REPRODUCTION.md (repeated at "
             "the end), among the runs to which it applies: `n/a` (C1 of case 3, which has no constrained period) "
             "is left out, and \"C1-C3 all hold\" means all of those that apply. `undecided` counts as not "
             "holding, and a run that stopped early (any status but `completed`) fails C2: a stopped run is a "
             "failure in every share. Brackets: 95 % Wilson score intervals (of one controller; two controllers "
             "are compared by the paired tests, not by their intervals).", ""]
    for st in results:
        s = st["summary"]
        name = st["name"]
        figs = {"claims": _save_fig(st["folder"] / "figures" / "claims_vs_relative_error.png",
                                    fig_dir / f"robustness_{name}_claims.png"),
                "cdf": _save_fig(st["folder"] / "figures" / "error_cdf.png", fig_dir / f"robustness_{name}_cdf.png")}
        n = st["spec"]
        if name.endswith("_rig"):
            lines += [f"## {name}: the same study on the rig's sampled loop", "",
                      f"The first study again, with the realism of `heli2dof.analysis.realism` up to its step "
                      f"`{RIG_STEP}` (docs/REALISM.md): " + ", ".join(f"`{k} = {v}`" for k, v in rig.items())
                      + ". Each sample has its own noise realisation (`seed`, drawn from the sweep's seed and the "
                      "sample index), the same for every level and controller.", ""]
        else:
            lines += [f"## {name}", ""]
        lines += [
                  f"{n.n_points} levels x {n.samples} samples x {len(n.controllers)} controllers = {n.n_runs} runs "
                  f"of {n.base_scenario['duration']:g} s. "
                  + _headline(st), ""]
        lines += _level_table(st) + [""]
        lines += _paired(st) + [""]
        lines += _feasibility_lines(failure_feasibility(st, limit=feasibility_max, log=log))
        lines += _safety(st) + [""]
        lines += [f"![claims against the relative parameter error](figures/{figs['claims'].name})", "",
                  f"![error distributions](figures/{figs['cdf'].name})", "",
                  "Worst run per controller (C1 not holding first, then the worst violation, then the final error). "
                  "The worst violation is the true error's over [T_x, T_y) at every plant step; a run that stopped "
                  "(a barrier controller stops where its barrier becomes singular) is measured up to its stop:", ""]
        for c, w in s["worst"].items():
            cl = ", ".join(f"{k} {v}" for k, v in w["claims"].items())
            wv = w["worst_violation"]
            wv_text = "no step in [T_x, T_y)" if math.isnan(wv) else f"worst violation {wv:.3g} rad"
            lines += [f"- **{c}**: {w['status']}; {cl}; {wv_text}, "
                      f"max |e1| over the last 5 s {w['final_max_abs_error']:.3g} rad:", "", "  ```sh",
                      f"  {w['command']}", "  ```", ""]
    if rig is None:
        lines += ["## Rig realism (sampled mode)", "",
                  "The scenarios of this version have no `loop.mode` key (the sampled loop with sensor and actuator "
                  "models is not available), so this section has no study.", ""]
    lines += ["## Claim rules", ""] + [f"- **{k}**: {RULES[k]}" for k in ("C1", "C2", "C3")] + [""]
    path = Path(docs) / "ROBUSTNESS.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, "\n".join(lines))
    log(f"robustness: wrote {path}")
    return path
