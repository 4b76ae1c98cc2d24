"""docs/RIG.md: the controllers on the digital twin in real time, against the sampled simulation.

For the proposed law, PID, LQR and the MPC on ``case1_fair`` at 500 Hz and 1 kHz on the twin
(its own process, UDP on 127.0.0.1): deadline misses, jitter and compute-time percentiles with a
histogram figure, the bare round-trip anchor measured in the same run, the twin run against the
sampled simulation at the same rate (one-sample delay, and none), and what the supervisor does.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from ..analysis.metrics import compute
from ..analysis.named_controllers import configure
from ..rig import anchor, io as rig_io, runtime
from ..scenario import load, override
from ..sim.results import atomic_text, write_run
from ..sim.simulate import simulate

CASE = "case1_fair"
CONTROLLERS = ("proposed", "pid", "lqr", "mpc")
RATES = (500.0, 1000.0)
#: Wall-clock seconds of every configuration on the twin.
DURATION = 4.0
#: Every run: the sampled loop, the twin's amplifier at the plant's +-24 V (so that the twin and the
#: simulation saturate alike), and the watchdog out of the way (the timing is what is measured here;
#: the default rig.watchdog = 10 stops a run after 10 misses in a row, see the supervisor section).
COMMON = {"loop.mode": "sampled", "rig.voltage_limit": [24.0, 24.0], "rig.watchdog": 1000000}
#: The goals of issue 20, for the table.
GOALS = "500 Hz: misses <= 0.1 %, jitter p99 <= 100 us; 1 kHz: misses <= 1 %; twin IAE within 10 % of the simulation"


def rig_scenario(ctl: str, rate: float, duration: float):
    """The configuration of one row: ``CASE`` with the controller ``ctl`` at ``rate`` Hz, :data:`COMMON`."""
    return override(configure(load(CASE), ctl), {**COMMON, "loop.rate": rate, "duration": duration})


def _us(x) -> str:
    return "-" if x is None else f"{1e6 * x:.0f}"


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.2f} %"


def run_twin(sc, out: Path | None = None) -> runtime.RigRun:
    """One real-time run of ``sc`` on the twin process (files into ``out`` when given)."""
    rr = runtime.run(sc, rig_io.TwinIO(sc))
    if rr.interrupt is not None:
        raise rr.interrupt
    if out is not None:
        write_run(rr.result, out, figure=False, extra=rr.timing)
    return rr


def _hist(runs: dict, path: Path) -> None:
    from .plots import _plt, save

    plt = _plt()
    fig, axes = plt.subplots(2, len(RATES), figsize=(11, 6.5), squeeze=False)
    for j, rate in enumerate(RATES):
        for i, (col, what) in enumerate((("rt_late", "start - deadline (jitter)"), ("rt_compute", "read + compute + write"))):
            ax = axes[i][j]
            for ctl in CONTROLLERS:
                r = runs[(ctl, rate)].result
                if r.t.size:
                    ax.hist(1e6 * np.maximum(r[col], 1e-7), bins=np.logspace(-1, 5, 60), histtype="step", label=ctl)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.axvline(1e6 / rate, color="k", lw=0.8, ls="--")
            ax.set_title(f"{rate:g} Hz: {what}", fontsize=9)
            ax.set_xlabel("us (dashed: one period)")
            ax.legend(fontsize=7)
    fig.suptitle(f"{CASE} on the twin: per-period timing, {DURATION:g} s per configuration", fontsize=10)
    fig.tight_layout()
    save(fig, path, formats=("png",), dpi=80)
    plt.close(fig)


def _overlay(rr, sims: dict, path: Path) -> None:
    from .plots import _plt, save

    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    r = rr.result
    for i, name in enumerate(("e11", "e12")):
        ax = axes[i]
        for label, s in sims.items():
            ax.plot(s.t, s[name], lw=1.0, label=label)
        ax.plot(r.t, r[name], lw=0.8, ls="--", color="k", label="twin (measured)")
        ax.set_ylabel(f"{name}, rad")
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("t, s")
    fig.suptitle(f"{CASE}, proposed law, 500 Hz: the twin in real time against the sampled simulation", fontsize=10)
    fig.tight_layout()
    save(fig, path, formats=("png",), dpi=80)
    plt.close(fig)


def write_rig(docs: Path, out: Path, log=print, duration: float = DURATION, controllers=CONTROLLERS,
              rates=RATES) -> dict:
    """Run every configuration and write ``docs/RIG.md`` with its figures; returns the figures."""
    docs, out = Path(docs), Path(out)
    fig_dir = docs / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    m = _measure(out, log, duration, controllers, rates)
    anchors, runs, twin, sims, trip = m["anchors"], m["runs"], m["twin"], m["sims"], m["trip"]
    iae_twin, iae_sims = m["iae_twin"], m["iae_sims"]
    if controllers == CONTROLLERS and tuple(rates) == RATES:
        _hist(runs, fig_dir / "rig_timing")
    _overlay(twin, sims, fig_dir / "rig_twin_vs_sim")

    L = (_timing_section(m, out, duration, controllers, rates) + _twin_section(m, duration)
         + _supervisor_section(trip))
    atomic_text(docs / "RIG.md", "\n".join(L) + "\n")
    log(f"rig: wrote {docs}/RIG.md")
    return {"anchors": anchors, "runs": {f"{c}_{r:g}": v.timing for (c, r), v in runs.items()},
            "iae_twin": iae_twin, "iae_sims": iae_sims, "trip": trip.reason}


def _measure(out: Path, log, duration: float, controllers, rates) -> dict:
    """The bare anchors, every controller at every rate, the twin against the sampled simulation
    and one live trip, with the machine's load before and after."""
    load_before = os.getloadavg()
    started = time.perf_counter()
    anchors = {rate: anchor.round_trip_loop(rate, duration) for rate in rates}
    runs = {}
    for ctl in controllers:
        for rate in rates:
            sc = rig_scenario(ctl, rate, duration)
            runs[(ctl, rate)] = run_twin(sc, out / f"{ctl}_{rate:g}hz")
            t = runs[(ctl, rate)].timing
            log(f"rig: {ctl} at {rate:g} Hz: misses {_pct(t['deadline_miss_fraction'])}, jitter p99 "
                f"{_us(t['jitter_p99_s'])} us")
    # the twin against the sampled simulation, same rate, one-sample delay and none
    sc = rig_scenario("proposed", 500.0, duration)
    twin = runs.get(("proposed", 500.0)) or run_twin(sc)
    sims = {f"simulation, sensor.delay = {d}": simulate(override(sc, {"sensor.delay": d})) for d in (1, 0)}
    iae_twin = compute(twin.result)["iae"]
    iae_sims = {k: compute(s)["iae"] for k, s in sims.items()}
    # a trip, live: the angle limit below what case 1 reaches
    trip = run_twin(override(sc, {"rig.angle_limit": [0.25, 6.3], "rig.watchdog": 10}))
    load_after = os.getloadavg()
    wall = time.perf_counter() - started
    return {"anchors": anchors, "runs": runs, "twin": twin, "sims": sims, "iae_twin": iae_twin,
            "iae_sims": iae_sims, "trip": trip, "load": (load_before, load_after), "wall": wall}


def _timing_section(m: dict, out: Path, duration: float, controllers, rates) -> list[str]:
    anchors, runs = m["anchors"], m["runs"]
    (load_before, load_after), wall = m["load"], m["wall"]
    L = ["# Real time: the controllers on the digital twin", "",
         "*Generated by `heli2dof reproduce` (`make reproduce`); do not edit by hand. Every number comes from the run "
         f"that wrote this file (`heli2dof/reports/rig.py`), {wall:.0f} s of wall-clock; its runs are in "
         f"`{out}/`.*", "",
         "`heli2dof rig SCENARIO --io twin` runs a controller in real time against the digital twin, a separate "
         "process that advances the simulator's true plant by the wall-clock time that passed and talks UDP on "
         "127.0.0.1 (protocol: `heli2dof/rig/protocol.py`). Each period the runner sleeps to shortly before its "
         "absolute deadline, spins to it, reads the encoders (a round trip to the twin), computes, writes the "
         "voltages. `--io quanser` / `--io virtual` run the same loop against a Quanser AERO 2 through Quanser's HIL "
         "API; **that adapter has not been run on hardware** (it is tested against a stand-in of the SDK that records "
         "the calls).", "",
         f"Every configuration below is {CASE} in the sampled loop for {duration:g} s of wall-clock, "
         f"`--set rig.voltage_limit=24` (the twin's amplifier at the plant's limit) and the watchdog off "
         "(`rig.watchdog` very large: the timing is what is measured). Reproduce one with "
         f"`heli2dof rig {CASE} --set loop.mode=sampled --set loop.rate=500 --set duration={duration:g} "
         "--set rig.voltage_limit=24 --set rig.watchdog=1000000` (`--set controller.law=\"pid\"` etc.).", "",
         f"**The machine was loaded** while this ran: load average {load_before[0]:.1f} before, {load_after[0]:.1f} "
         "after, on 2 cores (other processes compete for them; the goals are for an idle machine). The bare "
         "anchor below, measured in the same run, shows what the scheduler allowed.", "",
         "## Deadlines, jitter and compute time", "",
         f"Goals (issue 20, for an idle machine): {GOALS}. A period is missed when its read, compute and write end "
         "after the next deadline; a period whose deadline is a full period past when the runner gets to it is "
         "skipped (the rig holds the last command) and counted as missed. Jitter is the start against the "
         "deadline; compute is read + compute + write (the read includes the round trip to the twin).", "",
         "| loop | rate | periods | missed | skipped | jitter p50 / p99 / max (us) | compute p50 / p99 / max (us) | status |",
         "|---|---|---|---|---|---|---|---|"]
    for rate in rates:
        a = anchors[rate]
        L.append(f"| bare sleep-then-spin UDP round trip (anchor) | {rate:g} Hz | {a['periods']} | "
                 f"{_pct(a['deadline_miss_fraction'])} | - | {_us(a['jitter_p50_s'])} / {_us(a['jitter_p99_s'])} / "
                 f"{_us(a['jitter_max_s'])} | {_us(a['compute_p50_s'])} / {_us(a['compute_p99_s'])} / "
                 f"{_us(a['compute_max_s'])} | - |")
    for ctl in controllers:
        for rate in rates:
            t = runs[(ctl, rate)].timing
            st = runs[(ctl, rate)].result.status
            L.append(f"| {ctl} | {rate:g} Hz | {t['periods']} | {_pct(t['deadline_miss_fraction'])} | "
                     f"{t['skipped_periods']} | {_us(t['jitter_p50_s'])} / {_us(t['jitter_p99_s'])} / "
                     f"{_us(t['jitter_max_s'])} | {_us(t['compute_p50_s'])} / {_us(t['compute_p99_s'])} / "
                     f"{_us(t['compute_max_s'])} | {st} |")
    if controllers == CONTROLLERS and tuple(rates) == RATES:
        L += ["", "![timing](figures/rig_timing.png)"]
    mpc = [runs[(c, r)] for c in controllers for r in rates if c == "mpc"]
    if mpc:
        sol = [x for m in mpc for x in m.result.controller_times]
        if sol:
            L += ["", f"The MPC solves at `mpc.rate` (50 Hz) inside the loop: its solves took "
                      f"{1e3 * float(np.median(sol)):.1f} ms median, {1e3 * max(sol):.1f} ms at most, longer than a "
                      "period at both rates; the periods a solve overruns are the MPC's misses (the runner holds the "
                      "command and resumes on the grid). A rig would run the solver beside the loop, not in it."]
    return L


def _twin_section(m: dict, duration: float) -> list[str]:
    twin, iae_twin, iae_sims = m["twin"], m["iae_twin"], m["iae_sims"]
    L: list[str] = []
    L += ["", "## The twin against the sampled simulation", "",
          f"The proposed law on {CASE} at 500 Hz for {duration:g} s: the twin in real time against the sampled "
          "simulation of the same scenario, with a one-sample sensor delay and without. The twin adds only "
          "wall-clock effects: when the command arrives (the read's round trip and the compute, a fraction of a "
          "period; later when a period is missed or skipped) and the jitter of the sampling instants.", "",
          "| run | IAE pitch | IAE yaw |", "|---|---|---|",
          f"| twin (measured) | {iae_twin[0]:.4g} | {iae_twin[1]:.4g} |"]
    for k, v in iae_sims.items():
        L.append(f"| {k} | {v[0]:.4g} | {v[1]:.4g} |")
    ref = iae_sims["simulation, sensor.delay = 1"]
    dev = [abs(a - b) / b for a, b in zip(iae_twin, ref)]
    L += ["", f"The twin's IAE differs from the one-sample-delay simulation by {100 * dev[0]:.1f} % (pitch) and "
              f"{100 * dev[1]:.1f} % (yaw): {'within' if max(dev) <= 0.10 else 'outside'} the 10 % goal, in one run "
              f"of {duration:g} s on a machine with {twin.timing['deadline_miss_fraction'] * 100:.1f} % of the "
              "periods missed.", "", "![twin vs simulation](figures/rig_twin_vs_sim.png)", ""]
    return L


def _supervisor_section(trip) -> list[str]:
    return ["## The safety supervisor", "",
          "Between the controller and the rig, in the `[rig]` table of every scenario (`heli2dof show` lists it). "
          "Any trip writes zero volts, disables the motors, ends the run with status `safety_stop` and the reason "
          "in metrics.json (`safety_reason`) and keeps the files; Ctrl-C and SIGTERM do the same and exit 130 / 143. "
          "Each rule is pinned by a test in `tests/test_rig.py`:", "",
          "| rule | key (default) | test |", "|---|---|---|",
          "| voltage clipped to the limit (not a trip) | `rig.voltage_limit` (15 V, Quanser's wrapper) | "
          "`test_quanser_clips_the_written_voltage_to_the_rig_limit` |",
          "| measured angle beyond the limit | `rig.angle_limit` ([1.5, 6.3] rad) | `test_measurement_limits_trip` |",
          "| measured rate beyond the limit | `rig.rate_limit` ([20, 20] rad/s) | `test_measurement_limits_trip` |",
          "| missed deadlines in a row | `rig.watchdog` (10) | `test_watchdog_trips_after_so_many_misses_in_a_row` |",
          "| non-finite command | - | `test_non_finite_command_trips_before_anything_is_written` |",
          "| the controller raises | - | `test_controller_exception_trips` |",
          "| Ctrl-C, a rig error, any other exception | - | `test_interrupt_and_rig_errors_stop_safely`, "
          "`test_any_other_exception_still_leaves_the_motors_safe`, "
          "`test_sigterm_stops_the_rig_with_zero_volts_files_kept_and_exit_143` |",
          "| Quanser: 0 V, disable, task_stop, task_delete, close on every exit | - | "
          "`test_quanser_every_exit_writes_zero_volts_disables_stops_and_closes` |",
          "| an exception of any type from the SDK or the socket: a rig error; the disable still goes out "
          "if the 0 V write fails | - | `test_quanser_an_sdk_exception_that_is_not_a_hilerror_is_a_safety_stop_with_zero_volts`, "
          "`test_quanser_safe_stop_still_disables_the_motors_when_the_zero_volt_write_fails`, "
          "`test_twin_socket_errors_in_the_loop_are_rig_errors` |", "",
          f"Live, in this run: the proposed law on the twin with `--set rig.angle_limit=[0.25, 6.3]` ended "
          f"`{trip.result.status}`: {trip.reason}."]
