"""Variants of the paper's cases by stated rules: the parts that need no analysis.

The rules themselves and the fair variants they give (rules 1-3, decided by the controller-free
checks of :mod:`heli2dof.analysis.feasibility`) are in :mod:`heli2dof.analysis.variants`, one
layer up: the scenario layer does not import the analysis layer. Here are what those rules
apply to a scenario (rule 1 :func:`applied_variant`, rule 3's :func:`start_on_reference`, the
nominal plant, the Quanser rig's limits), their ladders and constants, and the tight-variant
rule 4 (:func:`tight_variant`), which takes its optimal-control check as an argument.
"""

from __future__ import annotations

from dataclasses import replace

from .config import Scenario

#: Candidate reference steepnesses, from the paper's 5 downwards.
STEEPNESS_LADDER = (5.0, 4.0, 3.0, 2.0, 1.5, 1.0, 0.75, 0.5, 0.25)
#: The time-shift level above which the feed-forward input must fit the saturation box.
ACTIVE_OMEGA = 0.01


def start_on_reference(sc: Scenario) -> Scenario:
    """The same scenario with ``x1(0) = x_d(0)`` and ``x2(0) = x_d'(0)``."""
    from ..model.reference import reference

    th, ps, thd, psd, _, _ = reference(0.0, sc.reference.vector())
    return replace(sc, initial=replace(sc.initial, x1=(float(th), float(ps)), x2=(float(thd), float(psd))))


def nominal_plant(sc: Scenario) -> Scenario:
    """The same scenario with the true plant equal to the nominal one (no uncertainty)."""
    from .config import PlantUncertainty

    return replace(sc, plant=replace(sc.plant, uncertainty=PlantUncertainty()))


def _uncertain(sc: Scenario) -> list[str]:
    from dataclasses import fields

    return [f.name for f in fields(sc.plant.uncertainty) if getattr(sc.plant.uncertainty, f.name) != 0.0]


def applied_variant(sc: Scenario) -> Scenario:
    """Rule 1 alone: the observer sees S(u)."""
    return replace(sc, name=f"{sc.name}_applied",
                   description=f"{sc.name} as printed except that the observer (26) sees the applied input S(u)",
                   controller=replace(sc.controller, do_input="applied"))


#: The Quanser 2-DOF Helicopter's amplifier limits (NOTES 3): pitch UPM-24-05, yaw UPM-15-03.
QUANSER_LIMITS = (24.0, 15.0)


def quanser_case(sc: Scenario) -> Scenario:
    """A case of the paper on the Quanser 2-DOF Helicopter (``plant.preset``), with its amplifier limits.

    Rule for the gains: every gain of the case is kept. The law (45) inverts the *nominal*
    model, so the nominal closed-loop error dynamics that k1, k2, tau, M_D and the network
    set do not depend on the plant's parameters; only the saturation and the model error
    do, and those are what the fair-variant rules then handle. The default relative
    uncertainty is applied to this plant too.
    """
    from .files import override

    lo, hi = (-QUANSER_LIMITS[0], -QUANSER_LIMITS[1]), QUANSER_LIMITS
    out = override(sc, {"plant.preset": "quanser_2dof_helicopter", "plant.u_min": list(lo), "plant.u_max": list(hi)})
    return replace(out, name=f"quanser_{sc.name}",
                   description=f"{sc.name} on the Quanser 2-DOF Helicopter (+-24 V pitch, +-15 V yaw), gains kept")


#: Decay time scales tried by the tight-variant rule, s: from the paper's 0.7 (cases 1 and 2) down to
#: its 0.03 (case 3), so every candidate lies between two values the paper prints.
MU2_LADDER = (0.7, 0.5, 0.35, 0.25, 0.15, 0.1, 0.05, 0.03)
#: Margin, rad (in units of omega z), that the optimal-control check must keep on both of its grids for a
#: tight variant to count as feasible: about 1.6 % of the tube's narrowest half-width (Q_f + Q_g) / 2 =
#: 0.0625 rad of the paper's bounds, so that a grid effect cannot turn a violation into "feasible".
TIGHT_MARGIN = 1e-3


def _keeps_margin(optimum: dict | None) -> bool:
    """Whether an optimal-control result (:func:`heli2dof.analysis.feasibility.best_achievable`) keeps
    the constraint with at least :data:`TIGHT_MARGIN` on its grid and on the 20x finer replay."""
    if optimum is None or optimum["solver_status"] != "solved":
        return False
    fine = optimum["violation_fine"]
    return optimum["violation"] <= -TIGHT_MARGIN and fine is not None and fine <= -TIGHT_MARGIN


def tight_mu2(sc: Scenario, optimum) -> float | None:
    """The tight-variant rule: the largest decay scale ``mu_2`` of :data:`MU2_LADDER` (at most the
    scenario's own) at which the optimal-control check of the whole tube keeps :data:`TIGHT_MARGIN`.

    ``optimum(scenario)`` is the optimal-control check
    (:func:`heli2dof.analysis.feasibility.best_achievable`, passed in by the caller so that this
    layer does not import the analysis layer). Returns None when no candidate keeps the margin.
    """
    for mu in (m for m in MU2_LADDER if m <= sc.constraint.mu_2):
        if _keeps_margin(optimum(replace(sc, constraint=replace(sc.constraint, mu_2=mu)))):
            return mu
    return None


def tight_variant(sc: Scenario, optimum) -> tuple[Scenario, list[str]] | None:
    """A variant of a case as printed in which the constraint binds and yet some admissible input keeps it.

    Rules, in this order: rule 1 (the observer sees the applied input S(u), as :func:`fair_variant`);
    the paper's reference (steepness as printed), initial state, bounds ``Q_f``, ``Q_g`` and rise
    ``mu_1`` are kept; rule 4: ``mu_2`` becomes :func:`tight_mu2`, the longest decay after ``T_y`` that the
    optimal-control check (numerical evidence) says an input can still follow with
    :data:`TIGHT_MARGIN`. Nothing is chosen by running a controller. Returns ``(variant, changes)``,
    or None when the rule finds no feasible ``mu_2`` (for instance when the constraint is already
    out of reach before ``T_y``) or the case has no prescribed period (``T_x = T_y``).
    """
    if not sc.constraint.T_y > sc.constraint.T_x:
        return None
    out = replace(sc, controller=replace(sc.controller, do_input="applied"))
    mu = tight_mu2(out, optimum)
    if mu is None:
        return None
    changes = ["observer input: applied S(u) instead of commanded u (rule 1)"]
    if mu != sc.constraint.mu_2:
        changes.append(f"constraint decay mu_2 {sc.constraint.mu_2:g} -> {mu:g} (rule 4)")
        out = replace(out, constraint=replace(out.constraint, mu_2=mu))
    desc = f"tight variant of {sc.name}: the paper's reference; " + "; ".join(c.split(" (rule")[0] for c in changes)
    return replace(out, name=f"{sc.name}_tight", description=desc), changes
