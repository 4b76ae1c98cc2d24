"""The named layouts of the arrays shared by the loop, the laws, the stepper and the environment.

Every slot is named once, in :mod:`heli2dof.layout`; no other module indexes those arrays with
a literal number, and the vectors the scenario builds have the lengths the layouts say.
"""

import ast
from pathlib import Path

import numpy as np
import pytest

from heli2dof import layout as L
from heli2dof import load_scenario

SRC = Path(__file__).resolve().parents[1] / "src" / "heli2dof"

#: The shared arrays, by the names the code gives them (a variable or an attribute of that name).
SHARED = {
    "ctx", "ctx0", "ctx_t", "sig", "row", "hold", "xp", "xw", "xm", "dxp", "xc", "dxc", "env", "con", "ap", "sp",
    "ss", "ws", "acc", "meas", "x_in", "gains", "_args", "plant_true",
}


def _numbers(node: ast.AST):
    """The int literals in an index expression, not counting those of a nested subscript (checked on its own:
    ``ws[b:b + rec.shape[1]]`` indexes ``ws`` by no literal)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, int) and not isinstance(node.value, bool):
        yield node
    for child in ast.iter_child_nodes(node):
        if not isinstance(child, ast.Subscript):
            yield from _numbers(child)


def literal_indices(source: str) -> list[str]:
    """``line: expression`` of each subscript of a shared array by an index holding a literal number."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Subscript):
            continue
        v = node.value
        name = v.id if isinstance(v, ast.Name) else v.attr if isinstance(v, ast.Attribute) else None
        if name in SHARED and any(True for _ in _numbers(node.slice)):
            found.append(f"{node.lineno}: {ast.unparse(node)}")
    return found


def test_no_module_but_the_layout_indexes_a_shared_array_by_a_literal():
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        if path.name == "layout.py" and path.parent == SRC:
            continue
        offenders += [f"{path.relative_to(SRC)}:{hit}" for hit in literal_indices(path.read_text())]
    assert not offenders, "name the slot in heli2dof/layout.py:\n" + "\n".join(offenders)


@pytest.mark.parametrize("snippet", ["ctx0[1:5] = meas", "hold[2 + n_sig] = 0.0", "self._args[7] = end",
                                     "x = con[0]", "v = ws[b:b + 2 * n]", "xp[4:6] = lag"])
def test_the_scan_finds_a_literal_index(snippet):
    assert literal_indices(snippet)


@pytest.mark.parametrize("snippet", ["ctx[CTX_MEAS] = meas", "hold[H_OWN + n_sig] = 0.0", "v = ws[b:b + rec.shape[1]]",
                                     "q = other[0]"])
def test_the_scan_passes_named_slots(snippet):
    assert not literal_indices(snippet)


def test_blocks_copied_whole_are_consecutive_and_in_the_same_order():
    # ctx[CTX_MEAS] = meas and the held measurement copy the four entries as one block
    assert [L.C_THETA, L.C_PSI, L.C_THETA_DOT, L.C_PSI_DOT] == list(range(L.CTX_MEAS.start, L.CTX_MEAS.stop))
    assert [L.MEAS_Y1, L.MEAS_Y2, L.MEAS_Y1_DOT, L.MEAS_Y2_DOT] == list(range(L.N_MEAS))
    assert len(L.LOOP_SIGNALS) == L.N_LOOP == L.O_Y2_DOT + 1
    assert L.N_HOLD_FIXED == L.H_OWN + L.N_MEAS
    assert L.W_FIXED == L.W_MEAS + L.N_MEAS and L.W_MEAS == L.W_XT + L.N_PLANT_STATE


def test_the_vectors_a_scenario_builds_have_the_layouts_lengths():
    from heli2dof.sim.compose import compose

    for law in ("backstepping", "pid", "lqr", "smc"):
        sc = load_scenario("case1", [f'controller.law="{law}"', "duration=0.01"])
        loop = compose(sc)
        assert loop.env.shape == (L.N_ENV_PARAMS,)
        assert loop.con.shape == (L.N_CON_PARAMS,)
        assert loop.ref.shape == (L.N_REF_PARAMS,)
        assert loop.plant_true.shape == (L.N_PLANT_PARAMS,)
        assert loop.ap.shape == (L.N_AP,)
        assert loop.sp.shape == (L.N_SP,)
        if law == "backstepping":
            assert loop.p.shape == (L.P_CENTRES + sc.network.nodes * L.NET_DIM,)
        else:
            assert loop.p.shape == (L.LP_PLANT + L.N_PLANT_PARAMS,)
    assert loop.env[L.ENV_UMAX1] == sc.plant.u_max[0] and loop.env[L.ENV_YAW_MIN] == sc.plant.yaw_range[0]


def test_the_old_homes_of_the_layouts_re_export_the_same_slots():
    from heli2dof.components import actuator, sensor
    from heli2dof.controllers import backstepping, base
    from heli2dof.model import plant, time_shift
    from heli2dof.sim import loop

    assert (loop.O_E11, loop.ENV_UMAX1, loop.ACC_WINDOW, loop.N_LOOP, loop.W_FIXED) == (
        L.O_E11, L.ENV_UMAX1, L.ACC_WINDOW, L.N_LOOP, L.W_FIXED)
    assert loop.LOOP_SIGNALS is L.LOOP_SIGNALS
    assert (base.C_THETA, base.S_OWN, base.N_CTX) == (L.C_THETA, L.S_OWN, L.N_CTX)
    assert (backstepping.P_CENTRES, backstepping.XC_W, backstepping.G_E22) == (L.P_CENTRES, L.XC_W, L.G_E22)
    assert (time_shift.CON_FREQ, plant.LDD, actuator.A_DAC2, sensor.SS_RING) == (
        L.CON_FREQ, L.LDD, L.A_DAC2, L.SS_RING)


def test_the_sensor_state_starts_in_its_named_slots():
    from heli2dof.components.sensor import initial_state

    sp = np.zeros(L.N_SP)
    sp[L.SP_DELAY] = 1.0
    ss = initial_state(sp, np.array([0.1, 0.2, 0.3, 0.4, 0.0, 0.0]))
    assert ss[[L.SS_F1, L.SS_F1_RATE, L.SS_F2, L.SS_F2_RATE]].tolist() == [0.1, 0.3, 0.2, 0.4]
    assert ss[L.SS_RINGS].tolist() == [0.1, 0.2, 0.3, 0.4] * 2
