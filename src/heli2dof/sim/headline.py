"""The one-line wording of how a run ended (``headline``), shared by the result files, the
figures' titles, ``heli2dof run`` and ``compare``."""

from __future__ import annotations

import math

from . import metrics as _metrics
from ..codes import AXES

# SimulationResult (heli2dof.sim.simulate) only annotates here: importing it would tie this module
# into a cycle with simulate, whose SimulationResult.plot / metrics use this module.


def loop_text(scenario) -> str:
    """``continuous`` or ``sampled at 1000 Hz``: the loop a run of ``scenario`` ran in."""
    return "continuous" if scenario.loop.mode == "continuous" else f"sampled at {scenario.loop.rate:g} Hz"


def _short(x: float) -> str:
    """``4.2e7`` rather than ``4.2e+07``; ``76.3`` as is."""
    s = f"{x:.2g}" if abs(x) >= 1e4 else f"{x:.3g}"
    if "e" in s:
        mant, exp = s.split("e")
        s = f"{mant}e{int(exp)}"
    return s


def constraint_phrase(result: SimulationResult, m: dict) -> str | None:
    """What the output constraint did over ``[T_x, T_y)`` (from ``constraint_met``), e.g.
    ``constraint not met: worst violation 0.6 rad on pitch from t = 10.2 s``; None without a
    constrained period."""
    from ..scenario.signals import constrained_period

    c = result.scenario.constraint
    met = m.get("constraint_met")
    if constrained_period(result.scenario) is None:
        return None
    if met is True:
        return f"constraint met over [{c.T_x:g}, {c.T_y:g}) s"
    if met is False:
        wv = m["worst_violation"]
        ax = 0 if wv[0] >= wv[1] else 1
        return (f"constraint not met: worst violation {_short(wv[ax])} rad on {AXES[ax]}, first at "
                f"t = {m['first_violation_time']:.4g} s")
    if result.event_time is not None and result.event_time < c.T_x:
        return f"constraint undecided (stopped before T_x = {c.T_x:g} s)"
    return "constraint undecided (stopped inside [T_x, T_y) before any violation)"


def headline(result: SimulationResult, m: dict | None = None) -> str:
    """One line that says what happened, beyond ``status``.

    For example ``completed (50 s); constraint not met: worst violation 0.6 rad on pitch from
    t = 10.2 s; max |e| 75.9 rad on pitch; command peaked at 4.1e7 V against a 24 V limit`` or
    ``stopped at t = 4.51 s of 50 s: pitch barrier singular (omega z1 past its bound by 0.0012 rad);
    constraint undecided (stopped before T_x = 10 s); ...``.
    """
    m = _metrics.compute(result) if m is None else m
    sc = result.scenario
    st = result.status
    if st == "completed":
        parts = [f"completed ({_short(result.end_time)} s)"]
    elif st == "barrier_singular":
        amount = "" if result.event_amount is None else f" (omega z1 past its bound by {_short(result.event_amount)} rad)"
        parts = [f"stopped at t = {result.event_time:.4g} s of {sc.duration:g} s: "
                 f"{result.event_axis} barrier singular{amount}"]
    elif st == "out_of_range":
        i = AXES.index(result.event_axis)
        lo, hi = (sc.plant.pitch_range, sc.plant.yaw_range)[i]
        parts = [f"stopped at t = {result.event_time:.4g} s of {sc.duration:g} s: {result.event_axis} angle "
                 f"{_short(result.event_amount)} rad outside the rig's range [{lo:.4g}, {hi:.4g}]"]
    elif st == "diverged":
        parts = [f"stopped at t = {result.event_time:.4g} s of {sc.duration:g} s: diverged (non-finite state)"]
    elif st == "safety_stop":
        when = "" if result.event_time is None else f" at t = {result.event_time:.4g} s of {sc.duration:g} s"
        parts = [f"safety stop{when}: {result.message or 'no reason recorded'}"]
    elif st == "controller_error":
        when = "" if result.event_time is None else f"at t = {result.event_time:.4g} s of {sc.duration:g} s"
        msg = getattr(result, "message", None)
        parts = [f"stopped {when}: controller error" + (f" ({msg})" if msg else "")]
    else:
        parts = [st]
    said = constraint_phrase(result, m)
    if said:
        parts.append(said)
    e = m.get("max_abs_error")
    if e and None not in e:
        ax = 0 if e[0] >= e[1] else 1
        parts.append(f"max |e| {_short(e[ax])} rad on {AXES[ax]}" + (" before it" if st != "completed" else ""))
    u, frac = m.get("max_abs_u"), m.get("saturation_fraction")
    bounds = [max(abs(lo), abs(hi)) for lo, hi in zip(sc.plant.u_min, sc.plant.u_max)]
    if u and None not in u:
        wound = [i for i in (0, 1) if math.isfinite(bounds[i]) and u[i] > 10 * bounds[i]]
        if wound:
            i = max(wound, key=lambda j: u[j] / bounds[j])
            parts.append(f"command peaked at {_short(u[i])} V against a {bounds[i]:g} V limit")
        elif frac and max(frac) > 0:
            parts.append(f"input saturated {100 * max(frac):.0f} % of the time")
    return "; ".join(parts)


