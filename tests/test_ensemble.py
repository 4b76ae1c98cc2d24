"""The lane-batched loop (heli2dof.sim.ensemble) gives every run exactly what the one-run loop gives.

Bit for bit: the batched loop calls the one-run loop's own functions in the same order for every
run, so statuses, event steps and amounts, every recorded row and the constraint's accumulator are
compared with ``==``, not a tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from heli2dof import load_scenario, simulate
from heli2dof.errors import InfeasibleInitialCondition, RequestError
from heli2dof.scenario.files import override
from heli2dof.sim.ensemble import batch_key, batchable, simulate_batch
from heli2dof.sim.metrics import MetricsAccumulator

#: Structures of every compiled law and the paper's variants (name, overrides).
STRUCTURES = [
    ("proposed", {}),
    ("applied", {"controller.do_input": "applied"}),
    ("fls", {"controller.basis": "fls", "network.nodes": 256}),
    ("atvblf", {"controller.barrier": "atvblf", "base": "case3"}),
    ("no_barrier", {"controller.barrier": "none"}),
    ("no_observer", {"controller.observer": False}),
    ("no_network", {"controller.network": False}),
    ("pid", {"controller.law": "pid"}),
    ("lqr", {"controller.law": "lqr"}),
    ("smc", {"controller.law": "smc"}),
]
SAMPLED = {"loop.mode": "sampled", "loop.rate": 500.0, "sensor.noise_std": [0.002, 0.002]}


def _runs(structure: dict, n: int, base: str = "case1", duration: float = 1.0, seed: int = 0) -> list:
    """``n`` runs of one structure with different plants, starts, disturbance phases and seeds."""
    rng = np.random.default_rng(seed)
    structure = dict(structure)
    base = structure.pop("base", base)
    out = []
    for k in range(n):
        over = {"duration": duration, "record_every": 5, "seed": k, **structure,
                "plant.uncertainty.T_pp": float(rng.uniform(-0.2, 0.2)),
                "plant.uncertainty.L_ff": float(rng.uniform(-0.2, 0.2)),
                "disturbance.phase": float(rng.uniform(0, 6.28)),
                "initial.x1": [float(0.35 + rng.uniform(-0.005, 0.005)), float(0.07 + rng.uniform(-0.005, 0.005))]}
        out.append(override(load_scenario(base), over))
    return out


def _assert_same(batched, alone) -> None:
    assert batched.status == alone.status
    assert batched.event_time == alone.event_time
    assert batched.event_axis == alone.event_axis
    assert batched.event_amount == alone.event_amount
    assert batched.names == alone.names
    assert batched.signals.shape == alone.signals.shape
    assert np.array_equal(batched.signals, alone.signals)
    assert np.array_equal(batched.t, alone.t)
    assert batched.window_violation == alone.window_violation
    assert batched.window_first_violation == alone.window_first_violation
    assert batched.worst_tube_violation == alone.worst_tube_violation
    assert batched.constraint_met == alone.constraint_met


@pytest.mark.parametrize("name,structure", STRUCTURES, ids=[s[0] for s in STRUCTURES])
def test_batched_continuous_runs_equal_the_one_run_loop_bit_for_bit(name, structure):
    runs = _runs(structure, 5)
    assert len({batch_key(sc) for sc in runs}) == 1 and all(batchable(sc) for sc in runs)
    for batched, sc in zip(simulate_batch(runs, lanes=4), runs):  # 4 + 1: a full and a partial batch
        _assert_same(batched, simulate(sc))


@pytest.mark.parametrize("name,structure", STRUCTURES[:1] + STRUCTURES[7:8],
                         ids=[s[0] for s in STRUCTURES[:1] + STRUCTURES[7:8]])
def test_batched_sampled_runs_equal_the_one_run_loop_bit_for_bit(name, structure):
    runs = _runs({**structure, **SAMPLED}, 3)
    for batched, sc in zip(simulate_batch(runs), runs):
        _assert_same(batched, simulate(sc))


def test_runs_whose_basis_needs_the_direct_form_equal_the_one_run_loop_bit_for_bit():
    """The batched network computes h_q by the diagonal recurrence for every run and then redoes the
    block of runs (four, :data:`heli2dof.controllers.lanes.NODE_BLOCK`) of a run whose exponents
    leave the recurrence's range (``BW_DIRECT``): here runs 1 and 3, whose network.variance of 0.01
    puts exp(E_0) below exp(-600) from t = 0 while the nodes nearest X keep h_q near exp(-15): the
    recurrence would give 0 for them), in one block with runs 0 and 2, which keep it and are redone
    with them, and run 4 in a block of its own."""
    runs = _runs({"controller.do_input": "applied"}, 5, base="case3", duration=0.5)
    runs = [override(sc, {"network.variance": 0.01}) if k in (1, 3) else sc for k, sc in enumerate(runs)]
    for k, (batched, sc) in enumerate(zip(simulate_batch(runs), runs)):
        alone = simulate(sc)
        _assert_same(batched, alone)
        x0 = [alone.signals[0, alone.names.index(n)] for n in
              ("theta", "psi", "theta_dot", "psi_dot", "theta_d", "psi_d", "theta_d_dot", "psi_d_dot")]
        e0 = -sum((x - sc.network.centre_min) ** 2 for x in x0) / sc.network.variance
        assert (e0 < -600.0) == (k in (1, 3)), (k, e0)


#: Per-run reference and constraint changes: a batch with them computes each run's time terms
#: itself (the observation's shared path does not apply).
OWN_TIME_TERMS = [{}, {"reference.amplitude": 0.45}, {"constraint.T_x": 0.4, "constraint.T_y": 0.8},
                  {"constraint.mu_1": 0.5, "reference.offset": 0.25}, {"constraint.order": 3.0}]


@pytest.mark.parametrize("mode", [{}, SAMPLED], ids=["continuous", "sampled"])
def test_runs_with_their_own_reference_and_constraint_equal_the_one_run_loop_bit_for_bit(mode):
    """The lane loops compute the reference, time shift and bounds once for a batch whose runs all
    share them (as in a sweep over the plant), else for each run; both equal the run alone."""
    from heli2dof.sim.ensemble import _stacked_model
    from heli2dof.sim.compose import compose
    from heli2dof.sim.ensemble_loop import _shared_time_terms

    shared = _runs(mode, 4, duration=1.2)
    own = [override(sc, over) for sc, over in zip(_runs(mode, 5, duration=1.2, seed=1), OWN_TIME_TERMS)]
    assert _shared_time_terms(_stacked_model([compose(sc) for sc in shared])[0], 4)
    for k in range(1, 5):  # a run with its own terms in a batch of otherwise equal ones
        assert not _shared_time_terms(_stacked_model([compose(sc) for sc in own[:1] * k + own[k:k + 1]])[0], k + 1)
    for runs in (shared, own):
        for batched, sc in zip(simulate_batch(runs), runs):
            _assert_same(batched, simulate(sc))


def test_time_terms_are_shared_only_between_equal_columns():
    from heli2dof.sim.ensemble_loop import _same_columns

    a = np.tile(np.arange(5.0)[:, None], (1, 16))
    assert _same_columns(a, 16) and _same_columns(a, 1)
    b = a.copy()
    b[3, 7] = np.nextafter(3.0, 4.0)
    assert not _same_columns(b, 16) and _same_columns(b, 7)  # only the first n columns count
    b[3, 7], b[2, 0] = 3.0, np.nan
    assert not _same_columns(b, 16) and not _same_columns(b, 2)  # NaN equals nothing, itself included


@pytest.mark.parametrize("mode", [{}, SAMPLED], ids=["continuous", "sampled"])
def test_runs_that_diverge_at_different_steps_leave_the_others_unchanged(mode):
    """Non-finite values at the start (W0), after one step (the network's gain) and a few steps in
    (k1; in the sampled loop at the same period as the gain) stop those runs as diverged at the
    step they do alone; the others run on as alone."""
    blow_ups = [{}, {"controller.k1": [1e300, 1e300]}, {}, {"network.gain": 1e300}, {"network.W0": 1e300}, {}]
    runs = [override(sc, over) for sc, over in zip(_runs(mode, len(blow_ups), duration=0.6), blow_ups)]
    results = simulate_batch(runs, lanes=4)
    assert [res.status for res in results] == ["completed", "diverged", "completed", "diverged", "diverged",
                                               "completed"]
    assert len({res.event_time for res in results if res.status == "diverged"}) >= 2  # 3 continuous, 2 sampled
    for sc, res in zip(runs, results):
        _assert_same(res, simulate(sc))


def test_streamed_batched_runs_give_the_same_metrics_as_alone():
    runs = _runs({}, 3, duration=2.0)
    accs = [MetricsAccumulator(sc) for sc in runs]
    results = simulate_batch(runs, on_rows=accs)
    for sc, acc, res in zip(runs, accs, results):
        alone_acc = MetricsAccumulator(sc)
        alone = simulate(sc, on_rows=alone_acc)
        assert res.signals.shape[0] == 0
        assert acc.result(res) | {"wall_time": 0} == alone_acc.result(alone) | {"wall_time": 0}


@settings(max_examples=16, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 6), ranges=st.lists(st.floats(0.36, 0.9), min_size=6, max_size=6),
       tight=st.lists(st.booleans(), min_size=6, max_size=6), sampled=st.booleans())
def test_runs_that_stop_at_different_times_leave_the_others_unchanged(n, ranges, tight, sampled):
    """Some runs leave a narrowed pitch range (out_of_range) or a tightened constraint
    (barrier_singular) at different times, in either loop mode; every run, stopped or not, is as
    alone (the tube and window violations of the stopping step included)."""
    runs = []
    for k in range(n):
        over = {"plant.pitch_range": [-1.5, ranges[k]]} | (SAMPLED if sampled else {})
        if tight[k]:
            over |= {"constraint.T_x": 0.6, "constraint.T_y": 1.4, "constraint.Qf_a": [0.03, 0.03],
                     "constraint.Qf_b": [0.01, 0.01], "constraint.Qg_a": [0.03, 0.03], "constraint.Qg_b": [0.01, 0.01]}
        runs.append(override(_runs({}, 1, duration=1.5, seed=k)[0], over))
    if len({batch_key(sc) for sc in runs}) != 1:
        return
    results = simulate_batch(runs, lanes=4, errors="return")
    for sc, res in zip(runs, results):
        try:
            alone = simulate(sc)
        except InfeasibleInitialCondition as exc:
            assert isinstance(res, InfeasibleInitialCondition) and str(res) == str(exc)
            continue
        _assert_same(res, alone)


def test_a_run_that_cannot_start_is_returned_in_its_place_and_the_others_run():
    runs = _runs({}, 3, base="case3")
    runs[1] = override(runs[1], {"initial.x1": [0.6, 0.07]})  # omega = 1: outside the barrier's domain at t = 0
    with pytest.raises(InfeasibleInitialCondition):
        simulate_batch(runs)
    results = simulate_batch(runs, errors="return")
    assert isinstance(results[1], InfeasibleInitialCondition)
    for k in (0, 2):
        _assert_same(results[k], simulate(runs[k]))


def test_mixed_structures_and_python_controllers_each_take_their_path():
    runs = _runs({}, 2) + _runs({"controller.law": "pid"}, 2) + _runs({"controller.law": "mpc", **SAMPLED}, 1,
                                                                      duration=0.2)
    assert [batchable(sc) for sc in runs] == [True, True, True, True, False]
    results = simulate_batch(runs)
    for sc, res in zip(runs[:4], results[:4]):
        _assert_same(res, simulate(sc))
    assert results[4].status == simulate(runs[4]).status


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "8"])
def test_a_bad_lane_count_is_refused_by_name(bad):
    with pytest.raises(RequestError, match="lanes"):
        simulate_batch(_runs({}, 1), lanes=bad)


def test_on_rows_of_the_wrong_length_is_refused():
    with pytest.raises(RequestError, match="on_rows"):
        simulate_batch(_runs({}, 2), on_rows=[None])


@given(st.integers(1, 16), st.lists(st.tuples(st.integers(0, 6), st.integers(0, 15),
                                              st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -5e-324, -0.0])),
                                    max_size=6))
@settings(max_examples=200, deadline=None)
def test_the_finite_column_flags_are_numpys_isfinite_over_each_column(n, spots):
    from heli2dof.sim.ensemble_loop import _finite_columns

    a = np.random.default_rng(n).standard_normal((7, 16))
    for j, r, v in spots:
        a[j, r] = v
    flag = np.full(16, 7, dtype=np.int64)
    _finite_columns(a, flag, n)
    assert flag[:n].tolist() == np.isfinite(a[:, :n]).all(axis=0).astype(int).tolist()
    assert (flag[n:] == 7).all()  # columns past n are not touched

