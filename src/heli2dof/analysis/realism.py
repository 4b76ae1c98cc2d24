"""The rig-realism study: does a controller designed for the paper's ideal loop survive a rig?

Realism is added step by step (:data:`LADDER`, cumulative) to the fair variants of the
paper's cases, for the proposed controller and the PID and LQR baselines; every step is
a scenario override anyone can rerun with ``heli2dof run CASE --set ...``. The values are
those of the public rig documentation (NOTES 3): AERO encoders 2048 / 4096 counts per
revolution, Quanser's filtered derivative (20 Hz, damping 0.85), the AERO 2 thruster's
lag of about 0.15 s, 1 kHz (AERO) and 500 Hz (AERO 2 labs) control rates; then the true plant's
thrust quadratic in the voltage and the rotors' dead zone (:mod:`heli2dof.model.thrust`, from the
published AERO identification data). The noise level
(1 mrad, a third of a pitch count) is this study's choice; the noise steps run
:data:`SEEDS` and report the spread.

Everything was fixed before the results were looked at: the ladder, the seeds, the lag
values of :data:`LAGS`, and the claims C1-C3 (:func:`heli2dof.analysis.study.claims`).
"""

from __future__ import annotations

from ..model.thrust import AERO_DEAD_ZONE
from .named_controllers import configure
from ..scenario import load, override
from .metrics import compute
from .study import claims

#: (key, what is added, overrides), applied cumulatively.
LADDER = (
    ("ideal", "ideal continuous loop (the paper's idealisation)", {}),
    ("zoh_1khz", "1 kHz sampling, zero-order hold", {"loop.mode": "sampled", "loop.rate": 1000.0}),
    ("encoders", "+ encoder quantisation, 2048 / 4096 counts/rev (AERO)", {"sensor.counts_per_rev": [2048, 4096]}),
    ("velocity", "+ velocity from the filtered derivative (20 Hz, damping 0.85)", {"sensor.velocity": "filter"}),
    ("noise", "+ angle noise, 1 mrad", {"sensor.noise_std": [1e-3, 1e-3]}),
    ("lag", "+ actuator lag 0.15 s (AERO 2 thruster)", {"actuator.time_constant": [0.15, 0.15]}),
    ("rate_500", "500 Hz instead of 1 kHz (AERO 2 labs)", {"loop.rate": 500.0}),
    ("thrust", "+ thrust quadratic in the voltage, sign kept (AERO data; the controllers keep the linear model)",
     {"plant.thrust": "quadratic"}),
    ("dead_zone", "+ 2 V dead zone of the rotors (NTNU AERO data)", {"plant.dead_zone": [AERO_DEAD_ZONE, AERO_DEAD_ZONE]}),
)
#: Seeds of every step with noise.
SEEDS = (0, 1, 2, 3, 4)
#: Actuator lags of the lag sweep (s), at 1 kHz with encoders, filtered velocity and noise.
LAGS = (0.0, 0.01, 0.03, 0.05, 0.1, 0.15)
CASES = ("case1_fair", "case2_fair", "case3_fair")
CONTROLLERS = ("proposed", "pid", "lqr")
#: The ablations run at the quantisation step and at the step where the proposed controller
#: first loses a claim, to tell which of its terms the realism acts on.
DIAGNOSTICS = ("proposed", "no_barrier", "no_network", "no_observer")
QUANTISATION_STEP = "encoders"
CLAIMS = ("C1", "C2", "C3")


def _row(sc, seed, extra) -> dict:
    from ..sim.simulate import simulate

    r = simulate(override(sc, {"seed": seed}) if seed else sc)
    m = compute(r)
    c = claims(r)
    return {**extra, "seed": seed, "status": r.status, "event_time": r.event_time,
            "constraint_met": m["constraint_met"],
            "first_violation_time": m["first_violation_time"], "worst_violation": m["worst_violation"],
            "iae": m["iae"], "final_max_abs_error": m["final_max_abs_error"],
            "saturation_fraction": m["saturation_fraction"], "max_abs_u": m["max_abs_u"],
            "total_variation_u": m["total_variation_u"], "claims": {k: c[k]["verdict"] for k in CLAIMS}}


def ladder_overrides(step: str) -> dict:
    """The cumulative overrides of the ladder up to and including ``step``."""
    out: dict = {}
    for key, _, keys in LADDER:
        out.update(keys)
        if key == step:
            return out
    raise KeyError(step)


def set_arguments(overrides: dict) -> str:
    """The overrides as ``--set`` arguments of the CLI."""
    import json

    return " ".join(f"--set '{k}={json.dumps(v)}'" for k, v in overrides.items())


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def controller_overrides(base, name: str) -> dict:
    """The keys (dotted, with their values) by which ``configure(base, name)`` differs from
    ``base``: what ``--set`` must give to run that named controller from the command line
    (for PID and LQR the matched gains, not ``controller.law`` alone, which gives the trained ones)."""
    from ..scenario.files import to_dict

    a, b = _flat(to_dict(base)), _flat(to_dict(configure(base, name)))
    return {k: v for k, v in b.items() if a.get(k) != v and k != "name"}


def rerun_arguments(case: str, controller: str, keys: dict, seed: int = 0, base_overrides: dict | None = None) -> str:
    """The ``heli2dof run`` arguments that reproduce one row of the study exactly:
    the case, the controller's keys (:func:`controller_overrides`), the row's overrides and seed."""
    base = load(case)
    if base_overrides:
        base = override(base, base_overrides)
    args = {**(base_overrides or {}), **controller_overrides(base, controller), **keys}
    if seed:
        args["seed"] = seed
    return f"{case} {set_arguments(args)}".strip()


def run(log=print, cases=CASES, controllers=CONTROLLERS, base_overrides: dict | None = None) -> dict:
    """Every (case, controller, step, seed) of the ladder, the lag sweep and the diagnostics.

    ``base_overrides`` (e.g. ``{"duration": 2.0}``) are applied to every case first (tests).
    """
    rows, lag_rows, diag_rows = [], [], []
    for case in cases:
        base = load(case)
        if base_overrides:
            base = override(base, base_overrides)
        for ctl in controllers:
            sc0 = configure(base, ctl)
            for step, _, _ in LADDER:
                keys = ladder_overrides(step)
                sc = override(sc0, keys)
                seeds = SEEDS if sc.sensor.noise_std != (0.0, 0.0) else (0,)
                for seed in seeds:
                    rows.append(_row(sc, seed, {"case": case, "controller": ctl, "step": step}))
            for lag in LAGS:
                sc = override(sc0, {**ladder_overrides("noise"), "actuator.time_constant": [lag, lag]})
                for seed in SEEDS:
                    lag_rows.append(_row(sc, seed, {"case": case, "controller": ctl, "lag": lag}))
            log(f"realism: {case} / {ctl} done")
        lost = first_lost(rows, case, "proposed")
        for step in dict.fromkeys([QUANTISATION_STEP] + ([lost] if lost else [])):
            keys = ladder_overrides(step)
            for name in DIAGNOSTICS:
                sc = override(configure(base, name), keys)
                seeds = SEEDS if sc.sensor.noise_std != (0.0, 0.0) else (0,)
                for seed in seeds:
                    diag_rows.append(_row(sc, seed, {"case": case, "controller": name, "step": step}))
    return {"rows": rows, "lags": lag_rows, "diagnostics": diag_rows}


def kept(verdict: str) -> bool:
    """A claim is kept where it holds, or where it does not apply (C1 without a constrained period)."""
    return verdict in ("holds", "n/a")


def first_lost(rows, case, controller) -> str | None:
    """The first ladder step at which some claim C1-C3 that applies does not hold for some seed."""
    for step, _, _ in LADDER:
        sel = [r for r in rows if r["case"] == case and r["controller"] == controller and r["step"] == step]
        if any(not kept(r["claims"][k]) for r in sel for k in CLAIMS):
            return step
    return None
