"""Paired tests (exact McNemar, Wilcoxon signed-rank) against hand-computed cases."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from heli2dof.analysis.paired import (
    describe_mcnemar, describe_wilcoxon, mcnemar_exact, wilcoxon_signed_rank,
)


def test_mcnemar_five_nil_on_discordant_draws_gives_p_0_0625():
    # 95 draws where both succeed, 5 where only B succeeds: P = 2 * (1/2)^5 = 1/16
    a = [True] * 95 + [False] * 5
    b = [True] * 100
    r = mcnemar_exact(a, b)
    assert (r["n"], r["both_succeed"], r["a_only"], r["b_only"], r["n_discordant"]) == (100, 95, 0, 5, 5)
    assert r["p_value"] == pytest.approx(0.0625, abs=1e-12)
    assert r["better"] == "b"
    assert "loses 0-5" in describe_mcnemar(r, "proposed", "pid")
    assert "p = 0.0625" in describe_mcnemar(r, "proposed", "pid")


def test_mcnemar_one_four_gives_twice_the_lower_tail():
    # P(X <= 1 | n=5, 1/2) = (1 + 5) / 32; two-sided 12/32
    a = [True, False, False, False, False, True, False]
    b = [False, True, True, True, True, True, False]
    r = mcnemar_exact(a, b)
    assert (r["a_only"], r["b_only"], r["both_succeed"], r["both_fail"]) == (1, 4, 1, 1)
    assert r["p_value"] == pytest.approx(12 / 32, abs=1e-12)


def test_mcnemar_counts_only_discordant_pairs_and_drops_undecided():
    r = mcnemar_exact([True, None, False, True], [True, True, False, None])
    assert (r["n"], r["n_undecided"], r["n_discordant"]) == (2, 2, 0)
    assert r["p_value"] == 1.0 and r["better"] is None


@given(st.lists(st.tuples(st.booleans(), st.booleans()), min_size=1, max_size=40))
def test_mcnemar_is_symmetric_and_a_probability(pairs):
    a = [x for x, _ in pairs]
    b = [y for _, y in pairs]
    r, s = mcnemar_exact(a, b), mcnemar_exact(b, a)
    assert 0.0 < r["p_value"] <= 1.0
    assert r["p_value"] == pytest.approx(s["p_value"])
    assert (r["a_only"], r["b_only"]) == (s["b_only"], s["a_only"])
    assert r["both_succeed"] + r["both_fail"] + r["n_discordant"] == r["n"] == len(pairs)


def test_wilcoxon_all_differences_one_sign_gives_exact_two_over_two_to_the_n():
    # d = a - b = 1..5, all positive: W- = 0, exact two-sided p = 2 / 2^5
    r = wilcoxon_signed_rank([2, 3, 4, 5, 6], [1, 1, 1, 1, 1])
    assert r["n"] == 5 and r["b_lower"] == 5 and r["a_lower"] == 0
    assert r["statistic"] == 0.0
    assert r["p_value"] == pytest.approx(0.0625, abs=1e-12)
    assert r["median_difference"] == 3.0 and r["better"] == "b"


def test_wilcoxon_one_small_negative_difference():
    # d = -1, 2, 3, 4, 5: W- = 1; P(W <= 1) = 2/32 (the empty set and {1}); two-sided 4/32
    r = wilcoxon_signed_rank([0, 3, 4, 5, 6], [1, 1, 1, 1, 1])
    assert r["statistic"] == 1.0
    assert r["p_value"] == pytest.approx(0.125, abs=1e-12)
    assert r["a_lower"] == 1 and r["b_lower"] == 4


def test_wilcoxon_drops_missing_and_zero_pairs():
    r = wilcoxon_signed_rank([1.0, None, math.nan, 2.0, 5.0], [1.0, 2.0, 3.0, 1.0, 1.0])
    assert r["n"] == 3 and r["n_dropped"] == 2 and r["n_zero"] == 1
    assert "2 draws without a score" in describe_wilcoxon(r, "a", "b")


def test_wilcoxon_no_difference_is_no_evidence():
    r = wilcoxon_signed_rank([1.0, 2.0], [1.0, 2.0])
    assert r["p_value"] == 1.0 and r["statistic"] is None and r["better"] is None


def test_unequal_lengths_are_refused():
    with pytest.raises(ValueError):
        mcnemar_exact([True], [True, False])
    with pytest.raises(ValueError):
        wilcoxon_signed_rank([1.0], [1.0, 2.0])
