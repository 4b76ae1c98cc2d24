"""Paired tests for two controllers run on the same draws.

When two controllers run on the same Monte Carlo draws (the same plant, start and
disturbance per draw), their results are paired, and comparing two success rates or two
overlapping intervals throws the pairing away. The two tests here use it:

- :func:`mcnemar_exact` on success/failure: only the discordant draws (one controller
  succeeds, the other fails) carry information; under the null hypothesis that neither
  controller is more likely to be the one that succeeds, the number of draws won by the
  first is Binomial(n_discordant, 1/2) (exact McNemar test, ``scipy.stats.binomtest``).
- :func:`wilcoxon_signed_rank` on a continuous score (IAE, worst violation): the signed
  ranks of the per-draw differences (``scipy.stats.wilcoxon``, exact distribution for
  small samples without ties, normal approximation otherwise; scipy decides).

Both return a plain dict with the sample sizes, so a report can print what was tested
("the proposed controller loses 5-0 on discordant draws, p = 0.0625") rather than a bare p.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["mcnemar_exact", "wilcoxon_signed_rank", "describe_mcnemar", "describe_wilcoxon"]


def _as_bool_pairs(a: Sequence, b: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """Two equal-length boolean vectors; a ``None`` (undecided draw) in either drops the pair."""
    if len(a) != len(b):
        raise ValueError(f"paired samples must have equal length, got {len(a)} and {len(b)}")
    keep = [(x is not None and y is not None) for x, y in zip(a, b)]
    aa = np.array([bool(x) for x, k in zip(a, keep) if k], dtype=bool)
    bb = np.array([bool(y) for y, k in zip(b, keep) if k], dtype=bool)
    return aa, bb


def mcnemar_exact(success_a: Sequence, success_b: Sequence) -> dict:
    """Exact McNemar test of two paired success/failure samples.

    Parameters
    ----------
    success_a, success_b : sequence of bool or None
        Per-draw success of controller A and controller B on the same draws. A draw where
        either is ``None`` (undecided) is left out and counted in ``n_undecided``.

    Returns
    -------
    dict
        ``n`` (decided pairs), ``n_undecided``, ``both_succeed``, ``both_fail``,
        ``a_only`` (A succeeds, B fails), ``b_only``, ``n_discordant`` (``a_only + b_only``),
        ``p_value`` (two-sided, ``binomtest(a_only, n_discordant, 0.5)``; 1.0 when there is
        no discordant pair: no evidence either way), ``better`` (``"a"``, ``"b"`` or
        ``None`` for a tie in the discordant counts) and ``test`` (``"exact McNemar"``).
    """
    from scipy.stats import binomtest

    aa, bb = _as_bool_pairs(success_a, success_b)
    a_only = int(np.sum(aa & ~bb))
    b_only = int(np.sum(~aa & bb))
    nd = a_only + b_only
    p = 1.0 if nd == 0 else float(binomtest(a_only, nd, 0.5, alternative="two-sided").pvalue)
    better = None if a_only == b_only else ("a" if a_only > b_only else "b")
    return {
        "test": "exact McNemar",
        "n": int(aa.size),
        "n_undecided": int(len(success_a) - aa.size),
        "both_succeed": int(np.sum(aa & bb)),
        "both_fail": int(np.sum(~aa & ~bb)),
        "a_only": a_only,
        "b_only": b_only,
        "n_discordant": nd,
        "p_value": min(1.0, p),
        "better": better,
    }


def wilcoxon_signed_rank(score_a: Sequence, score_b: Sequence) -> dict:
    """Wilcoxon signed-rank test of two paired continuous scores (lower is better).

    Parameters
    ----------
    score_a, score_b : sequence of float or None
        Per-draw score (for example IAE) of controller A and B on the same draws. A pair
        with a ``None`` or non-finite value in either is left out (``n_dropped``): a run
        that stopped early has no score comparable with a completed one.

    Returns
    -------
    dict
        ``n`` (pairs used), ``n_dropped``, ``n_zero`` (pairs with equal scores, dropped by
        the test's ``zero_method="wilcox"``), ``a_lower`` / ``b_lower`` (draws where A / B
        scored lower), ``median_difference`` (median of ``a - b``; ``None`` without pairs),
        ``statistic`` and ``p_value`` (two-sided; ``None`` and 1.0 when fewer than one
        non-zero difference), ``better`` (``"a"``, ``"b"`` or ``None``: the side with the
        lower median difference, ``None`` when the median difference is 0) and ``test``.
    """
    from scipy.stats import wilcoxon

    if len(score_a) != len(score_b):
        raise ValueError(
            f"paired samples must have equal length, got {len(score_a)} and {len(score_b)}"
        )

    def ok(v) -> bool:
        return v is not None and math.isfinite(float(v))

    pairs = [(float(x), float(y)) for x, y in zip(score_a, score_b) if ok(x) and ok(y)]
    d = np.array([x - y for x, y in pairs], dtype=float)
    nz = d[d != 0.0]
    out = {
        "test": "Wilcoxon signed-rank",
        "n": int(d.size),
        "n_dropped": int(len(score_a) - d.size),
        "n_zero": int(d.size - nz.size),
        "a_lower": int(np.sum(d < 0)),
        "b_lower": int(np.sum(d > 0)),
        "median_difference": float(np.median(d)) if d.size else None,
        "statistic": None,
        "p_value": 1.0,
        "better": None,
    }
    if nz.size >= 1:
        res = wilcoxon(nz, zero_method="wilcox", alternative="two-sided")
        out["statistic"] = float(res.statistic)
        out["p_value"] = float(min(1.0, res.pvalue))
    med = out["median_difference"]
    if med is not None and med != 0.0:
        out["better"] = "a" if med < 0 else "b"
    return out


def describe_mcnemar(res: dict, name_a: str, name_b: str) -> str:
    """One sentence for a report, e.g. ``proposed loses 0-5 to pid on the 5 discordant
    draws of 100 (exact McNemar, p = 0.0625)``."""
    a, b, nd = res["a_only"], res["b_only"], res["n_discordant"]
    verb = "ties" if a == b else ("wins" if a > b else "loses")
    text = (f"{name_a} {verb} {a}-{b} against {name_b} on the {nd} discordant draws of "
            f"{res['n']}")
    if res.get("n_undecided"):
        text += f" ({res['n_undecided']} undecided left out)"
    return text + f" (exact McNemar, p = {res['p_value']:.3g})"


def describe_wilcoxon(res: dict, name_a: str, name_b: str, what: str = "IAE") -> str:
    """One sentence for a report on a :func:`wilcoxon_signed_rank` result."""
    if res["n"] == 0:
        return f"{what}: no draw where both {name_a} and {name_b} have a score"
    text = (f"{what}: {name_a} lower on {res['a_lower']} and {name_b} lower on "
            f"{res['b_lower']} of {res['n']} paired draws, median difference "
            f"{res['median_difference']:.3g}")
    if res["n_dropped"]:
        text += f" ({res['n_dropped']} draws without a score on both sides left out)"
    return text + f" (Wilcoxon signed-rank, p = {res['p_value']:.3g})"
