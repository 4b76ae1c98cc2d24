"""docs/BEYOND.md: what physics allows (the optimal-control bound), the paper's controller, the
preview controller (MPC), PID and LQR side by side, and the MPC under rig realism."""

from __future__ import annotations

import json
from pathlib import Path

from ..analysis import realism
from ..analysis.metrics import compute, constraint_cell
from ..analysis.named_controllers import configure
from ..scenario import load, override
from ..sim.results import atomic_text, fmt

#: The scenarios of the table (the paper's cases, their fair variants).
SCENARIOS = ("case1", "case1_fair", "case2", "case2_fair", "case3", "case3_fair")
CONTROLLERS = ("proposed", "mpc", "pid", "lqr")
#: The MPC's realism ladder: the steps of the realism study up to the lag, on this case.
REALISM_CASE = "case1_fair"
REALISM_STEPS = ("zoh_1khz", "encoders", "velocity", "noise", "lag")
REALISM_SEEDS = (0, 1)
#: What was tried on case 1 as printed, where the MPC stays furthest from the bound: (label, overrides).
CASE1_VARIANTS = (
    ("as shipped (gain_margin 0.2)", {}),
    ("no gain margin", {"mpc.gain_margin": 0.0}),
    ("gain_margin 0.3", {"mpc.gain_margin": 0.3}),
    ("horizon 2 s in steps of 0.05 s", {"mpc.horizon": 2.0, "mpc.step": 0.05}),
)


def _bound(out: Path, name: str) -> float | None:
    """The optimal-control bound written by ``heli2dof reproduce`` (feasibility.json), if any."""
    p = out / name / "feasibility" / "feasibility.json"
    if not p.is_file():
        return None
    j = json.loads(p.read_text())
    return j.get("best_achievable_violation")


def _row(sc) -> dict:
    from ..sim.simulate import InfeasibleInitialCondition, simulate

    try:
        r = simulate(sc)
    except InfeasibleInitialCondition as exc:
        return {"status": "infeasible_initial_condition", "message": str(exc)}
    m = compute(r)
    return {"status": r.status, "event_time": r.event_time, "constraint_met": m["constraint_met"],
            "worst_violation": m["worst_violation"], "worst_tube_violation": m["worst_tube_violation"],
            "iae": m["iae"], "final_max_abs_error": m["final_max_abs_error"],
            "saturation_fraction": m["saturation_fraction"], "controller_time_mean": m["controller_time_mean"],
            "controller_time_max": m["controller_time_max"], "controller_fallbacks": m["controller_fallbacks"]}


def _cells(r: dict) -> list[str]:
    if "iae" not in r:
        return [r["status"]] + ["-"] * 8
    stopped = r["status"] != "completed"
    st = r["status"] + (f" (t = {r['event_time']:.3g} s)" if r["event_time"] is not None else "")
    ct = ("-" if r["controller_time_mean"] is None else
          f"{1e3 * r['controller_time_mean']:.1f} / {1e3 * r['controller_time_max']:.1f} ms")
    wv = r["worst_violation"]
    # a stopped run's scores cover a shorter run than the others': marked, never read as alike
    score = (lambda v: f"({fmt(v, 3)}, stopped)") if stopped else (lambda v: fmt(v, 3))
    return [st, constraint_cell(r["constraint_met"]), "-" if wv is None else fmt(max(wv), 3),
            fmt(max(r["worst_tube_violation"]), 3), score(r["iae"]), score(r["final_max_abs_error"]),
            fmt(max(r["saturation_fraction"]), 2), ct, fmt(r["controller_fallbacks"])]


HEAD = ["controller", "status", "constraint met in [T_x, T_y)", "worst violation in [T_x, T_y) (rad)",
        "worst tube violation (rad)", "IAE (pitch / yaw)", "final max abs e (pitch / yaw)", "saturated share",
        "solve time mean / max", "fallbacks"]


def run(out: Path, log=print, scenarios=SCENARIOS, base_overrides: dict | None = None,
        realism_steps=REALISM_STEPS, case1_variants=CASE1_VARIANTS) -> dict:
    """Every (scenario, controller) of the table, the MPC variants on case 1, and the MPC's realism ladder."""
    res: dict = {"table": {}, "bounds": {}, "realism": [], "variants": [], "load_average": {"start": _load()}}
    for name in scenarios:
        base = load(name)
        if base_overrides:
            base = override(base, base_overrides)
        res["bounds"][name] = _bound(out, name)
        res["table"][name] = {c: _row(configure(base, c)) for c in CONTROLLERS}
        log(f"beyond: {name} done")
    for label, keys in case1_variants:
        if not keys and "case1" in res["table"]:  # the shipped MPC: the table's run
            res["variants"].append({"label": label, "keys": keys, **res["table"]["case1"]["mpc"]})
            continue
        sc = configure(load("case1"), "mpc")
        sc = override(sc, {**(base_overrides or {}), **keys})
        res["variants"].append({"label": label, "keys": keys, **_row(sc)})
    base = configure(load(REALISM_CASE), "mpc")
    if base_overrides:
        base = override(base, base_overrides)
    for step in realism_steps:
        keys = realism.ladder_overrides(step)
        seeds = REALISM_SEEDS if "sensor.noise_std" in keys else (0,)
        for seed in seeds:
            res["realism"].append({"step": step, "seed": seed, **_row(override(base, {**keys, "seed": seed}))})
    log("beyond: MPC realism ladder done")
    res["load_average"]["end"] = _load()
    return res


def _load() -> float | None:
    """The 1-minute load average (the solve times depend on what else runs), None where unknown."""
    import os

    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def _goals(res: dict) -> list[str]:
    t, b = res["table"], res["bounds"]
    lines = []
    if "case1" in t and b.get("case1") is not None and "iae" in t["case1"]["mpc"]:
        wv, bound = max(t["case1"]["mpc"]["worst_tube_violation"]), b["case1"]  # the OCP's measure: the whole tube
        lines.append(f"- Case 1 as printed: the MPC's worst violation is {fmt(wv, 3)} rad against the optimal-control "
                     f"bound {fmt(bound, 3)} rad, {wv / bound:.2f} times the bound: the goal (within 50 %, at most "
                     f"{fmt(1.5 * bound, 3)} rad) is **{'met' if wv <= 1.5 * bound else 'not met'}**.")
    for name in ("case1_fair", "case3_fair"):
        if name in t and "iae" in t[name]["mpc"] and "iae" in t[name]["proposed"]:
            m, p = t[name]["mpc"], t[name]["proposed"]
            zero = max(m["worst_tube_violation"]) == 0 and m["status"] == "completed"
            lower = all(a < c for a, c in zip(m["iae"], p["iae"])) and p["status"] == "completed"
            lines.append(f"- {name}: the MPC's worst tube violation is {fmt(max(m['worst_tube_violation']), 3)} rad "
                         f"({'zero' if zero else 'not zero'}) and its IAE {fmt(m['iae'], 3)} against the proposed "
                         f"controller's {fmt(p['iae'], 3)} ({'lower on both axes' if lower else 'not lower on both'}): "
                         f"the goal is **{'met' if zero and lower else 'not met'}**.")
    times = [r["mpc"]["controller_time_mean"] for r in t.values() if r["mpc"].get("controller_time_mean")]
    maxes = [r["mpc"]["controller_time_max"] for r in t.values() if r["mpc"].get("controller_time_max")]
    if times:
        from ..scenario.config import MPC

        period = 1.0 / MPC().rate
        lines.append(f"- Real time: mean solve time {1e3 * min(times):.1f}-{1e3 * max(times):.1f} ms per scenario "
                     f"against the {1e3 * period:.0f} ms period at {MPC().rate:g} Hz: "
                     f"**{'met' if max(times) < period else 'not met'}** on average; the longest single solve took "
                     f"{1e3 * max(maxes):.1f} ms, so a hard real-time deadline would "
                     f"{'hold' if max(maxes) < period else 'be missed by some solves'} ({_load_text(res)}).")
    return lines


def _load_text(res: dict) -> str:
    la = res.get("load_average") or {}
    a, b = la.get("start"), la.get("end")
    if a is None or b is None:
        return f"measured on a machine of {_cpus()} cores whose load was not recorded"
    return (f"measured on this {_cpus()}-core machine with a 1-minute load average of {a:g} when these runs "
            f"started and {b:g} when they ended: a load near or above the core count means other jobs shared it "
            "and lengthened the times")


def _cpus() -> int:
    import os

    return os.cpu_count() or 1


def write_beyond(docs: Path, out: Path, log=print, **study) -> dict:
    """Run the comparison and write docs/BEYOND.md and ``out/beyond.json``."""
    from ..scenario.config import MPC

    res = run(out, log=log, **study)
    docs.mkdir(parents=True, exist_ok=True)
    m = MPC()
    L = ["# Beyond the paper: what physics allows, and a controller that gets closer", "",
         "*Generated by `heli2dof reproduce` (`make reproduce`); do not edit by hand.*", "",
         "The **optimal-control bound** is the smallest worst violation that *any* input inside the saturation box "
         "can achieve with full knowledge of the plant and the disturbance (`heli2dof feasibility`, "
         "docs/REPRODUCTION.md), as IPOPT finds it: the violation of one admissible input, so an *achievable* "
         "violation and an upper bound on the best achievable (a local optimiser may miss a better input; only a "
         "certificate gives a lower bound). What lies between it and a controller is therefore at most the price "
         "of feedback without that knowledge, for the scenario's true plant. The **MPC** (`controller.law = \"mpc\"`, "
         "`heli2dof/controllers/mpc.py`) is a preview controller built on the same nominal model as every other "
         f"controller: CasADi/IPOPT multiple shooting, a {m.horizon:g} s horizon in steps of {m.step:g} s at "
         f"{m.rate:g} Hz with zero-order hold, the constraint -Q_g < omega z1 < Q_f soft (an L1 slack per node and "
         "an L-infinity slack over the horizon), the saturation hard, warm-started from the shifted previous "
         "solution, and the paper's disturbance observer (25)-(26) on the applied input as its disturbance model "
         "(offset-free MPC: the estimate is held over the horizon). It runs in the sampled loop (1 kHz plant "
         "loop, ideal sensor unless stated). PID and LQR are the matched-bandwidth baselines of "
         "docs/COMPARISON.md. Each table is followed by the `heli2dof run` arguments that reproduce its rows (PID "
         "and LQR with their matched gains, which `controller.law` alone does not give; or all at once: "
         "`heli2dof compare SCENARIO --controllers proposed,mpc,pid,lqr`).", "",
         "Columns: `constraint met` says whether the true error kept -Q_g < e1 < Q_f at every plant step of "
         "[T_x, T_y) (undecided: the run stopped before or inside that period without a violation; n/a: no "
         "constrained period); `worst violation in [T_x, T_y)` is by how much it left it there; `worst tube "
         "violation` is over the whole run by how much omega z1 left (-Q_g, Q_f), the measure of the "
         "optimal-control bound (it includes the rise before T_x and the decay after T_y). The IAE and the final "
         "error of a run that stopped cover only the part before the stop and are shown in parentheses: they are "
         "not comparable with a completed run's.", "",
         "## The table", ""]
    for name, rows in res["table"].items():
        bound = res["bounds"].get(name)
        L += [f"### {name}", "",
              f"Optimal-control bound (best achievable worst violation): "
              f"{'-' if bound is None else fmt(bound, 3) + ' rad'}"
              + (" (no constraint is active in this case)" if bound is None and name == "case3" else ""), "",
              "| " + " | ".join(HEAD) + " |", "|" + "---|" * len(HEAD)]
        for c, r in rows.items():
            L.append(f"| {c} | " + " | ".join(_cells(r)) + " |")
        L.append("")
        L += [f"- {c}: `heli2dof run {realism.rerun_arguments(name, c, {}, 0, study.get('base_overrides'))}`"
              for c in rows]
        L.append("")
    L += ["## The goals", ""] + _goals(res) + [""]
    if res["variants"]:
        from ..analysis.realism import set_arguments

        bound = res["bounds"].get("case1")
        L += ["## What was tried on case 1", "",
              "The first MPC (no `gain_margin`) left case 1 with a worst violation of 0.34 rad, almost seven times the "
              "bound. The observer's additive estimate removes offsets but not the error in the input gain (the true "
              "rotors deliver 18 % less acceleration per volt under the default uncertainty), and under saturation the "
              "plan then counts on authority the plant does not have. `gain_margin` (robust tightening: the plan "
              "assumes that fraction less torque) was added after that result; its default 0.2 is the size of the "
              "stated uncertainty rounded up, not a value fitted to this table. The variants below were each run "
              "once, all shown:", "",
              "| variant | `--set` | " + " | ".join(HEAD[1:]) + " | / bound |", "|" + "---|" * (len(HEAD) + 2)]
        for v in res["variants"]:
            ratio = ("-" if bound is None or "worst_tube_violation" not in v
                     else f"{max(v['worst_tube_violation']) / bound:.2f}")
            L.append(f"| {v['label']} | `{set_arguments(v['keys']) or '(none)'}` | " + " | ".join(_cells(v))
                     + f" | {ratio} |")
        L.append("")
    L += ["## The MPC under rig realism", "",
          f"On {REALISM_CASE}, the steps of docs/REALISM.md (cumulative; the `noise` step and after with seeds "
          f"{', '.join(map(str, REALISM_SEEDS))}):", "",
          "| step | seed | " + " | ".join(HEAD[1:]) + " |", "|" + "---|" * (len(HEAD) + 1)]
    for r in res["realism"]:
        L.append(f"| `{r['step']}` | {r['seed']} | " + " | ".join(_cells(r)) + " |")
    L.append("")
    atomic_text(docs / "BEYOND.md", "\n".join(L) + "\n")
    out.mkdir(parents=True, exist_ok=True)
    atomic_text(out / "beyond.json", json.dumps(res, indent=1, allow_nan=False) + "\n")
    log(f"beyond: wrote {docs}/BEYOND.md")
    return res
