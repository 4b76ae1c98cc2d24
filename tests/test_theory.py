"""Theorem 1's conditions (57) on a hand-checked example, Upsilon's soundness, the command."""

import json
import math

import numpy as np
import pytest

from heli2dof import load_scenario
from heli2dof.analysis.theory import TheoryError, analyse, check_scope, choose_xi, conditions, upsilon
from heli2dof.cli import main
from heli2dof.controllers.approximators import rbf_basis
from heli2dof.scenario.files import override

# A network whose bound is known by hand: two centres at -1 and +1 (times (1, ..., 1)) and
# iota^2 = 1, so h_q = exp(-||X - c_q||^2) and ||H||^2 <= 1 + exp(-64) (X on a centre), i.e. Upsilon = 1.
HAND = {"network.nodes": 2, "network.variance": 1.0, "network.sigma": 2.0, "network.gain": 15.0,
        "controller.k1": [2.0, 3.0], "controller.k2": [60.0, 70.0], "controller.tau": 0.02,
        "observer.M_D": [10.0, 8.0]}


def _hand(**changes):
    return override(load_scenario("case1"), {**HAND, **changes})


def test_upsilon_of_the_hand_network_is_one():
    ups = upsilon(_hand())
    assert 1.0 <= ups <= 1.0 + 1e-3  # rigorous upper bound, within L step / 2 of the supremum


def test_conditions_by_hand():
    sc = _hand()
    ups = upsilon(sc)
    xi, joint, _ = choose_xi(sc, ups)
    # (c) Xi > 1/2, (d) Xi < (2*8 - 1)/1 = 15; a's W and D terms 15 (2 - 1/Xi) and 15 - Xi are equal where
    # Xi^2 + 15 Xi - 15 = 0: Xi = (-15 + sqrt(285)) / 2 = 0.94095
    assert joint
    assert xi == pytest.approx((-15 + math.sqrt(285)) / 2, abs=2e-3)
    c = {r["name"]: r for r in conditions(sc, xi, ups)}
    assert c["(a) e1"]["required"] == 0 and c["(a) e1"]["actual"] == 2 and c["(a) e1"]["holds"]
    assert c["(b) e2"]["required"] == pytest.approx(25.5) and c["(b) e2"]["actual"] == 60  # (1/0.02 + 1)/2
    assert c["(c) W"]["required"] == pytest.approx(1 / 0.94095, rel=3e-3) and c["(c) W"]["actual"] == 2
    assert c["(d) D"]["required"] == pytest.approx((1 + 0.94095) / 2, rel=2e-3) and c["(d) D"]["actual"] == 8
    assert c["(e) rho"]["required"] == 1 and c["(e) rho"]["actual"] == pytest.approx(50)
    assert all(r["holds"] for r in c.values())
    j = analyse(sc, run=False)
    assert j["guaranteed"] is True
    assert min(j["rates_of_a"].values()) == pytest.approx(4.0)  # 2 lambda_min(k1) is the smallest term


def test_each_condition_can_fail():
    j = analyse(_hand(**{"controller.k2": [25.0, 70.0]}), run=False)  # 25 < 25.5
    assert not j["guaranteed"] and [c["name"] for c in j["conditions"] if not c["holds"]] == ["(b) e2"]
    j = analyse(_hand(**{"controller.tau": 2.0, "controller.k2": [1.0, 1.0]}), run=False)  # 1/tau = 0.5 < 1
    # (b) needs k2 > (0.5 + 1)/2 = 0.75: holds with 1; (e) fails
    assert [c["name"] for c in j["conditions"] if not c["holds"]] == ["(e) rho"]
    # M_D = 0.7: (d) needs Xi < (1.4 - 1)/1 = 0.4 but (c) needs Xi > 0.5: no Xi; Xi = 1/sigma_W = 0.5
    sc = _hand(**{"observer.M_D": [0.7, 8.0]})
    xi, joint, how = choose_xi(sc, upsilon(sc))
    assert not joint and xi == 0.5 and "no Xi" in how
    c = {r["name"]: r for r in conditions(sc, xi, upsilon(sc))}
    assert not c["(c) W"]["holds"] and not c["(d) D"]["holds"]
    assert c["(d) D"]["required"] == pytest.approx(0.75, abs=1e-3)


def test_upsilon_bounds_the_paper_network():
    sc = load_scenario("case1")
    ups = upsilon(sc)
    centres = sc.network.centres()
    h = np.empty(centres.shape[0])
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(3000):
        x = rng.uniform(-1, 1) * np.ones(8) + rng.normal(0, 0.05, 8) * rng.random()
        rbf_basis(x, centres, sc.network.variance, h)
        worst = max(worst, float(np.linalg.norm(h)))
    assert worst <= ups <= worst * 1.01  # sound, and tight (the supremum lies on the diagonal)


def test_paper_cases_table():
    # case 1: k2 = 15 < (1/0.01 + 1)/2 = 50.5; case 2: 60 > 50.5; case 3: 50 < 50.5
    assert [analyse(load_scenario(n), run=False)["guaranteed"] for n in ("case1", "case2", "case3")] == \
        [False, True, False]


def test_scope_refuses_other_laws():
    with pytest.raises(TheoryError, match="paper's law"):
        check_scope(override(load_scenario("case1"), {"controller.law": "pid"}))
    with pytest.raises(TheoryError, match="barrier"):
        check_scope(override(load_scenario("case1"), {"controller.barrier": "none"}))


def test_bounds_on_a_short_run():
    sc = override(load_scenario("case2_fair"), {"duration": 1.0})
    j = analyse(sc)
    b = j["bounds"]
    assert j["guaranteed"] and b is not None
    assert b["N"] == pytest.approx(2 * (b["V3_0"] + b["C"] / b["a"]))
    assert b["sets"]["e1"]["radius"] == pytest.approx(math.sqrt(b["N"]))
    assert b["sets"]["W"]["radius"] == pytest.approx(math.sqrt(b["N"] * 15.0))  # lambda_min(Lambda_W^-1) = 1/15
    assert all(s["inside"] for s in b["sets"].values())


def test_cli_theory(tmp_path, capsys):
    assert main(["theory", "case1", "--no-run", "--out", str(tmp_path)]) == 0
    j = json.loads((tmp_path / "theory.json").read_text())
    assert j["guaranteed"] is False and j["bounds"] is None
    assert {"name", "required", "actual", "holds"} <= set(j["conditions"][0])
    assert main(["theory", "case1", "--no-run", "--set", "controller.law=lqr", "--out", str(tmp_path)]) == 2
    assert "paper's law" in capsys.readouterr().err
    assert main(["theory", "no_such_scenario", "--no-run"]) == 2
