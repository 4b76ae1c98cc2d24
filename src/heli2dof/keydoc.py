"""The meaning of every scenario key, for ``heli2dof show`` (a test checks none is missing)."""

from __future__ import annotations

import dataclasses
import typing

_PLANT = {
    "T_pp": "moment of inertia about the pitch axis, kg m^2 (> 0)",
    "T_yy": "moment of inertia about the yaw axis, kg m^2 (> 0)",
    "l_a": "distance from the body-frame origin to the centre of mass, m",
    "m_v": "mass of the helicopter body, kg (> 0)",
    "g_v": "gravitational acceleration, m/s^2",
    "D_pp": "viscous damping of pitch",
    "D_yy": "viscous damping of yaw",
    "L_ff": "thrust torque constant, pitch from pitch voltage, N m / V",
    "L_fd": "thrust torque constant, pitch from yaw voltage, N m / V",
    "L_df": "thrust torque constant, yaw from pitch voltage, N m / V",
    "L_dd": "thrust torque constant, yaw from yaw voltage, N m / V",
}

MEANINGS: dict[str, str] = {
    "name": "names the run; results go to results/<name>/ for a shipped scenario (1-100 characters, "
            "no '/', no leading dot)",
    "description": "free text, shown by 'heli2dof list'",
    "duration": "simulated time, s (> 0)",
    "dt": "fixed RK4 step, s (> 0, <= duration)",
    "record_every": "every record_every-th step is recorded (>= 1; record_every * dt <= duration)",
    "initial.x1": "initial angles [Theta, Psi], rad",
    "initial.x2": "initial angular rates [Theta', Psi'], rad/s",
    "plant.u_min": "lower saturation limit of the input voltage per axis, V (< 0; -inf: none)",
    "plant.u_max": "upper saturation limit of the input voltage per axis, V (> 0; inf: none)",
    "plant.pitch_range": "pitch angles the rig can take [low, high], rad (low < 0 < high; default +-pi/2, an outer "
                         "bound of a rig's stops): a run whose pitch leaves it stops with status out_of_range",
    "plant.yaw_range": "yaw angles a run may reach [low, high], rad (default +-2 pi: one full turn; the AERO's yaw "
                       "has no stop, past a turn it is spinning, not tracking; -inf, inf: none): beyond it the run "
                       "stops with status out_of_range",
    "plant.thrust": "true plant's torque against rotor voltage: linear (the paper) or quadratic (sign kept; "
                    "heli2dof/model/thrust.py); the controllers' model stays linear",
    "plant.thrust_gain": "quadratic thrust: k_q of f(v) = sign(v) k_q max(|v| - dead_zone, 0)^2, 1/V (> 0; "
                         "default 0.0664 from the AERO data)",
    "plant.dead_zone": "true plant: rotor voltage per axis below which the rotor makes no torque, V (>= 0; 0: none)",
    "disturbance.scale": "factor on the disturbance d(t) of Section IV (0: none)",
    "disturbance.phase": "phase added to the argument of every sinusoid of d(t), rad (0: as printed)",
    "reference.T_x": "reference x_d: start of its transition window, s (>= 0)",
    "reference.T_y": "reference x_d: end of its transition window, s (>= T_x)",
    "reference.steepness": "steepness of the reference transitions (> 0)",
    "reference.amplitude": "amplitude of the reference, rad",
    "reference.offset": "offset of the reference, rad",
    "constraint.T_x": "time-shift (16): the constraint holds fully from T_x on, s (>= 0)",
    "constraint.T_y": "time-shift (16): ... until T_y, then fades out, s (>= T_x)",
    "constraint.mu_1": "time-shift (16): rise parameter before T_x (> 0)",
    "constraint.mu_2": "time-shift (16): decay parameter after T_y (> 0)",
    "constraint.order": "time-shift (16): exponent m (> 0; the paper: 2)",
    "constraint.Qf_a": "upper error bound Q_f(t) = Qf_a + Qf_b sin(frequency t): constant part, rad (> 0)",
    "constraint.Qf_b": "upper error bound: sine amplitude, rad (|Qf_b| < Qf_a)",
    "constraint.Qg_a": "lower error bound -Q_g(t), Q_g = Qg_a + Qg_b sin(frequency t): constant part, rad (> 0)",
    "constraint.Qg_b": "lower error bound: sine amplitude, rad (|Qg_b| < Qg_a)",
    "constraint.frequency": "frequency of the bounds' sine, rad/s",
    "constraint.state_margin": "figures only: state bounds E_F = Q_f + margin, E_G = -Q_g - margin, rad",
    "controller.k1": "gain k1 of the virtual control (38) (> 0)",
    "controller.k2": "gain k2 of the control law (45) (> 0)",
    "controller.tau": "time constant of the DSC filter (40), s (> 0)",
    "controller.do_input": "what the observer (26) sees",
    "controller.law": "the control law",
    "controller.basis": "approximator basis",
    "controller.barrier": "barrier of the first step",
    "controller.observer": "use the disturbance estimate D_hat in the law (45)",
    "controller.network": "use the network term W^T H in the law (45)",
    "controller.atvblf_beta": "ATVBLF comparison: its constant beta (> 0)",
    "controller.atvblf_p": "ATVBLF comparison: its exponent p (>= 1)",
    "controller.atvblf_wide": "ATVBLF comparison: widens its bounds by atvblf_wide (1 - omega(t)) outside the "
                              "constrained period, rad (>= 0; 0: as published)",
    "mpc.method": "MPC: solution method, \"ipopt\" (NLP solved to convergence) or \"rti\" (real-time "
                  "iteration: one SQP step per sample on a condensed QP, DAQP)",
    "mpc.rate": "MPC (law = mpc): controller rate, Hz (a divisor of loop.rate)",
    "mpc.horizon": "MPC: prediction horizon, s (>= step)",
    "mpc.step": "MPC: node spacing of the prediction, s (> 0)",
    "mpc.w_error": "MPC: weight on the tracking error (>= 0)",
    "mpc.w_rate": "MPC: weight on the velocity error (>= 0)",
    "mpc.w_input": "MPC: weight on the input, relative to the limit (>= 0)",
    "mpc.w_slack": "MPC: weight on the constraint slack, L1 per node (>= 0)",
    "mpc.w_slack_max": "MPC: weight on the constraint slack, L-infinity over the horizon (>= 0)",
    "mpc.gain_margin": "MPC: fraction of input authority the plan gives up (robust tightening, in [0, 1))",
    "mpc.max_iter": "MPC: IPOPT iteration limit per solve; rti: SQP steps of the first solve (integer >= 1)",
    "mpc.tol": "MPC: IPOPT tolerance (> 0)",
    "observer.M_D": "observer gain M_D = diag(M_D) of (25)-(26) (> 0)",
    "observer.D_hat0": "initial disturbance estimate D_hat(0)",
    "network.nodes": "number of RBF nodes (integer, 2 to 4096)",
    "network.variance": "RBF width iota^2 (> 0; the paper: 16)",
    "network.centre_min": "first RBF centre, on the diagonal of [-1, 1]^8",
    "network.centre_max": "last RBF centre (> centre_min)",
    "network.gain": "adaptation gain Lambda_W = gain I of (46) (> 0)",
    "network.sigma": "sigma-modification sigma_W of (46) (>= 0)",
    "network.W0": "initial value of every network weight",
    "pid.kp": "PID (law = pid): proportional gain, 1/s^2 (> 0)",
    "pid.ki": "PID: integral gain, 1/s^3 (>= 0)",
    "pid.kd": "PID: derivative gain, 1/s (> 0)",
    "lqr.q_angle": "LQR (law = lqr): weight on the angle errors (> 0)",
    "lqr.q_rate": "LQR: weight on the rate errors (> 0)",
    "lqr.q_integral": "LQR: weight on the integrated errors (> 0)",
    "lqr.r": "LQR: weight on the input (> 0)",
    "lqr.theta0": "LQR: pitch angle of the linearisation point, rad",
    "smc.lam": "sliding mode (law = smc): slope lam of the surface s = e' + lam e, 1/s (> 0)",
    "smc.k": "sliding mode: proportional reaching gain, 1/s (> 0)",
    "smc.eta": "sliding mode: switching gain, rad/s^2 (>= 0)",
    "smc.phi": "sliding mode: boundary-layer width on s, rad/s (> 0)",
    "seed": "seed of every random draw of a run (sensor noise); integer >= 0",
    "plant.preset": "parameter set that missing [plant.nominal] keys take",
    "loop.mode": "how the controller runs",
    "loop.rate": "controller rate of the sampled loop, Hz (> 0; 1/rate a whole multiple of dt)",
    "sensor.counts_per_rev": "sampled loop: encoder counts per revolution per axis (integers; 0: no quantisation)",
    "sensor.noise_std": "sampled loop: Gaussian noise on the measured angles, rad (>= 0)",
    "sensor.velocity": "sampled loop: the velocity the controller sees",
    "sensor.velocity_cutoff": "sampled loop: cutoff of the velocity filter, Hz (> 0)",
    "sensor.velocity_damping": "sampled loop: damping of the velocity filter (> 0)",
    "sensor.delay": "sampled loop: whole samples between measuring and acting (integer >= 0)",
    "actuator.time_constant": "first-order lag of the voltage per axis, s (>= 0; 0: none)",
    "actuator.dac_step": "DAC quantisation step of the voltage, V (>= 0; 0: none)",
    "rig.voltage_limit": "heli2dof rig: largest |voltage| written to the rig per axis, V (> 0; commands are "
                         "clipped to it; Quanser's wrapper uses 15, the AERO 2 amplifier allows 24)",
    "rig.angle_limit": "heli2dof rig: safety stop when a measured |angle| exceeds this, rad (> 0; inf: none)",
    "rig.rate_limit": "heli2dof rig: safety stop when a measured |rate| exceeds this, rad/s (> 0; inf: none)",
    "rig.watchdog": "heli2dof rig: safety stop after this many missed deadlines in a row (integer >= 1)",
    "rig.twin_timeout": "heli2dof twin: the twin process stops after this many seconds without a packet (> 0)",
    **{f"plant.nominal.{k}": f"nominal model (what the controller knows): {v}" for k, v in _PLANT.items()},
    **{f"plant.uncertainty.{k}": f"true plant = nominal * (1 + this): relative deviation of {k} (> -1)"
       for k in _PLANT},
}


#: What some allowed values mean; the values themselves come from :func:`heli2dof.scenario.config.choices`.
VALUE_NOTES: dict[str, dict[str, str]] = {
    "controller.do_input": {"commanded": "u, the paper", "applied": "S(u)"},
    "controller.law": {"backstepping": "the paper's design", "smc": "sliding mode on the nominal model",
                       "mpc": "nonlinear MPC, [mpc] table"},
    "controller.basis": {"rbf": "the paper", "fls": "FLS comparison; needs network.nodes = m^8, e.g. 256"},
    "controller.barrier": {"time_shift": "the paper", "atvblf": "comparison", "none": "ablation"},
    "loop.mode": {"continuous": "controller in the RK4 loop, the paper",
                  "sampled": "controller at loop.rate, command held between samples"},
    "sensor.velocity": {"exact": "true rates", "filter": "second-order filtered derivative of the angles"},
}


def meaning(key: str) -> str:
    """The meaning of ``key`` as ``heli2dof show`` prints it, with its allowed values if it has a set of them."""
    from .scenario.config import choices

    text = MEANINGS.get(key, "(undocumented)")
    allowed = choices().get(key)
    if allowed is None:
        return text
    notes = VALUE_NOTES.get(key, {})
    return text + ": one of " + ", ".join(f'"{v}"' + (f" ({notes[v]})" if v in notes else "") for v in allowed)


def type_name(hint) -> str:
    """How a key's type reads in ``heli2dof show``."""
    if hint is float:
        return "number"
    if hint is int:
        return "integer"
    if hint is bool:
        return "true/false"
    if hint is str:
        return "string"
    if typing.get_origin(hint) is tuple:
        args = typing.get_args(hint)
        if args and all(a is int for a in args):
            return "[pitch, yaw] integers"
        return "[pitch, yaw] (or one number for both)"
    return getattr(hint, "__name__", str(hint))


def keys(cls=None, prefix: str = "") -> list[tuple[str, str]]:
    """``(dotted key, type name)`` of every leaf key of :class:`~heli2dof.scenario.config.Scenario`, in file order."""
    from .scenario.config import Scenario

    cls = Scenario if cls is None else cls
    out = []
    for name, hint in typing.get_type_hints(cls).items():
        key = f"{prefix}{name}"
        if dataclasses.is_dataclass(hint):
            out += keys(hint, key + ".")
        else:
            out.append((key, type_name(hint)))
    return out


def show(scenario, source: str) -> str:
    """The scenario as a commented TOML file: every key with its value, type and meaning.

    The output is itself a valid scenario file (``heli2dof show case1 > my.toml``).
    """
    from .scenario.files import _toml_key, to_dict, toml_value

    types = dict(keys())
    lines = [f"# {scenario.name}, from {source}: every key, with its type and meaning.",
             "# This is a complete scenario file: save it, edit it, run it with 'heli2dof run FILE'."]

    def table(d: dict, path: list[str]) -> None:
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        tables = {k: v for k, v in d.items() if isinstance(v, dict)}
        if path and scalars:
            lines.append("")
            lines.append(f"[{'.'.join(path)}]")
        for k, v in scalars.items():
            dotted = ".".join([*path, k])
            lines.append(f"{_toml_key(k)} = {toml_value(v)}  # {types.get(dotted, '?')}: "
                         f"{meaning(dotted)}")
        for k, v in tables.items():
            table(v, path + [k])

    table(to_dict(scenario), [])
    return "\n".join(lines) + "\n"
