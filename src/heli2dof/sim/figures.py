"""Figures of one run, laid out like the paper's: Fig. 2 (time-shift function), Fig. 3-5 (one run).

The shared matplotlib style (colours, :func:`legend`, atomic :func:`save`) lives here too, in
the sim layer, because the result files of a run (:mod:`heli2dof.sim.results`) include its
figure; the reports draw their figures with the same helpers. Matplotlib is imported lazily so
that simulation never pays for it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

# SimulationResult (heli2dof.sim.simulate) only annotates here: importing it would tie this module
# into a cycle with simulate, whose SimulationResult.plot / metrics use this module.

#: Colours: measured signal, reference, bounds, event marker.
C_SIG, C_REF, C_BOUND, C_EVENT = "tab:blue", "k", "tab:red", "tab:purple"


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg") and not _has_display():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _has_display() -> bool:
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def save(fig, stem: str | Path, formats=("png", "pdf"), dpi: int = 150) -> list[Path]:
    """Save ``fig`` as ``stem.png`` and ``stem.pdf``, each atomically; returns the paths written."""
    from ..storage import save_figure

    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        p = stem.with_name(f"{stem.name}.{fmt}")
        save_figure(fig, p, fmt, dpi=dpi, bbox_inches="tight")
        paths.append(p)
    return paths


def _has(result, name: str) -> bool:
    """Whether the run recorded signal ``name`` (controller-specific signals may be absent)."""
    cols = getattr(result, "columns", None)
    if cols is not None and name in cols:
        return True
    try:
        result[name]
    except (KeyError, IndexError, ValueError):
        return False
    return True


def _visible(ax, line) -> bool:
    """Whether any finite point of ``line`` lies inside the axes' current view."""
    x, y = (np.asarray(v, dtype=float) for v in (line.get_xdata(), line.get_ydata()))
    if x.size == 0 or y.size == 0:
        return False
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    if getattr(line, "_heli2dof_hline", False):  # axhline: x in axes coordinates
        ok = np.isfinite(y) & (y >= y0) & (y <= y1)
    else:
        ok = np.isfinite(x) & np.isfinite(y) & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return bool(ok.any())


def legend(ax, **kwargs) -> None:
    """A legend of the labelled lines that are visible in the current view; none if there are none."""
    handles, labels = ax.get_legend_handles_labels()
    keep = [(h, lab) for h, lab in zip(handles, labels)
            if not hasattr(h, "get_xdata") or _visible(ax, h)]
    if keep:
        ax.legend(*zip(*keep), **kwargs)
    elif ax.get_legend() is not None:
        ax.get_legend().remove()


def _constrained(result: SimulationResult) -> np.ndarray:
    c = result.scenario.constraint
    return (result.t >= c.T_x) & (result.t < c.T_y)


def _event_on_right(ax, result: SimulationResult) -> bool:
    """Whether the run's event lies in the right half of the axes' time range."""
    x0, x1 = ax.get_xlim()
    return (result.event_time - x0) > 0.5 * (x1 - x0)


def _mark_event(ax, result: SimulationResult, label: bool = True) -> None:
    """A dotted line where the run stopped and, if ``label``, what stopped it.

    The label sits at the bottom of the axes on the side of the line that has room (left of a
    line in the right half), so it stays inside its panel and clear of the legends at the top.
    """
    if result.event_time is not None:
        what = {"barrier_singular": f"{result.event_axis} barrier singular",
                "out_of_range": f"{result.event_axis} out of range"}.get(result.status, result.status.replace("_", " "))
        ax.axvline(result.event_time, color=C_EVENT, ls=":", lw=1.2)
        if not label:
            return
        right_half = _event_on_right(ax, result)
        ax.annotate(f"{what}\nt = {result.event_time:.3f} s", (result.event_time, 0.0),
                    xycoords=("data", "axes fraction"), xytext=(-4 if right_half else 4, 4),
                    textcoords="offset points", ha="right" if right_half else "left", va="bottom",
                    fontsize=7, color=C_EVENT,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.8))


def _input_scale(ax, u: np.ndarray, bound: float) -> None:
    """Symmetric-log axis when the commanded input exceeds its bound tenfold (windup).

    Labelled ticks at 0, at the saturation bound +-bound (the edge of the linear band) and at up
    to three decades on each side between 3 bound (clear of the bound's label) and the peak, so
    that every panel has ticks to read its peak against (``100``, ``1000``, ``1e4`` style); the
    axis extends to the peak.
    """
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    if not (np.isfinite(bound) and bound > 0 and u.size):
        return
    top = float(np.abs(u[np.isfinite(u)]).max()) if np.isfinite(u).any() else 0.0
    if top <= 10 * bound:
        return
    ax.set_yscale("symlog", linthresh=bound, linscale=0.5)
    lo_dec = int(math.ceil(math.log10(3.0 * bound)))  # the first decade clear of the bound's label
    hi_dec = int(math.floor(math.log10(top)))  # >= lo_dec, since top > 10 bound
    stride = max(1, int(math.ceil((hi_dec - lo_dec + 1) / 3)))
    decades = list(range(hi_dec, lo_dec - 1, -stride))
    ticks = [0.0, bound, -bound, *(10.0 ** d for d in decades), *(-(10.0 ** d) for d in decades)]
    finite = u[np.isfinite(u)]
    peak = float(finite[np.argmax(np.abs(finite))])
    # the peak itself, where its label is clear of the decade's below it: at least 8 % of the axis
    # height, which spans 2 (linscale + log10(top / bound)) decade units
    if math.log10(abs(peak)) - hi_dec >= 0.08 * 2 * (0.5 + math.log10(top / bound)):
        ticks.append(float(f"{peak:.3g}"))
    ax.yaxis.set_major_locator(FixedLocator(sorted(set(ticks))))
    ax.yaxis.set_minor_locator(NullLocator())
    low, high = ax.get_ylim()
    ax.set_ylim(min(low, -1.05 * bound), max(high, 1.05 * bound))

    def label(v, _pos):
        if v == 0:
            return "0"
        if abs(abs(v) - bound) <= 1e-9 * bound or abs(math.log10(abs(v)) - round(math.log10(abs(v)))) > 1e-9:
            return f"{v:.3g}"  # the bound or the peak
        d = round(math.log10(abs(v)))
        return f"{10.0 ** d * (1 if v > 0 else -1):g}" if d < 4 else f"{'-' if v < 0 else ''}1e{d}"

    ax.yaxis.set_major_formatter(FuncFormatter(label))


def _saturation_lines(ax, sc, label: bool = True) -> None:
    """The limits u_min, u_max of both channels (dashed), where finite."""
    drawn = set()
    for v in (*sc.plant.u_min, *sc.plant.u_max):
        if math.isfinite(v) and v not in drawn:
            line = ax.axhline(v, color=C_BOUND, ls=(0, (4, 3)), lw=0.9,
                              label="u_min, u_max" if (label and not drawn) else None)
            line._heli2dof_hline = True
            drawn.add(v)


def _effective_limits(ax, result: SimulationResult, axis: int, e: np.ndarray) -> None:
    """Where 0 < omega < 1 the barrier still bounds z1 by Q_f / omega and -Q_g / omega (17)-(18).

    Drawn thin and dotted, only where they fall within a few times the plotted range,
    so that a violation outside [T_x, T_y) is visible against the limit it crossed.
    """
    if not all(_has(result, n) for n in ("omega", f"Qf{axis}", f"Qg{axis}")):
        return
    om = result["omega"]
    part = (om > 0) & (om < 1)
    if not part.any():
        return
    cap = 3.0 * max(float(np.abs(e).max()) if e.size else 0.0, float(result[f"Qf{axis}"].max()) if e.size else 0.0)
    with np.errstate(divide="ignore", over="ignore"):
        upper = np.where(part, result[f"Qf{axis}"] / np.where(part, om, 1.0), np.nan)
        lower = np.where(part, -result[f"Qg{axis}"] / np.where(part, om, 1.0), np.nan)
    upper[np.abs(upper) > cap] = np.nan
    lower[np.abs(lower) > cap] = np.nan
    if np.isfinite(upper).any() or np.isfinite(lower).any():
        ax.plot(result.t, upper, color=C_BOUND, ls=":", lw=0.8, label="Q_f/omega, -Q_g/omega")
        ax.plot(result.t, lower, color=C_BOUND, ls=":", lw=0.8)


def _pair(values, unit: str = "", fmt: str = "g") -> str:
    """``0.05 s`` for equal axes, ``0.1 / 0.2 s`` (pitch / yaw) otherwise."""
    a, b = (format(float(v), fmt) for v in values)
    return f"{a}{unit}" if a == b else f"{a} / {b}{unit}"


_LAW_NAMES = {"pid": "PID", "lqr": "LQR with integral action", "smc": "sliding mode"}
_BARRIER_NAMES = {"time_shift": "time-shift barrier (18)", "atvblf": "ATVBLF barrier", "none": "no barrier"}


def controller_text(scenario, controller: str | None = None) -> str:
    """What controls the run, in words: a Python controller's label, or the law with its switches
    (``backstepping (45): RBF network, time-shift barrier (18), observer (26) fed S(u)``)."""
    if controller:
        return f"Python controller {controller}"
    c = scenario.controller
    if c.law == "backstepping":
        parts = [("RBF network" if c.basis == "rbf" else "FLS") if c.network else "no network",
                 _BARRIER_NAMES.get(c.barrier, c.barrier),
                 (f"observer (26) fed {'S(u)' if c.do_input == 'applied' else 'the commanded u'}" if c.observer
                  else "no observer")]
        return "backstepping (45): " + ", ".join(parts)
    if c.law == "mpc":
        return f"MPC ({scenario.mpc.method}) at {scenario.mpc.rate:g} Hz"
    return _LAW_NAMES.get(c.law, c.law)


def sensor_text(scenario) -> str:
    """The sensor in words: ``ideal sensor`` or its encoders, noise, velocity filter and delay.
    The sensor acts only in the sampled loop (a continuous run reads the true state)."""
    s = scenario.sensor
    if scenario.loop.mode == "continuous":
        return "no sensor (the law reads the true state)"
    parts = []
    if any(s.counts_per_rev):
        parts.append(f"encoders {_pair(s.counts_per_rev)} counts/rev")
    if any(s.noise_std):
        parts.append(f"noise {_pair(s.noise_std, ' rad')}")
    if s.velocity == "filter":
        parts.append(f"filtered velocity ({s.velocity_cutoff:g} Hz)")
    if s.delay:
        parts.append(f"delay {s.delay} sample{'s' if s.delay != 1 else ''}")
    return "sensor: " + (", ".join(parts) if parts else "ideal")


def actuator_text(scenario) -> str:
    """``no actuator lag`` or the lag's time constant (and the DAC step, if any)."""
    a = scenario.actuator
    parts = [f"actuator lag {_pair(a.time_constant, ' s')}" if any(a.time_constant) else "no actuator lag"]
    if any(a.dac_step):
        parts.append(f"DAC step {_pair(a.dac_step, ' V')}")
    return ", ".join(parts)


def run_text(result: SimulationResult) -> str:
    """The run a figure shows: controller, loop, sensor and actuator (the second line of its title)."""
    from .headline import loop_text

    sc = result.scenario
    return "; ".join((controller_text(sc, getattr(result, "controller", None)), loop_text(sc), sensor_text(sc),
                      actuator_text(sc)))


def _lagged(scenario) -> bool:
    """Whether the voltage at the rotors (v1, v2) differs from S(u): an actuator lag or a DAC."""
    return any(scenario.actuator.time_constant) or any(scenario.actuator.dac_step)


def _time_span(result) -> float:
    """Right end of the time axis: the data, and the event if it came after the last sample."""
    end = float(result.t[-1]) if result.t.size else 0.0
    if result.event_time is not None:
        end = max(end, float(result.event_time))
    if end <= 0:
        sc = result.scenario
        end = min(sc.duration, sc.dt * sc.record_every)
    return end * 1.02 if result.event_time is not None else end


def _applied_panel(ax, result: SimulationResult) -> None:
    """Panel (f): S(u1), S(u2) with the limits, and v1, v2 at the rotors where an actuator lag or a
    DAC makes them differ from S(u)."""
    sc, t = result.scenario, result.t
    for i, ls in ((1, "-"), (2, "--")):
        if _has(result, f"su{i}"):
            ax.plot(t, result[f"su{i}"], ls=ls, lw=1.0, label=f"S(u{i})")
    lagged = _lagged(sc) and all(_has(result, f"v{i}") for i in (1, 2))
    if lagged:  # what reaches the rotors after the lag / DAC, which S(u) alone does not show
        for i, ls in ((1, "-"), (2, "--")):
            ax.plot(t, result[f"v{i}"], ls=ls, lw=1.0, color=("tab:green", "tab:olive")[i - 1],
                    label=f"v{i} at the rotor")
    _saturation_lines(ax, sc)
    ax.set_ylabel("applied S(u)" + ", rotor v" * lagged + " (V)")
    ax.set_title("(f) input saturation voltages S(u1), S(u2)" + (" and rotor voltages v1, v2" if lagged else ""),
                 fontsize=9)


def plot_run(result: SimulationResult, path: str | Path | None = None, title: str | None = None,
             metrics: dict | None = None):
    """Six panels as in Fig. 3-5: (a) Theta, (b) Psi with x_d and E_F/E_G over the
    constrained period; (c) e11, (d) e12 with Q_f and -Q_g; (e) u1, u2; (f) S(u1), S(u2),
    both with the saturation limits.

    The time axis spans the recorded data (a run that stopped at 15 ms shows 15 ms), and
    each legend lists only what is visible. Signals the run did not record are left out.

    The title names the run: the scenario and :func:`heli2dof.sim.headline.headline` (what
    happened), then :func:`run_text` (controller, loop, sensor, actuator lag). With an actuator
    lag or a DAC step, panel (f) also shows the voltage at the rotors, v1 and v2.

    Parameters
    ----------
    result : SimulationResult
    path : str or Path, optional
        If given, the figure is saved as ``path`` with suffix ``.png`` and ``.pdf``.
    title : str, optional
        Replaces the headline (the first line; default: the scenario name and
        :func:`heli2dof.sim.headline.headline`); the run's description stays.
    metrics : dict, optional
        The run's metrics, if already computed (for the title).
    """
    from .headline import headline

    plt = _plt()
    sc = result.scenario
    t = result.t
    win = _constrained(result)
    # constrained layout makes room for the title, the labels and the legends as drawn
    fig, axes = plt.subplots(3, 2, figsize=(11, 9.5), sharex=True, layout="constrained")
    axis_names = (("Theta", "theta", "theta_d", "EF1", "EG1"), ("Psi", "psi", "psi_d", "EF2", "EG2"))
    for col, (label, x, xd, ef, eg) in enumerate(axis_names):
        ax = axes[0, col]
        if _has(result, xd):
            ax.plot(t, result[xd], color=C_REF, ls="--", lw=1.0, label=f"{label}_d")
        if _has(result, x):
            ax.plot(t, result[x], color=C_SIG, lw=1.2, label=label)
        if win.any() and _has(result, ef) and _has(result, eg):
            ax.plot(t[win], result[ef][win], color=C_BOUND, lw=1.0, label="E_F")
            ax.plot(t[win], result[eg][win], color=C_BOUND, ls="-.", lw=1.0, label="E_G")
        ax.set_ylabel(f"{label} (rad)")
        ax.set_title(f"({'ab'[col]}) tracking response of {label}", fontsize=9)

        ax = axes[1, col]
        name = f"e1{col + 1}"
        e = result[name] if _has(result, name) else np.zeros(0)
        if e.size:
            ax.plot(t, e, color=C_SIG, lw=1.2, label=name)
        ax.axhline(0.0, color="0.7", lw=0.6)
        if win.any() and _has(result, f"Qf{col + 1}") and _has(result, f"Qg{col + 1}"):
            ax.plot(t[win], result[f"Qf{col + 1}"][win], color=C_BOUND, lw=1.0, label="Q_f")
            ax.plot(t[win], -result[f"Qg{col + 1}"][win], color=C_BOUND, ls="-.", lw=1.0, label="-Q_g")
        if e.size:
            _effective_limits(ax, result, col + 1, e)
        ax.set_ylabel(f"{name} = {label} - {label}_d (rad)")
        ax.set_title(f"({'cd'[col]}) trajectory of {name}", fontsize=9)

    ax = axes[2, 0]
    for i, ls in ((1, "-"), (2, "--")):
        if _has(result, f"u{i}"):
            ax.plot(t, result[f"u{i}"], ls=ls, lw=1.0, label=f"u{i}")
    bound = max(abs(sc.plant.u_min[0]), abs(sc.plant.u_max[0]), abs(sc.plant.u_min[1]), abs(sc.plant.u_max[1]))
    us = [result[f"u{i}"] for i in (1, 2) if _has(result, f"u{i}")]
    if us:
        _input_scale(ax, np.concatenate(us), bound)
    _saturation_lines(ax, sc)
    ax.set_ylabel("commanded u (V)")
    ax.set_title("(e) input voltages u1, u2" + (" (symlog scale)" if ax.get_yscale() == "symlog" else ""), fontsize=9)
    _applied_panel(axes[2, 1], result)
    span = _time_span(result)
    for ax in axes.flat:
        ax.set_xlim(0, span)
        _mark_event(ax, result)
        ax.grid(alpha=0.3)
    for ax in axes[2]:
        ax.set_xlabel("t (s)")
    # "best" keeps a legend clear of the lines; with an event, the legend goes to the top, away
    # from the event's label at the bottom ("best" weighs a text no more than a few line points)
    loc = "best" if result.event_time is None else ("upper left" if _event_on_right(axes[0, 0], result) else "upper right")
    for ax in axes.flat:
        legend(ax, fontsize=7, loc=loc, ncol=2 if ax in axes[0] else 1)
    if title is None:
        title = f"{sc.name}: {headline(result, metrics)}"
    fig.suptitle(_wrap(title) + "\n" + _wrap(run_text(result)), fontsize=9)
    if path is not None:
        save(fig, path)
    return fig


def _wrap(text: str, width: int = 110) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width)) or text


def plot_time_shift(path: str | Path | None = None, t_x: float = 10.0, t_y: float = 30.0,
                    mus=(0.3, 0.5, 0.7, 1.0, 1.5), duration: float = 40.0, order: float = 2.0):
    """Fig. 2: omega(t) of (16) for ``T_x = 10``, ``T_y = 30`` and several ``mu_1 = mu_2``."""
    from ..model.time_shift import time_shift

    plt = _plt()
    t = np.linspace(0.0, duration, 8001)
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for mu in mus:
        w = np.array([time_shift(float(ti), t_x, t_y, mu, mu, order)[0] for ti in t])
        ax.plot(t, w, lw=1.2, label=f"mu_1 = mu_2 = {mu:g}")
    ax.axvline(t_x, color="0.6", ls=":", lw=0.8)
    ax.axvline(t_y, color="0.6", ls=":", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("omega(t)")
    ax.set_title(f"Time-shift function (16), T_x = {t_x:g} s, T_y = {t_y:g} s, m = {order:g}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    if path is not None:
        save(fig, path)
    return fig
