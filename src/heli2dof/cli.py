"""Command line: ``heli2dof list | run | rig | twin | show | feasibility | compare | tune | reproduce``
(also ``python -m heli2dof``).

Exit status: 0 for every completed simulation whatever its status (the status is the
result, in metrics.json: a run that ends ``controller_error`` exits 0 too), unless ``run --strict``
asks for exit 3 for any status but a completed run; 2 for bad input (including an output folder that cannot be used
or is locked by another run, and a run above the resource limits), with the message on
stderr; 130 after Ctrl-C (143 after SIGTERM), with one line saying what was kept; 1 for a system error
(disk full, out of memory).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from pathlib import Path

# Only light modules here: numpy and numba are imported inside the commands, where a Ctrl-C
# during the import ends with the one-line message of main(), not a traceback.
from .errors import InputError


def _print(msg: str = "") -> None:
    print(msg, flush=True)


def cmd_list(args) -> int:
    """``heli2dof list``: print the name and description of every shipped scenario; returns 0."""
    from .scenario.files import shipped

    items = shipped()
    width = max(len(n) for n in items)
    for name, desc in items.items():
        _print(f"{name:<{width}}  {desc}")
    return 0


def _folder(args, sc, sub: str = "", controller: str | None = None) -> tuple[Path, str]:
    """The output folder of a command and how it was given (for messages); a run with a Python
    ``controller`` defaults to its own folder, named after the controller too."""
    from .scenario.files import default_folder

    if args.out is not None:
        if args.out.strip() == "":
            from .errors import OutputError

            raise OutputError("--out '': expected a folder path")
        return Path(args.out), "--out"
    name = default_folder(args.scenario, sc)
    if controller is not None:
        from .controllers.user import folder_label

        name += "+" + folder_label(controller)
    out = Path("results") / name
    return (out / sub if sub else out), "output folder"


def cmd_run(args) -> int:
    """``heli2dof run``: simulate one scenario (with ``--set`` overrides) and write its result files.

    A ``--controller`` without ``:`` is a named controller (:func:`_run_named`); a ``PATH.py:NAME`` or
    ``package.module:NAME`` is a Python controller, run in the sampled loop (``loop.mode`` switched
    to ``sampled`` before the other overrides). Returns 3 under ``--strict`` for a run that did not
    complete, else 0."""
    from .scenario import files as scenario
    from .sim.results import rerun_command
    from .sim.simulate import COMPLETED

    sets = list(args.set or [])
    controller = record = None
    if args.controller and ":" not in args.controller:  # a named controller, configured as compare runs it
        return _run_named(args, sets)
    if args.controller:
        from .controllers.user import describe, load_controller

        factory, label = load_controller(args.controller)
        controller = (factory, label)
        switched = scenario.load(args.scenario).loop.mode == "continuous"
        # the switch comes first, so that --set sensor.* (valid in the sampled loop only) is checked after it
        sets = ['loop.mode="sampled"', *sets]
        record = describe(args.controller)
    sc = scenario.load(args.scenario, sets)
    if controller is not None and switched:
        _print(f"{sc.name}: {controller[1]} is a Python controller: running the sampled loop at {sc.loop.rate:g} Hz "
               "(the scenario's loop.mode is continuous)")
    out, what = _folder(args, sc, controller=args.controller)
    options = [] if record is None else ["--controller", record["controller_resolved"]]
    record = {**(record or {}), "command": rerun_command("run", str(out / "scenario.toml"), out, options)}
    from .sim.results import run_scenario

    res, _ = run_scenario(sc, out, what=what, controller=controller, record=record)
    if args.strict and res.status != COMPLETED:
        print(f"heli2dof: --strict: {sc.name} ended with status {res.status}, not {COMPLETED}", file=sys.stderr)
        return 3
    return 0


def _run_named(args, sets: list) -> int:
    """``run --controller NAME``: the scenario configured with the named controller NAME (``rl``,
    ``pid``, ...; :data:`heli2dof.analysis.named_controllers.CONTROLLERS`), as ``compare`` runs it;
    its folder is ``results/<scenario>+<NAME>/`` and its scenario.toml reruns it as is."""
    from .analysis.named_controllers import CONTROLLERS, configure
    from .errors import ScenarioError
    from .scenario import files as scenario
    from .sim.results import rerun_command, run_scenario
    from .sim.simulate import COMPLETED

    name = args.controller
    if name not in CONTROLLERS:
        raise ScenarioError(f"--controller {name!r}: expected PATH.py:NAME, package.module:NAME or a named "
                            f"controller: {', '.join(CONTROLLERS)}")
    sc = configure(scenario.load(args.scenario, sets), name)  # rl: no policy or a damaged file exits 2 here
    if args.out is None:
        out, what = Path("results") / (scenario.default_folder(args.scenario, sc) + "+" + name), "output folder"
    else:
        out, what = _folder(args, sc)
    record = {"controller": name, "command": rerun_command("run", str(out / "scenario.toml"), out, [])}
    res, _ = run_scenario(sc, out, what=what, record=record)
    if args.strict and res.status != COMPLETED:
        print(f"heli2dof: --strict: {sc.name} ended with status {res.status}, not {COMPLETED}", file=sys.stderr)
        return 3
    return 0


def cmd_rig(args) -> int:
    """``heli2dof rig``: run the scenario's controller (or a Python ``--controller``) in real time
    against the ``--io`` interface (twin, quanser or virtual), write the run files with the timing
    (default folder ``results/<name>/rig/``) and print the summary, deadline misses and p99 jitter.

    An interrupted run is written, then its interrupt raised again; returns 0 otherwise."""
    from . import storage
    from .sim.limits import check_resources
    from .rig import io as rig_io
    from .rig import runtime
    from .scenario import files as scenario
    from .sim import results

    sc = scenario.load(args.scenario, args.set or [])
    controller = (None, None)
    if args.controller:
        from .controllers.user import load_controller

        controller = load_controller(args.controller)
    interface = rig_io.make(args.io, sc)  # bad input (no Quanser SDK) before any work
    check_resources(sc)
    out, what = _folder(args, sc, "rig")
    with storage.OutputFolder(out, results.RUN_FILES, what=what):
        rr = runtime.run(sc, interface, controller=controller[0], label=controller[1])
        m = results.write_run(rr.result, out, extra=rr.timing)
    t = rr.timing
    pct = "n/a" if t["deadline_miss_fraction"] is None else f"{100 * t['deadline_miss_fraction']:.3g} %"
    jit = "n/a" if t["jitter_p99_s"] is None else f"{1e6 * t['jitter_p99_s']:.0f} us"
    _print(f"{sc.name} on {args.io} at {sc.loop.rate:g} Hz: {m['summary']}; status {rr.result.status}; "
           f"deadline misses {pct}, jitter p99 {jit}; wrote {out}")
    if rr.interrupt is not None:
        raise rr.interrupt
    return 0


def cmd_twin(args) -> int:
    """``heli2dof twin``: serve the scenario's digital twin on UDP ``--port`` of 127.0.0.1 (0: any
    free port) until it stops; returns the exit status of :func:`heli2dof.rig.twin.main`.

    A port outside 0-65535 is an :class:`~heli2dof.errors.InputError`."""
    from .rig import twin
    from .scenario import files as scenario

    sc = scenario.load(args.scenario, args.set or [])
    if not 0 <= args.port <= 65535:
        from .errors import InputError

        raise InputError(f"--port {args.port}: expected a UDP port 0-65535 (0: any free port)")
    return twin.main(sc, args.port, args.wait)


def cmd_show(args) -> int:
    """``heli2dof show``: write the scenario (after ``--set``) to stdout as TOML with every key's
    value, type and meaning (:func:`heli2dof.keydoc.show`); returns 0."""
    from .scenario import files as scenario
    from .keydoc import show

    sc = scenario.load(args.scenario, args.set or [])
    source = args.scenario if not scenario.is_shipped_name(args.scenario) else f"the shipped {args.scenario}.toml"
    sys.stdout.write(show(sc, source + (" with --set " + " --set ".join(args.set) if args.set else "")))
    return 0


def cmd_reproduce(args) -> int:
    """``heli2dof reproduce``: run the paper's experiments and the reproduction study into ``--out``
    (:func:`heli2dof.reports.reproduce.reproduce`), and the documents into ``--docs`` unless
    ``--no-docs``; returns 0."""
    from .reports.reproduce import reproduce

    reproduce(Path(args.out), overrides=args.set or [], log=_print,
              docs=None if args.no_docs else Path(args.docs))
    return 0


def _print_feasibility(name: str, j: dict) -> None:
    """The verdicts of one feasibility.json block (one plant), each period with its basis, then the details."""
    per = j["periods"]
    _print(f"{name}, for {j['plant']}:")
    undecided = ("undecided (no certificate, and " + ("the optimal-control bound was skipped)" if j["optimal_skipped"]
                                                      else "the optimal-control solve did not converge)"))
    p, f = per["prescribed"], per["full_tube"]
    if p["window"] is None:
        _print(f"  prescribed period: none ({p['basis']})")
    else:
        _print(f"  prescribed period [{p['window'][0]:g}, {p['window'][1]:g}] s: feasible = "
               + (undecided if p["feasible"] is None else f"{p['feasible']} ({p['basis']})"))
    _print("  full tube" + ("" if f["window"] is None else f" [{f['window'][0]:g}, {f['window'][1]:.4g}] s")
           + " (with the rise before T_x and the decay after T_y): feasible = "
           + (undecided if f["feasible"] is None else f"{f['feasible']} ({f['basis']})"))
    _print(f"  feed-forward input leaves the saturation box on {len(j['feedforward_exceeds'])} interval(s)"
           + (": " + ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in j["feedforward_exceeds"]) if j["feedforward_exceeds"] else ""))
    cert = j["certificate"]
    _print("  reachability certificate: " + ("none found" if cert is None else
                                             f"every admissible input violates the {cert['axis']} constraint at t = "
                                             f"{cert['earliest_violation_time']:.4f} s"))
    if j["best_achievable_signed_violation"] is not None:
        oc = j["optimal_control"]
        sv, fine = j["best_achievable_signed_violation"], j["best_achievable_signed_violation_fine_grid"]
        _print(f"  achievable worst violation over the full tube (optimal control; an upper bound on the best "
               f"achievable): {j['best_achievable_violation']:.4g} rad (signed, > 0 outside the constraint: "
               f"{sv:+.4g} on the grid, " + ("-" if fine is None else f"{fine:+.4g}") + " replayed 20x finer; "
               f"worst at t = {oc['worst_time']:.2f} s, {oc['worst_axis']}; IPOPT {oc['solver_status']})")
    op = j.get("optimal_control_prescribed_period")
    if op is not None:
        _print(f"  achievable worst violation over [{op['period'][0]:g}, {op['period'][1]:g}] s only: signed "
               f"{op['violation']:+.4g} rad on the grid, "
               + ("-" if op["violation_fine"] is None else f"{op['violation_fine']:+.4g}")
               + f" replayed 20x finer (worst at t = {op['worst_time']:.2f} s, {op['worst_axis']}; "
               f"IPOPT {op['solver_status']})")
    for w in j["windows"] or ():
        a, b = w["window"]
        _print(f"  window [{a:g}, {b:g}] s ({w['transition']}): "
               + (f"every admissible input violates the constraint by more than {w['proved_violation']:.4g} rad "
                  "(numerical certificate)" if w["certified"] else "no certificate")
               + f" (window optimum {w['window_optimum_violation']:+.4g})")
    for n in j["notes"]:
        _print(f"  note: {n}")
    if j["windows"] is None and j["feasible"] is False and cert is None:
        _print("  (numerical evidence only: --windows tries a certificate on windows around T_x and T_y)")


def cmd_feasibility(args) -> int:
    """``heli2dof feasibility``: the controller-free feasibility check of the scenario
    (:func:`heli2dof.analysis.feasibility.check`), written as feasibility.json and its figure
    (default folder ``results/<scenario>/feasibility/``) and printed, for the nominal plant too with
    ``--nominal``; returns 0."""
    import matplotlib.pyplot as plt

    from . import storage
    from .analysis.feasibility import check
    from .sim.limits import check_feasibility_request, check_ocp_step
    from .scenario import files as scenario
    from .reports.plots import FEASIBILITY_FILES, write_feasibility

    sc = scenario.load(args.scenario, args.set or [])
    out, what = _folder(args, sc, "feasibility")
    check_feasibility_request(sc)
    if not args.skip_optimal:
        check_ocp_step(args.ocp_step, sc)
    with storage.OutputFolder(out, FEASIBILITY_FILES, what=what):
        rep = check(sc, skip_optimal=args.skip_optimal, ocp_step=args.ocp_step, windows=args.windows,
                    nominal=args.nominal)
        j, fig = write_feasibility(rep, out)
        plt.close(fig)
    _print_feasibility(sc.name, j)
    if j.get("nominal") is not None:
        _print_feasibility(sc.name, j["nominal"])
    _print(f"  wrote {out}")
    return 0


def cmd_theory(args) -> int:
    """``heli2dof theory``: the conditions (57) of Theorem 1 and, unless ``--no-run``, the sets
    (58)-(62) against a simulated run (:func:`heli2dof.analysis.theory.analyse`), written to
    theory.json (default folder ``results/<name>/theory/``) and printed; returns 0."""
    from .analysis.theory import analyse, table
    from .scenario import files as scenario
    from .sim.results import write_json

    sc = scenario.load(args.scenario, args.set or [])
    j = analyse(sc, run=not args.no_run)  # TheoryError (a ScenarioError) for another law: exit 2
    out = Path(args.out) if args.out else Path("results") / sc.name / "theory"
    out.mkdir(parents=True, exist_ok=True)
    write_json(j, out / "theory.json")
    fc = j["free_constants"]
    _print(f"{sc.name}: conditions (57) of Theorem 1, with Upsilon = {fc['Upsilon']:.4g} (sup ||H|| of this network) "
           f"and Xi = {fc['Xi']:.4g}, chosen to make them as easy as possible")
    for line in table(j):
        _print("  " + line)
    _print(f"  guaranteed (Theorem 1 applies): {j['guaranteed']}")
    b = j["bounds"]
    if b is not None:
        for k, s in b["sets"].items():
            _print(f"  set {k}: radius {s['radius']:.4g}, measured max {s['measured_max']:.4g} "
                   f"({'inside' if s['inside'] else 'OUTSIDE'}" + ("; unbounded at the event" if s.get("unbounded_at_event") else "")
                   + ")")
    for n in j["notes"]:
        _print(f"  note: {n}")
    _print(f"  wrote {out}")
    return 0


def cmd_compare(args) -> int:
    """``heli2dof compare``: run the comma-separated ``--controllers`` on the scenario and write the
    table and overlay figures (:func:`heli2dof.analysis.compare.compare`; default folder
    ``results/<scenario>/compare/``); returns 0."""
    from .scenario import files as scenario
    from .analysis.compare import compare, parse_names

    names = parse_names(args.controllers)
    sc = scenario.load(args.scenario, args.set or [])
    out, what = _folder(args, sc, "compare")
    compare(sc, names, out, log=_print, what=what, given=(args.scenario, list(args.set or [])))
    return 0


def cmd_tune(args) -> int:
    """``heli2dof tune``: rerun the PID, LQR and SMC tuning (:func:`heli2dof.analysis.tuning.tune`),
    write the tuned gains with their costs and evaluations as JSON to ``--out`` and print them;
    returns 0."""
    from .analysis.tuning import tune
    from .sim.results import write_json
    from .storage import check_output_file

    path = check_output_file(args.out)
    r = tune(log=_print)
    out = {"pid": {"kp": list(r["pid"].kp), "ki": list(r["pid"].ki), "kd": list(r["pid"].kd),
                   "poles": r["pid_poles"], "cost": r["pid_cost"], "evaluations": r["pid_evaluations"],
                   "start_cost": r["start_pid_cost"]},
           "lqr": {"q_angle": r["lqr"].q_angle, "q_rate": r["lqr"].q_rate, "q_integral": r["lqr"].q_integral,
                   "r": r["lqr"].r, "bandwidth": r["lqr_bandwidth"], "cost": r["lqr_cost"],
                   "evaluations": r["lqr_evaluations"], "start_cost": r["start_lqr_cost"]},
           "smc": {"lam": list(r["smc"].lam), "k": list(r["smc"].k), "eta": list(r["smc"].eta),
                   "phi": list(r["smc"].phi), "poles": r["smc_poles"], "cost": r["smc_cost"],
                   "evaluations": r["smc_evaluations"], "start_cost": r["start_smc_cost"]}}
    write_json(out, path)
    _print(f"PID: kp = {out['pid']['kp']}, ki = {out['pid']['ki']}, kd = {out['pid']['kd']} (poles {r['pid_poles']})")
    _print(f"LQR: q = ({r['lqr'].q_angle}, {r['lqr'].q_rate}, {r['lqr'].q_integral}), r = {r['lqr'].r}")
    _print(f"SMC: lam = {out['smc']['lam']}, k = {out['smc']['k']}, eta = {out['smc']['eta']}, "
           f"phi = {out['smc']['phi']} (double poles {r['smc_poles']})")
    _print(f"wrote {path}; the shipped scenarios' [pid], [lqr] and [smc] hold these values")
    return 0


def cmd_train_rl(args) -> int:
    """``heli2dof train-rl``: train the safe RL baseline on the scenario
    (:func:`heli2dof.analysis.train_rl.train`) and write its weights to ``--output`` (default
    ``results/rl_<name>.npz``); returns 0.

    A missing ``rl`` extra, ``--steps`` < 1 or ``--seed`` < 0 is refused before any work
    (:class:`~heli2dof.errors.ScenarioError`)."""
    from .analysis.train_rl import extra_missing, main_command, train
    from .errors import ScenarioError
    from .scenario import files as scenario
    from .storage import check_output_file

    why = extra_missing()  # before any work: exit 2 naming the extra
    if why:
        raise ScenarioError(why)
    if args.steps < 1 or args.seed < 0:
        raise ScenarioError(f"--steps {args.steps} / --seed {args.seed}: expected steps >= 1 and seed >= 0")
    sc = scenario.load(args.scenario, args.set or [])
    path = check_output_file(args.output or f"results/rl_{sc.name}.npz", "--output")
    cmd = main_command(args.scenario, args.seed, args.steps, args.output, args.set or [])
    train(sc, seed=args.seed, steps=args.steps, output=path, command=cmd, log=_print)
    return 0


def cmd_sweep(args) -> int:
    """``heli2dof sweep``: run the sweep spec into ``--out`` (default ``results/sweeps/<spec>/``),
    resuming what is stored (:func:`heli2dof.analysis.sweep.execute`), and print its summary line.

    Returns 0; 130 after Ctrl-C and 1 if a worker process died, each with a message on stderr that
    the finished runs are stored and the same command resumes."""
    from concurrent.futures import BrokenExecutor

    from .analysis.sweep import execute, parse_spec

    spec = parse_spec(args.spec)
    out = Path(args.out) if args.out else Path("results") / "sweeps" / Path(args.spec).stem
    try:
        summary = execute(spec, out, backend=args.backend, workers=args.workers, scheduler=args.scheduler,
                          keep_trajectories=args.keep_trajectories, max_runs=args.max_runs,
                          chunk_rows=args.chunk_rows, connect_timeout=args.connect_timeout, log=_print,
                          batch=args.batch)
    except KeyboardInterrupt:
        print(f"heli2dof: interrupted; the finished runs are stored in {out}: run the same command to resume",
              file=sys.stderr)
        return 130
    except BrokenExecutor as exc:
        print(f"heli2dof: error: a worker process died ({exc}); the finished runs are stored in {out}: "
              "run the same command to resume", file=sys.stderr)
        return 1
    _print(summary.line(spec))
    return 0


def cmd_sweep_report(args) -> int:
    """``heli2dof sweep-report``: write summary.md and its figures for the sweep folder ``dir`` into
    ``--out`` (default: that folder; :func:`heli2dof.reports.sweep_report.report`); returns 0."""
    from .reports.sweep_report import report

    path = report(Path(args.dir), Path(args.out) if args.out else None)
    _print(f"sweep-report: wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``heli2dof`` argument parser: ``--version`` and one subcommand per command, each with
    its ``cmd_*`` function as ``func``."""
    p = argparse.ArgumentParser(
        prog="heli2dof",
        description="DO-based RBF-network control of a 2-DOF helicopter with input saturation and "
                    "output constraints over a prescribed time period (Zhao et al., IEEE TSMC 2025).")
    from .version import __version__

    p.add_argument("--version", action="version", version=f"heli2dof {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    setter = dict(action="append", metavar="KEY=VALUE",
                  help="override a key by its dotted path, value parsed as TOML (repeatable), "
                       "e.g. --set plant.u_max=inf --set controller.do_input=applied")
    _add_simulation_commands(sub, setter)
    _add_analysis_commands(sub, setter)
    _add_study_commands(sub, setter)
    return p


def _add_simulation_commands(sub, setter: dict) -> None:
    """list, run, rig, twin, show: one scenario at a time."""
    s = sub.add_parser("list", help="list the shipped scenarios")
    s.set_defaults(func=cmd_list)
    s = sub.add_parser("run", help="simulate one scenario and write its result files")
    s.add_argument("scenario", help="a shipped scenario name (see 'heli2dof list') or a path to a TOML file")
    s.add_argument("--out", help="output folder (default results/<name>/ for a shipped scenario, "
                                 "results/<file stem>/ for a file)")
    s.add_argument("--set", **setter)
    s.add_argument("--controller", metavar="NAME|PATH.py:NAME",
                   help="a named controller of compare (rl, pid, lqr, ...: the scenario configured as compare "
                        "runs it; default folder results/<scenario>+<NAME>/), or your own Python controller (a "
                        "class or factory called with the scenario; also package.module:NAME), run in the "
                        "sampled loop at loop.rate; default folder results/<scenario>+<file>.<NAME>/")
    s.add_argument("--strict", action="store_true",
                   help="exit 3 unless the run completed (any other status: constraint violated, diverged, "
                        "controller error); without it every finished simulation exits 0")
    s.set_defaults(func=cmd_run)
    s = sub.add_parser("rig", help="run a controller in real time against a rig: the digital twin or a Quanser AERO 2")
    s.add_argument("scenario", help="a shipped scenario name or a path to a TOML file")
    s.add_argument("--io", choices=("twin", "quanser", "virtual"), default="twin",
                   help="twin: the digital twin in its own process (default); quanser: an AERO 2 on USB (board 0); "
                        "virtual: Quanser Interactive Labs' virtual AERO 2 (needs Quanser's HIL SDK)")
    s.add_argument("--out", help="output folder (default results/<name>/rig/)")
    s.add_argument("--set", **setter)
    s.add_argument("--controller", metavar="PATH.py:NAME", help="your own Python controller (as for run)")
    s.set_defaults(func=cmd_rig)
    s = sub.add_parser("twin", help="serve the digital twin of a scenario on 127.0.0.1 (UDP; protocol in heli2dof/rig/protocol.py)")
    s.add_argument("scenario", help="a shipped scenario name or a path to a TOML file")
    s.add_argument("--port", type=int, default=0, help="UDP port (default 0: any free port, printed)")
    s.add_argument("--wait", type=float, default=None,
                   help="seconds to wait for the first packet (default rig.twin_timeout)")
    s.add_argument("--set", **setter)
    s.set_defaults(func=cmd_twin)
    s = sub.add_parser("show", help="print a scenario with every key's value, type and meaning (a valid TOML file)")
    s.add_argument("scenario", help="a shipped scenario name or a path to a TOML file")
    s.add_argument("--set", **setter)
    s.set_defaults(func=cmd_show)


def _add_analysis_commands(sub, setter: dict) -> None:
    """feasibility, theory, compare, tune: what one scenario allows and how controllers do on it."""
    s = sub.add_parser("feasibility", help="can any admissible input meet the constraint? (controller-free)")
    s.add_argument("scenario", help="a shipped scenario name or a path to a TOML file")
    s.add_argument("--out", help="output folder (default results/<scenario>/feasibility/)")
    s.add_argument("--set", **setter)
    s.add_argument("--skip-optimal", action="store_true", help="leave out the optimal-control bound (quick check)")
    s.add_argument("--windows", action="store_true",
                   help="also try the window certificates around T_x and T_y (about 10 s a window)")
    s.add_argument("--nominal", action="store_true",
                   help="also run every check for the nominal plant (no uncertainty), beside the true plant's")
    s.add_argument("--ocp-step", type=float, default=0.02,
                   help="grid step of the optimal-control problem, s (> 0; at most 20000 intervals)")
    s.set_defaults(func=cmd_feasibility)
    s = sub.add_parser("theory", help="what Theorem 1 guarantees: the conditions (57) and the sets (58)-(62)")
    s.add_argument("scenario", help="a shipped scenario name or a path to a TOML file")
    s.add_argument("--out", help="output folder (default results/<scenario>/theory/)")
    s.add_argument("--set", **setter)
    s.add_argument("--no-run", action="store_true", help="conditions only: do not simulate to compare the sets")
    s.set_defaults(func=cmd_theory)
    from .analysis.named_controllers import CONTROLLERS

    s = sub.add_parser("compare", help="several controllers on one scenario: table and overlay figures")
    s.add_argument("scenario", help="a shipped scenario name or a path to a TOML file")
    s.add_argument("--controllers", required=True,
                   help="comma-separated, from: " + ", ".join(CONTROLLERS) + ", or PATH.py:NAME of your own")
    s.add_argument("--out", help="output folder (default results/<scenario>/compare/)")
    s.add_argument("--set", **setter)
    s.set_defaults(func=cmd_compare)
    s = sub.add_parser("tune", help="rerun the PID/LQR/SMC tuning procedure on the training scenario")
    s.add_argument("--out", default="results/tuning.json", help="where to write the tuned gains")
    s.set_defaults(func=cmd_tune)
    s = sub.add_parser("train-rl", help="train the safe RL baseline (PPO-Lagrangian, skrl JAX; the 'rl' extra)")
    s.add_argument("scenario", help="a shipped scenario or a TOML file")
    s.add_argument("--seed", type=int, default=0, help="the training seed (default 0)")
    s.add_argument("--steps", type=int, default=500_000, help="budget in agent steps of 10 ms (default 500000)")
    s.add_argument("--output", help="the weights file (default results/rl_<scenario>.npz)")
    s.add_argument("--set", **setter)
    s.set_defaults(func=cmd_train_rl)


def _batch_size(text: str) -> int:
    """``--batch B``: an integer >= 1 (argparse exits 2 with this message otherwise)."""
    try:
        b = int(text)
    except ValueError:
        b = 0
    if b < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1 (runs per worker task; 1: one run at a time), "
                                         f"got {text!r}")
    return b


def _add_study_commands(sub, setter: dict) -> None:
    """sweep, sweep-report, reproduce: many runs and the studies."""
    s = sub.add_parser("sweep", help="Monte Carlo / grid sweep of a spec (TOML) on all cores or a Dask cluster")
    s.add_argument("spec", help="sweep specification (TOML; see sweeps/*.toml)")
    s.add_argument("--out", help="output folder (default results/sweeps/<spec>/); rerun into it to resume")
    s.add_argument("--backend", choices=("local", "dask"), default="local",
                   help="local: processes on this machine (default); dask: a dask.distributed cluster")
    s.add_argument("--scheduler", help="Dask scheduler address (default: a LocalCluster on this machine)")
    s.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    s.add_argument("--connect-timeout", type=float, default=5.0, help="seconds to wait for --scheduler (default 5)")
    s.add_argument("--keep-trajectories", type=int, default=0, metavar="K",
                   help="also write the result files of the first K runs to DIR/trajectories/")
    s.add_argument("--max-runs", type=int, metavar="N",
                   help="run at most N new runs in this session (resume later); also what allows a session above "
                        "the limit of 1e6 runs or a day of estimated work (README, Limits)")
    s.add_argument("--chunk-rows", type=int, default=256, help="rows per Parquet chunk file (default 256)")
    s.add_argument("--batch", type=_batch_size, metavar="B",
                   help="runs of one controller per worker task, simulated together (default: the spec's batch "
                        "key, else 64); 1: one run at a time. The table is the same for every B")
    s.set_defaults(func=cmd_sweep)
    s = sub.add_parser("sweep-report", help="summary.md and figures of a sweep folder")
    s.add_argument("dir", help="a folder written by 'heli2dof sweep'")
    s.add_argument("--out", help="where to write the report (default: DIR)")
    s.set_defaults(func=cmd_sweep_report)
    s = sub.add_parser("reproduce", help="run the paper's experiments and the reproduction study: results/, docs/REPRODUCTION.md")
    s.add_argument("--out", default="results", help="output folder (default results/)")
    s.add_argument("--set", **{**setter, "help": "override applied to every case (e.g. duration=10)"})
    s.add_argument("--docs", default="docs", help="where REPRODUCTION.md and its figures go (default docs/)")
    s.add_argument("--no-docs", action="store_true", help="write the results only, not the documents")
    s.set_defaults(func=cmd_reproduce)


def main(argv=None) -> int:
    """Run one command; returns the exit status (0 done, 2 bad input, 130 interrupted, 1 system error)."""
    from . import storage
    from .interrupts import Terminated, delivered, handling_signals

    storage.reset_outcomes()
    try:
        with handling_signals():  # a KeyboardInterrupt is a real Ctrl-C only if the handler saw the signal
            args = build_parser().parse_args(argv)  # inside: the parser imports the controllers (numba)
            return args.func(args)
    except InputError as exc:  # the one root of bad input (ConfigError, InfeasibleInitialCondition, ...)
        print(f"heli2dof: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        return _interrupted(storage, isinstance(exc, Terminated))
    except BrokenPipeError:  # `heli2dof show case1 | head`: the reader left; say nothing more
        with contextlib.suppress(OSError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        return 141
    except Exception as exc:
        if delivered() is not None:  # its KeyboardInterrupt was lost (a C callback swallows it): this followed
            return _interrupted(storage, delivered() == signal.SIGTERM)
        if isinstance(exc, MemoryError):
            print("heli2dof: error: out of memory (see README, Limits)", file=sys.stderr)
        elif isinstance(exc, OSError):
            where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
            print(f"heli2dof: error:{where} {exc.strerror or exc}", file=sys.stderr)
        else:
            raise
        return 1


def _interrupted(storage, terminated: bool) -> int:
    """The one line after Ctrl-C or SIGTERM (what was kept), and the exit status 130 or 143."""
    print(f"heli2dof: {'terminated' if terminated else 'interrupted'}; {storage.interrupt_summary()}", file=sys.stderr)
    return 143 if terminated else 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
