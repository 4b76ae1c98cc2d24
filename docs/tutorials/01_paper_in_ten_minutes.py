# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tutorial 1: the paper in ten minutes
#
# Zhao et al. control a 2-DOF helicopter (pitch Theta, yaw Psi) with a backstepping law that
# combines a barrier function (the output constraint), an RBF network (the unknown dynamics) and
# a disturbance observer (the rest), under input saturation of +-24 V. The constraint holds
# only over a prescribed period [T_x, T_y] = [10, 30] s: a time-shift function omega(t) (16)
# rises from 0 to 1 before T_x and decays after T_y.
#
# In this tutorial we run case 1 exactly as the paper prints it, see that it fails and why,
# then run its *fair variant* and read the figure. Every run here is the full 50 s of the paper
# (a run takes well under a second once numba's cache is warm); nothing is shortened.
#
# All files go to a temporary folder, so the tutorial leaves nothing behind.

# %%
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from IPython.display import Image, display

import heli2dof

work = Path(tempfile.mkdtemp(prefix="heli2dof_t1_"))


def cli(*args):
    """Run ``heli2dof ARGS`` (as ``python -m heli2dof``) in the work folder; print its output, stop on failure."""
    r = subprocess.run([sys.executable, "-m", "heli2dof", *args], cwd=work, capture_output=True, text=True)
    print(r.stdout + r.stderr)
    assert r.returncode == 0, f"exit status {r.returncode}"


# %% [markdown]
# ## Case 1 as printed
#
# A scenario is an immutable, validated configuration; the shipped ones load by name.
# `heli2dof show case1` prints every key with its value, type and meaning. Here are the few
# that matter for this story:

# %%
sc = heli2dof.load_scenario("case1")
print("saturation  ", sc.plant.u_min, sc.plant.u_max, "V")
print("constraint  ", "T_x =", sc.constraint.T_x, " T_y =", sc.constraint.T_y, " Q_f(0) =", sc.constraint.Qf_a)
print("gains       ", "k1 =", sc.controller.k1, " k2 =", sc.controller.k2)
print("observer fed", sc.controller.do_input, "(the paper's (26) sees the commanded u)")

# %%
result = heli2dof.simulate(sc)
print(result.status, "at t =", result.event_time, "s")

# %% [markdown]
# The run does not complete. `status` says **how a run ended**, not whether the constraint held:
# `out_of_range` means the pitch angle left the rig's range (+-pi/2: the body would stand
# vertical) at 4.384 s, before the constrained period starts at T_x = 10 s. So the constraint
# claim (C1) is *undecided* here, and the run is a failure to carry on.
#
# `write_run` writes the same files as `heli2dof run`; `metrics.json` has the one-line summary.

# %%
heli2dof.write_run(result, work / "case1")
metrics = json.loads((work / "case1" / "metrics.json").read_text())
print(metrics["summary"])
print("constraint_met:", metrics["constraint_met"])
display(Image(filename=str(work / "case1" / "figure.png")))

# %% [markdown]
# The six panels are laid out like the paper's Fig. 3-5: the angles with the reference, the
# errors e11 and e12 with the bounds Q_f and -Q_g (and the wider limits Q_f/omega that the
# barrier enforces while omega < 1), the command u and the saturated S(u). The title names the
# run: the scenario, the controller, the sensor and the actuator.
#
# ## Why it fails: the observer winds up
#
# The observer (26) as printed sees the *commanded* u. While the input is saturated, its estimate
# D_hat integrates the saturation deficit N (S(u) - u), and the law (45) subtracts it: the command
# winds up. Compare the peak command with the 24 V limit:

# %%
u1 = result["u1"]
print(f"peak |u1| = {abs(u1).max():.3g} V against a limit of {sc.plant.u_max[0]} V")
print(f"D_hat1 at the end: {result['Dhat1'][-1]:.3g}")

# %% [markdown]
# Feeding the observer the applied input S(u) (`controller.do_input = "applied"`) removes the
# wind-up. Case 1 then runs until its barrier becomes singular at 9.844 s: the yaw error reaches
# the tube the barrier needs, before T_x.

# %%
applied = heli2dof.simulate(heli2dof.override(sc, {"controller.do_input": "applied"}))
print(applied.status, "at t =", applied.event_time, "s on axis", applied.event_axis)

# %% [markdown]
# Is that the controller's fault? `heli2dof feasibility` asks whether **any** admissible input
# could keep the constraint, without a controller. Its quick form (`--skip-optimal`: the
# feed-forward check and the reachability certificate, no optimal-control problem) answers for
# case 2 in a few seconds: every input within +-24 V violates its yaw constraint at 0.0146 s.

# %%
cli("feasibility", "case2", "--skip-optimal", "--out", "feas_case2")
feas = json.loads((work / "feas_case2" / "feasibility.json").read_text())
print("feasible:", feas["feasible"], "| basis:", feas["basis"])

# %% [markdown]
# ## The fair variant
#
# `case1_fair` changes only what stated, controller-free rules demand: the observer fed S(u), a
# reference steepness whose exact-tracking input fits +-24 V, and a start on the reference where
# the printed initial state is provably infeasible. The comment block at the top of the shipped
# file lists every change.

# %%
fair_sc = heli2dof.load_scenario("case1_fair")
print("steepness", sc.reference.steepness, "->", fair_sc.reference.steepness)
print("do_input ", sc.controller.do_input, "->", fair_sc.controller.do_input)
fair = heli2dof.simulate(fair_sc)
heli2dof.write_run(fair, work / "case1_fair")
m = json.loads((work / "case1_fair" / "metrics.json").read_text())
print(m["summary"])
display(Image(filename=str(work / "case1_fair" / "figure.png")))

# %% [markdown]
# Now the run completes and the constraint holds over [10, 30) s on both axes. The paper's
# claims C1-C5 (defined on [Getting started](../../getting-started/)) are judged per run by
# `heli2dof.analysis.rules.claims`, each with its evidence:

# %%
from heli2dof.analysis.rules import claims

for name, verdict in claims(fair).items():
    print(f"{name}: {verdict['verdict']:9s} {verdict['evidence']}")
print()
for name, verdict in claims(result).items():
    print(f"case 1 as printed, {name}: {verdict['verdict']}")

# %% [markdown]
# The input panel shows the command peak (hundreds of volts, on a symmetric-log axis
# because it winds past ten times the bound) that the saturation clips to +-24 V.
#
# A few numbers from `metrics.json`:

# %%
for key in ("status", "constraint_met", "worst_violation", "iae", "settling_time", "saturation_fraction"):
    print(f"{key:20s} {m[key]}")

# %% [markdown]
# The same from the command line is `heli2dof run case1_fair`; `heli2dof reproduce` runs every
# case and writes the [reproduction report](../../REPRODUCTION/), which has the whole story with
# a command behind each statement. Next: [bring your own controller](../02_your_own_controller/).
