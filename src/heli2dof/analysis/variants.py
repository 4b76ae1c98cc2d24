"""Fair variants of the paper's cases: achievable settings chosen by stated rules.

The scenario-level parts (constants, :func:`~heli2dof.scenario.variants.applied_variant`,
:func:`~heli2dof.scenario.variants.start_on_reference`, the tight-variant rule) live in
:mod:`heli2dof.scenario.variants` and are re-exported here, so that this module is the one
place to read every rule.

Every rule is decided by a controller-free check (:mod:`heli2dof.analysis.feasibility`), never by
running the controller. The rules, applied in this order to a case as printed:

1. **Observer input** (variant ``<case>_applied``, and part of ``<case>_fair``): the
   observer (26) sees the applied input ``S(u)`` instead of the commanded ``u``. With the
   commanded input, D_hat integrates ``N (S(u) - u)`` for as long as an input stays
   saturated, and the control law (45) subtracts it, so the command winds up without
   bound (see docs/REPRODUCTION.md).
2. **Reference steepness**: the largest value in :data:`STEEPNESS_LADDER` for which the
   feed-forward input that tracks x_d exactly stays inside the saturation box wherever
   ``omega(t) >= 0.01`` (where the barrier bounds the error by at most ``100 Q``).
3. **Initial state**: if the certificate (numerical) shows that *no* admissible input can meet the
   constraint from the printed initial state, the plant starts on the reference:
   ``x1(0) = x_d(0)``, ``x2(0) = x_d'(0)``.

The result is then checked with the optimal-control bound; docs/REPRODUCTION.md reports
that check next to the controller's result.

**Tight variants** (``<case>_tight``, :func:`tight_variant`) test what the paper is about: the
constraint binds, yet some admissible input keeps it. Rule 1 as above; the paper's reference,
initial state and bounds are kept; then

4. **Decay after T_y**: ``mu_2`` becomes the largest value of :data:`MU2_LADDER` at which the
   optimal-control check of the whole tube keeps a margin of :data:`TIGHT_MARGIN` (numerical
   evidence). A case with no such value (its constraint is out of reach before ``T_y`` already)
   or with no prescribed period (``T_x = T_y``) has no tight variant.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..scenario.config import Scenario
from ..scenario.variants import (  # noqa: F401  (re-exported: every rule from one place)
    ACTIVE_OMEGA, MU2_LADDER, QUANSER_LIMITS, STEEPNESS_LADDER, TIGHT_MARGIN, _uncertain, applied_variant,
    nominal_plant, quanser_case, start_on_reference, tight_mu2, tight_variant,
)
from ..scenario.signals import constraint_arrays as _constraint_arrays
from .feasibility import best_achievable, certificate, feedforward


def feedforward_fits(sc: Scenario, dt: float = 2e-3) -> bool:
    """Does the exact-tracking input stay inside the box wherever omega >= ACTIVE_OMEGA?"""
    ff = feedforward(sc, dt=dt)
    om, _, _ = _constraint_arrays(sc, ff["t"])
    u = ff["u"][om >= ACTIVE_OMEGA]
    lo, hi = np.array(sc.plant.u_min), np.array(sc.plant.u_max)
    return bool(np.all((u >= lo) & (u <= hi)))


def fair_steepness(sc: Scenario) -> float | None:
    """Rule 2: the largest steepness of the ladder whose feed-forward input fits (None if none)."""
    for k in STEEPNESS_LADDER:
        if feedforward_fits(replace(sc, reference=replace(sc.reference, steepness=k))):
            return k
    return None


def rule3_nominal_check(printed: Scenario, fair: Scenario) -> dict | None:
    """When rule 3 moved the start of ``fair``: does its certificate also hold on the nominal plant?

    Returns ``None`` when rule 3 was not applied, else ``{"certificate", "signed_violation",
    "command"}``: the certificate on the nominal plant from the printed start and, when there is
    none, the optimal-control worst signed violation (> 0: outside; evidence, not proof).
    """
    if fair.initial == printed.initial:
        return None
    pre = nominal_plant(replace(fair, initial=printed.initial))
    cert, _ = certificate(pre)
    out = {"certificate": cert, "signed_violation": None,
           "command": f"heli2dof feasibility {printed.name} --set controller.do_input={fair.controller.do_input} "
                      f"--set reference.steepness={fair.reference.steepness:g} "
                      + " ".join(f"--set plant.uncertainty.{n}=0" for n in _uncertain(fair))}
    if cert is None:
        opt = best_achievable(pre)
        out["signed_violation"] = None if opt is None else opt["violation"]
    return out


def fair_variant(sc: Scenario) -> tuple[Scenario, list[str]]:
    """Rules 1-3 applied to a case as printed; returns the variant and what was changed, in words."""
    changes = ["observer input: applied S(u) instead of commanded u (rule 1)"]
    out = replace(sc, controller=replace(sc.controller, do_input="applied"))
    k = fair_steepness(out)
    if k is None:
        raise ValueError(f"{sc.name}: no steepness in {STEEPNESS_LADDER} gives a feed-forward input inside the box")
    if k != sc.reference.steepness:
        changes.append(f"reference steepness {sc.reference.steepness:g} -> {k:g} (rule 2)")
        out = replace(out, reference=replace(out.reference, steepness=k))
    cert, _ = certificate(out)
    if cert is not None:
        nominal, _ = certificate(nominal_plant(out))
        changes.append(f"initial state on the reference: the printed one is infeasible (every input violates "
                       f"the {cert['axis']} constraint by t = {cert['earliest_violation_time']:.4f} s) (rule 3)"
                       + ("; the certificate holds for the true plant of the scenario (default uncertainty) and for "
                          "the nominal plant" if nominal is not None else
                          "; the certificate holds for the true plant of the scenario (default uncertainty) only: on "
                          "the nominal plant none is found, so there the rule's outcome rests on numerical evidence "
                          "(`heli2dof feasibility " + sc.name + " --set controller.do_input=applied --set "
                          f"reference.steepness={k:g} " + " ".join(f"--set plant.uncertainty.{n}=0" for n in
                                                                   _uncertain(out)) + "`)"))
        out = start_on_reference(out)
    desc = f"fair variant of {sc.name}: " + "; ".join(c.split(" (rule")[0] for c in changes)
    return replace(out, name=f"{sc.name}_fair", description=desc), changes


def quanser_fair(case: Scenario) -> tuple[Scenario, list[str]]:
    """The fair-variant rules 1-3 applied to :func:`quanser_case` of a case as printed."""
    q = quanser_case(case)
    fair, changes = fair_variant(q)
    return replace(fair, name=f"quanser_{case.name}_fair",
                   description=f"fair variant of {case.name} on the Quanser 2-DOF Helicopter: "
                               + fair.description.split(": ", 1)[1]), changes
