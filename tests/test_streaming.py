"""Metrics accumulated while a run goes (``simulate(..., on_rows=...)``): the same metrics and
claims as from the kept trajectory, in memory that does not grow with the run's length."""

from __future__ import annotations

import math
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heli2dof import override, scenario, simulate
from heli2dof.analysis import metrics, rules
from heli2dof.analysis.metrics import FINAL_WINDOW, SETTLING_BAND, STEADY_FROM, MetricsAccumulator
from heli2dof.controllers.user import load_controller
from heli2dof.sim import simulate as simulate_module

ROOT = Path(__file__).resolve().parents[1]

# Runs that end every way the metrics distinguish: completed, barrier singular, out of the rig's
# range, diverged; a barrier law, a law without one that leaves the constraint and keeps going
# (constraint_met False); both loop modes.
CASES = [
    ("case1", {"duration": 6.0}),                                  # out_of_range (pitch past pi/2) at 4.38 s
    ("case1", {"duration": 6.0, "plant.pitch_range": [-math.inf, math.inf]}),  # barrier_singular at 4.51 s
    ("case3", {"duration": 12.0, "controller.do_input": "applied"}),  # ok, no constrained period
    ("case1_fair", {"duration": 12.0}),                            # ok, C1 holds
    ("case1_fair", {"duration": 12.0, "loop.mode": "sampled", "sensor.noise_std": [1e-3, 1e-3]}),
    ("case1_fair", {"duration": 8.0, "controller.law": "pid"}),
    ("case1", {"duration": 14.0, "controller.law": "pid"}),        # no barrier: outside at 9.85 s, keeps running
    ("case1_fair", {"duration": 3.0, "network.sigma": 0.02, "network.gain": 150000.0}),  # diverged (issue 13, 7)
]


def _reference_metrics(result) -> dict:
    """The metrics as metrics.compute computed them before the accumulator existed (numpy over
    the whole trajectory), kept here as an independent oracle for the keys a sweep stores."""
    t = result.t
    e1, e2 = result["e11"], result["e12"]
    u1, u2 = result["u1"], result["u2"]
    sc = result.scenario
    lo, hi = sc.plant.u_min, sc.plant.u_max
    window = (t >= sc.constraint.T_x) & (t < sc.constraint.T_y)
    final = t >= t[-1] - FINAL_WINDOW
    steady = t >= STEADY_FROM

    def integral(y, x):
        return float(np.trapezoid(y, x)) if x.size > 1 else 0.0

    def maxabs(v, mask):
        return float(np.abs(v[mask]).max())

    def settling(e):
        if result.status != "completed":
            return None
        above = np.flatnonzero(np.abs(e) >= SETTLING_BAND)
        if above.size == 0:
            return 0.0
        return None if above[-1] == t.size - 1 else float(t[above[-1] + 1])

    every = np.ones(t.size, dtype=bool)
    outside = (result["margin1"] <= 0) | (result["margin2"] <= 0)
    return {
        "max_abs_error": [maxabs(e1, every), maxabs(e2, every)],
        "max_abs_error_constrained": [maxabs(e1, window), maxabs(e2, window)] if window.any() else None,
        "rmse": [math.sqrt(np.mean(e1 ** 2)), math.sqrt(np.mean(e2 ** 2))],
        "final_max_abs_error": [maxabs(e1, final), maxabs(e2, final)],
        "saturation_fraction": [float(np.mean((u1 > hi[0]) | (u1 < lo[0]))), float(np.mean((u2 > hi[1]) | (u2 < lo[1])))],
        "max_abs_u": [maxabs(u1, every), maxabs(u2, every)],
        "control_energy": [integral(result["su1"] ** 2, t), integral(result["su2"] ** 2, t)],
        "iae": [integral(np.abs(e1), t), integral(np.abs(e2), t)],
        "ise": [integral(e1 ** 2, t), integral(e2 ** 2, t)],
        "itae": [integral(t * np.abs(e1), t), integral(t * np.abs(e2), t)],
        "iae_steady": ([integral(np.abs(e1[steady]), t[steady]), integral(np.abs(e2[steady]), t[steady])]
                       if steady.sum() > 1 else None),
        "settling_time": [settling(e1), settling(e2)],
        "violation_steps": int(outside.sum()) * sc.record_every + (result.status == "barrier_singular"),
        "total_variation_u": [float(np.abs(np.diff(result["su1"])).sum()), float(np.abs(np.diff(result["su2"])).sum())],
        "error_total_variation": [float(np.abs(np.diff(e1)).sum()), float(np.abs(np.diff(e2)).sum())],
    }


def _close(a, b, rtol):
    if isinstance(a, list) or isinstance(b, list):
        return a is not None and b is not None and len(a) == len(b) and all(_close(x, y, rtol) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or abs(a - b) <= rtol * max(abs(a), abs(b))
    return a == b


def _scenario(name, extra):
    return override(scenario.load(name), extra)


@pytest.fixture(scope="module")
def kept_runs():
    return [simulate(_scenario(n, x)) for n, x in CASES]


def test_cases_end_every_way(kept_runs):
    statuses = {r.status for r in kept_runs}
    assert statuses == {"completed", "barrier_singular", "out_of_range", "diverged"}
    met = {metrics.compute(r)["constraint_met"] for r in kept_runs}
    assert met == {True, False, None}
    assert any(r.status == "completed" and r.constraint_met is False for r in kept_runs)


def test_constraint_fields_agree_with_the_recorded_samples(kept_runs):
    """The kernels check the true constraint at every plant step of [T_x, T_y); the recorded
    samples (every record_every-th step) can only see less: never a larger violation, never an
    earlier first one, and a violation they see is one the fields report."""
    for r in kept_runs:
        m = metrics.compute(r)
        c = r.scenario.constraint
        win = (r.t >= c.T_x) & (r.t < c.T_y)
        for ax, name in enumerate(("e11", "e12")):
            z = r[name][win]
            v = np.maximum(z - r[f"Qf{ax + 1}"][win], -r[f"Qg{ax + 1}"][win] - z)
            if not win.any():
                continue
            assert m["worst_violation"][ax] >= max(0.0, float(v.max())) - 1e-15, (r.scenario.name, ax)
            if (v >= 0).any():
                assert m["constraint_met"] is False
                first = float(r.t[win][np.argmax(v >= 0)])
                assert r.window_first_violation[ax] is not None and r.window_first_violation[ax] <= first


def test_compute_equals_the_numpy_reference_bit_for_bit(kept_runs):
    for r in kept_runs:
        m = metrics.compute(r)
        ref = _reference_metrics(r)
        for key, value in ref.items():
            assert _close(m[key], value, rtol=0.0), (r.scenario.name, r.status, key, m[key], value)


@pytest.mark.parametrize("rows", [7, 2000])
def test_streamed_metrics_and_claims_equal_the_kept_ones(kept_runs, monkeypatch, rows):
    monkeypatch.setattr(simulate_module, "STREAM_ROWS", rows)  # 7: hundreds of chunks, odd boundaries
    for (name, extra), kept in zip(CASES, kept_runs):
        sc = _scenario(name, extra)
        acc = MetricsAccumulator(sc)
        streamed = simulate(sc, on_rows=acc)
        assert streamed.t.size == 0 and streamed.signals.shape[0] == 0  # nothing kept
        assert (streamed.status, streamed.event_time, streamed.end_time) == (kept.status, kept.event_time,
                                                                               kept.end_time)
        assert acc.n == kept.t.size
        m_kept, m_stream = metrics.compute(kept), acc.result(streamed)
        for key in m_kept:
            if key != "wall_time":
                assert _close(m_stream[key], m_kept[key], rtol=1e-12), (name, extra, key)
        full = rules.claims(kept)
        part = rules.basic_claims(streamed, m_stream)
        assert {k: full[k] for k in ("C1", "C2", "C3")} == part


@settings(max_examples=40)
@given(st.lists(st.integers(min_value=1, max_value=1200), min_size=0, max_size=8))
def test_any_split_into_chunks_gives_the_one_chunk_metrics(kept_runs, cuts):
    """Whatever the chunk boundaries, the accumulated metrics are the whole trajectory's."""
    r = kept_runs[3]  # sampled, noisy, 1201 samples
    n = r.t.size
    edges = sorted({0, n, *[c % (n + 1) for c in cuts]})
    acc = MetricsAccumulator(r.scenario, r.names)
    for a, b in zip(edges[:-1], edges[1:]):
        acc.update(r.t[a:b], r.signals[a:b])
    whole = metrics.compute(r)
    split = acc.result(r)
    for key in whole:
        assert _close(split[key], whole[key], rtol=1e-12), key


def _peak_bytes(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_streamed_memory_does_not_grow_with_the_run():
    base = scenario.load("case1_fair", ["record_every=1"])  # one row per step: 1000 rows per second
    short, long = (override(base, {"duration": d}) for d in (10.0, 40.0))
    simulate(override(base, {"duration": 0.1}))  # load the kernels first

    def streamed(sc):
        acc = MetricsAccumulator(sc)
        r = simulate(sc, on_rows=acc)
        assert acc.result(r)["status"] == "completed"

    kept_short, kept_long = _peak_bytes(lambda: simulate(short)), _peak_bytes(lambda: simulate(long))
    s_short, s_long = _peak_bytes(lambda: streamed(short)), _peak_bytes(lambda: streamed(long))
    assert kept_long > 3 * kept_short  # the measurement sees a trajectory grow
    assert s_long < 1.2 * s_short + 100_000, (s_short, s_long)
    assert s_long < kept_long / 5


def test_python_controller_streams_too(monkeypatch):
    monkeypatch.setattr(simulate_module, "STREAM_ROWS", 50)
    factory, _ = load_controller(f"{ROOT / 'examples' / 'pd_controller.py'}:PDController")
    sc = scenario.load("case1_fair", ["duration=3.0", "record_every=2"])
    kept = simulate(sc, controller=factory)
    acc = MetricsAccumulator(sc)
    streamed = simulate(sc, controller=factory, on_rows=acc)
    assert streamed.t.size == 0 and acc.n == kept.t.size > 100
    m_kept, m_stream = metrics.compute(kept), acc.result(streamed)
    for key in m_kept:
        if key != "wall_time":
            assert _close(m_stream[key], m_kept[key], rtol=1e-12), key
