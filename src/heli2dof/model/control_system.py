"""The helicopter as a python-control ``NonlinearIOSystem`` (public as :mod:`heli2dof.interop.control`).

:func:`plant_nlsys` wraps the same ``plant_terms`` (6)-(7) that the simulator integrates, so
``control.input_output_response``, ``control.linearize``, ``control.find_eqpt`` and the
rest of python-control work on heli2dof's plant. It sits in the model layer because the LQR
baseline takes its linearisation from here (:func:`heli2dof.controllers.linear.linearise`).
"""

from __future__ import annotations

import numpy as np

from .plant import disturbance, plant_terms
from .thrust import THRUST_MODES, thrust

STATES = ("theta", "psi", "theta_dot", "psi_dot")
INPUTS = ("u1", "u2")


def plant_nlsys(scenario, which: str = "true", *, saturation: bool = False, disturbance_on: bool = False,
                outputs=STATES):
    """The plant (1)-(4) of ``scenario`` as a ``control.NonlinearIOSystem``.

    Parameters
    ----------
    scenario : Scenario
        Its ``plant`` gives the parameters (and the limits, the disturbance scale).
    which : {"true", "nominal"}
        The simulated (perturbed) plant, with its thrust map (plant.thrust, plant.dead_zone), or the
        controller's nominal model (linear in the voltage).
    saturation : bool
        Apply the input saturation (8) inside the system (off: the inputs are the voltages).
    disturbance_on : bool
        Add the disturbance d(t) of Section IV (times ``disturbance.scale``).
    outputs : sequence of str
        Which states are outputs (default all four).

    Returns
    -------
    control.NonlinearIOSystem
        States ``theta, psi, theta_dot, psi_dot``; inputs ``u1, u2`` (V); outputs as asked.
    """
    import control

    if which not in ("true", "nominal"):
        raise ValueError(f"which must be 'true' or 'nominal', got {which!r}")
    p = scenario.plant.true.vector() if which == "true" else scenario.plant.nominal.vector()
    lo, hi = np.array(scenario.plant.u_min), np.array(scenario.plant.u_max)
    scale, phase = scenario.disturbance.scale, scenario.disturbance.phase
    idx = [STATES.index(o) for o in outputs]
    pl = scenario.plant
    shaped = which == "true" and (pl.thrust != "linear" or any(pl.dead_zone))  # the true plant's thrust map
    mode = THRUST_MODES.index(pl.thrust)

    def updfcn(t, x, u, params):
        v = np.clip(u, lo, hi) if saturation else np.asarray(u, dtype=float)
        if shaped:
            v = np.array([thrust(float(v[i]), mode, pl.thrust_gain, pl.dead_zone[i]) for i in range(2)])
        b1, b2, n11, n12, n21, n22 = plant_terms(p, float(x[0]), float(x[1]), float(x[2]), float(x[3]))
        d1, d2 = disturbance(float(t), scale, phase) if disturbance_on else (0.0, 0.0)
        return np.array([x[2], x[3], b1 + n11 * v[0] + n12 * v[1] + d1, b2 + n21 * v[0] + n22 * v[1] + d2])

    def outfcn(t, x, u, params):
        return np.asarray(x)[idx]

    return control.nlsys(updfcn, outfcn, states=list(STATES), inputs=list(INPUTS), outputs=list(outputs),
                         name=f"heli2dof_{which}_plant")


def equilibrium_input(p: np.ndarray, theta0: float) -> np.ndarray:
    """The voltages that hold ``Theta = theta0`` at rest: ``N u = -B``."""
    b1, b2, n11, n12, n21, n22 = plant_terms(p, theta0, 0.0, 0.0, 0.0)
    return np.linalg.solve(np.array([[n11, n12], [n21, n22]]), -np.array([b1, b2]))
