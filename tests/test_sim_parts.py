"""How the simulator's parts meet: typed errors between the law and the driver, and the
period-at-a-time driver built from the shared parts, not from the whole-run one."""

import ast
from pathlib import Path

import numpy as np
import pytest

from heli2dof import load_scenario
from heli2dof.errors import BarrierDomainError, InfeasibleInitialCondition, RequestError
from heli2dof.layout import C_T
from heli2dof.sim.compose import compose, initial_plant, initial_state

SIM = Path(__file__).resolve().parents[1] / "src" / "heli2dof" / "sim"


def _start_outside(axis: str):
    # case 1: x_d(0) = [0.3, -1.0], bounds about 0.08 rad active from t = 0 for the ATVBLF
    x1 = "[0.6, -1.0]" if axis == "pitch" else "[0.3, -0.7]"
    sc = load_scenario("case1", ['controller.barrier="atvblf"', f"initial.x1={x1}", "duration=0.1"])
    loop = compose(sc)
    ctx0, _ = loop.context(0.0, initial_plant(sc))
    return sc, loop, ctx0


@pytest.mark.parametrize("axis", ["pitch", "yaw"])
def test_a_barrier_law_asked_to_start_outside_its_domain_raises_barrier_domain_error(axis):
    sc, loop, ctx0 = _start_outside(axis)
    ctx0[C_T] = 0.0
    with pytest.raises(BarrierDomainError) as info:
        loop.spec.initial_state(sc, ctx0, loop.p)
    err = info.value
    assert err.axis == axis and err.time == 0.0 and err.amount > 0.0
    assert not isinstance(err, ValueError)  # recognised by its type, not by the shape of its args


@pytest.mark.parametrize("axis", ["pitch", "yaw"])
def test_the_driver_turns_a_barrier_domain_error_at_t0_into_an_infeasible_start_naming_the_axis(axis):
    sc, _, _ = _start_outside(axis)
    with pytest.raises(InfeasibleInitialCondition, match=f"initial {axis} error"):
        initial_state(sc)


def test_composing_something_that_is_not_a_scenario_is_a_request_error():
    with pytest.raises(RequestError, match="expected a heli2dof.Scenario"):
        compose({"name": "case1"})


def _imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):  # every import, also those inside functions
        if isinstance(node, ast.ImportFrom):
            names.add("." * node.level + (node.module or ""))
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_the_stepper_and_the_shared_parts_do_not_import_the_whole_run_driver():
    for name in ("stepper.py", "compose.py", "outcome.py", "loop.py"):
        imported = _imported_modules(SIM / name)
        assert not {".simulate", "heli2dof.sim.simulate", "..sim.simulate"} & imported, name


def test_simulate_re_exports_the_names_it_had():
    from heli2dof.sim import outcome, simulate

    assert simulate.SimulationResult is outcome.SimulationResult
    assert simulate.compose is compose and simulate.initial_state is initial_state
    assert simulate.STATUSES == outcome.STATUSES and simulate.STREAM_ROWS == outcome.STREAM_ROWS
    assert np.array_equal(simulate.initial_plant(load_scenario("case1")), initial_plant(load_scenario("case1")))


def test_the_stepper_passes_python_period_its_arguments_in_their_order():
    import inspect

    from heli2dof.sim.loop import python_period
    from heli2dof.sim.stepper import PERIOD_ARGS

    assert PERIOD_ARGS == tuple(inspect.signature(python_period.py_func).parameters)
