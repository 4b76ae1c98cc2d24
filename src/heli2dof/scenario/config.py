"""Immutable, validated configuration of one closed-loop run.

A :class:`Scenario` holds everything a run depends on; its sections mirror the
scenario TOML files (``heli2dof.scenario``) key for key. Every object validates
itself on construction and raises :class:`ConfigError` naming the offending key, so
bad input is refused the same way from Python and from a file.

Per-axis quantities are pairs ``(pitch, yaw)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, make_dataclass

import numpy as np

from ..components.sensor import VELOCITY_MODES
from ..codes import BARRIER_CODES, BASIS_CODES, DO_INPUT_CODES, INPUT_DIM, LAW_NAMES, diagonal_centres
from ..errors import ConfigError  # noqa: F401  (re-exported: heli2dof.scenario.config.ConfigError)
from .baselines import LQR, MPC, MPC_METHODS, PID, SMC  # noqa: F401  (sections of Scenario, re-exported)
from .coerce import (  # noqa: F401  (as_float, field_types: re-exported, read from here too)
    Pair, _check, _finite, _normalise, _order, _positive, as_float, field_types,
)

#: The largest step count ``duration / dt`` a scenario may have: beyond 2^53 a float no longer counts
#: steps exactly (and 1e308 / 1e-3 overflows); every count derived from it (periods, rows) is then exact.
MAX_STEP_COUNT = 2 ** 53
#: ``loop.mode``: the controller in the RK4 loop (the paper), or sampled at ``loop.rate``.
LOOP_MODES = ("continuous", "sampled")


def choices() -> dict[str, tuple[str, ...]]:
    """The allowed values of every enumerated key, from the very tables the checks below use
    (``heli2dof show`` prints these: the documentation cannot drift from the validator)."""
    return {"plant.preset": tuple(PRESETS), "controller.do_input": tuple(DO_INPUT_CODES),
            "controller.law": LAW_NAMES, "controller.basis": tuple(BASIS_CODES),
            "controller.barrier": tuple(BARRIER_CODES), "loop.mode": LOOP_MODES,
            "sensor.velocity": tuple(VELOCITY_MODES)}
from ..model.plant import DEFAULT_UNCERTAINTY, PAPER, PRESETS, PlantParameters, perturbed
from ..model.reference import N_REF_PARAMS
from ..model.thrust import QUADRATIC_GAIN, THRUST_MODES
from ..model.time_shift import N_CON_PARAMS, SYSTEM_ORDER

def _check_uncertainty(u) -> None:
    _normalise(u)
    for f in fields(u):
        v = getattr(u, f.name)
        _check(math.isfinite(v) and v > -1.0, f.name, f"must be finite and > -1 (a relative deviation), got {v!r}")


#: Relative deviations ``true = nominal * (1 + delta)`` of every plant parameter.
PlantUncertainty = make_dataclass(
    "PlantUncertainty",
    [(f.name, float, field(default=0.0)) for f in fields(PlantParameters)],
    frozen=True,
    namespace={"__doc__": "Relative deviation of each true plant parameter from the nominal one.",
               "__post_init__": _check_uncertainty},
)
PlantUncertainty.__module__ = __name__


#: Default ``plant.pitch_range``, rad: an outer bound of every 2-DOF rig's pitch travel. Beyond
#: +-pi/2 the body would stand vertical or upside down, which the rigs' mechanical stops (inside
#: this bound; NOTES.md gives no figure for them) do not allow; there the model's gravity term
#: -m g l cos(Theta) and thrust geometry describe no rig. Set it to your rig's stops.
PITCH_RANGE: Pair = (-math.pi / 2, math.pi / 2)
#: Default ``plant.yaw_range``, rad: one full turn either way from Psi = 0. The AERO's yaw has no
#: stop (a slip ring), so this is not a mechanical limit; a helicopter past a full turn is
#: spinning, not tracking a reference that stays within 1 rad, and its yaw damping was
#: identified near hover. ``[-inf, inf]`` disables it.
YAW_RANGE: Pair = (-2 * math.pi, 2 * math.pi)


@dataclass(frozen=True)
class Plant:
    """Nominal model, true-plant uncertainty and input saturation (8).

    ``preset`` names the parameter set (:data:`heli2dof.model.plant.PRESETS`) that the
    keys of ``[plant.nominal]`` not given in a scenario file default to. ``thrust``,
    ``thrust_gain`` and ``dead_zone`` shape the true plant's torque against the rotor voltage
    (:mod:`heli2dof.model.thrust`); the controllers' nominal model stays linear.
    """

    preset: str = "paper"
    nominal: PlantParameters = PAPER
    uncertainty: PlantUncertainty = PlantUncertainty(**DEFAULT_UNCERTAINTY)
    u_min: Pair = (-24.0, -24.0)
    u_max: Pair = (24.0, 24.0)
    #: The angles the rig can physically take, ``[low, high]`` rad: a run whose pitch or yaw
    #: leaves them stops there (status ``out_of_range``). See :data:`PITCH_RANGE`, :data:`YAW_RANGE`.
    pitch_range: Pair = PITCH_RANGE
    yaw_range: Pair = YAW_RANGE
    thrust: str = "linear"
    thrust_gain: float = QUADRATIC_GAIN
    dead_zone: Pair = (0.0, 0.0)

    def __post_init__(self) -> None:
        _normalise(self)
        _check(self.preset in PRESETS, "preset", f"must be one of {sorted(PRESETS)}, got {self.preset!r}")
        for lo, hi in zip(self.u_min, self.u_max):
            _check(lo < 0.0 and not math.isnan(lo), "u_min", f"must be < 0 (-inf allowed), got {self.u_min!r}")
            _check(hi > 0.0 and not math.isnan(hi), "u_max", f"must be > 0 (inf allowed), got {self.u_max!r}")
        for key in ("pitch_range", "yaw_range"):
            lo, hi = getattr(self, key)
            _check(not (math.isnan(lo) or math.isnan(hi)) and lo < 0.0 < hi, key,
                   f"must be [low, high] with low < 0 < high (rad; -inf, inf allowed), got {getattr(self, key)!r}")
        _check(self.thrust in THRUST_MODES, "thrust", f"must be one of {', '.join(THRUST_MODES)}, got {self.thrust!r}")
        _positive(self, "thrust_gain")
        _finite(self, "dead_zone")
        _check(all(v >= 0 for v in self.dead_zone), "dead_zone", f"must be >= 0 V (0: none), got {self.dead_zone!r}")

    @property
    def true(self) -> PlantParameters:
        """The simulated plant: nominal parameters perturbed by ``uncertainty``."""
        return perturbed(self.nominal, {f.name: getattr(self.uncertainty, f.name) for f in fields(self.uncertainty)})


@dataclass(frozen=True)
class Disturbance:
    """External disturbance d(t) of Section IV, scaled by ``scale`` (0 turns it off), with
    ``phase`` (rad) added to the argument of each of its sinusoids (0: as printed); see
    :func:`heli2dof.model.plant.disturbance`."""

    scale: float = 1.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        _normalise(self)
        _finite(self, "scale", "phase")


@dataclass(frozen=True)
class Reference:
    """Desired trajectory of Section IV (see :mod:`heli2dof.model.reference`)."""

    T_x: float = 10.0
    T_y: float = 30.0
    steepness: float = 5.0
    amplitude: float = 0.5
    offset: float = 0.3

    def __post_init__(self) -> None:
        _normalise(self)
        _finite(self, "T_x", "T_y", "amplitude", "offset")
        _positive(self, "steepness")
        _check(self.T_x >= 0.0, "T_x", f"must be >= 0, got {self.T_x}")
        _order(self)

    def vector(self) -> np.ndarray:
        """The float64 vector :func:`heli2dof.model.reference.reference` reads (``REF_*`` order)."""
        v = np.array([self.T_x, self.T_y, self.steepness, self.amplitude, self.offset], dtype=np.float64)
        assert v.size == N_REF_PARAMS
        return v


@dataclass(frozen=True)
class Constraint:
    """Prescribed-time output constraint: time shift (16) and bounds Q_f, Q_g (18).

    ``Q_f(t) = Qf_a + Qf_b sin(frequency t)`` (likewise ``Q_g``) bound the tracking
    error ``-Q_g < z1 < Q_f`` while omega = 1. ``state_margin`` only places the state
    bounds drawn in the figures, ``E_F = Q_f + margin``, ``E_G = -Q_g - margin``
    (NOTES 1.10: 0.32 reproduces the paper's E_F, E_G).
    """

    T_x: float = 10.0
    T_y: float = 30.0
    mu_1: float = 0.7
    mu_2: float = 0.7
    order: float = SYSTEM_ORDER
    Qf_a: Pair = (0.08, 0.08)
    Qf_b: Pair = (0.02, 0.02)
    Qg_a: Pair = (0.09, 0.09)
    Qg_b: Pair = (0.025, 0.025)
    frequency: float = 1.0
    state_margin: float = 0.32

    def __post_init__(self) -> None:
        _normalise(self)
        _finite(self, "T_x", "T_y", "Qf_b", "Qg_b", "frequency", "state_margin")
        _positive(self, "mu_1", "mu_2", "order", "Qf_a", "Qg_a")
        _check(self.T_x >= 0.0, "T_x", f"must be >= 0, got {self.T_x}")
        _order(self)
        for a, b, name in ((self.Qf_a, self.Qf_b, "Qf_b"), (self.Qg_a, self.Qg_b, "Qg_b")):
            _check(all(abs(bi) < ai for ai, bi in zip(a, b)), name,
                   f"|{name}| must be < {name[:2]}_a so the bound stays > 0, got {b!r} with {a!r}",
                   {f"{name[:2]}_a": f"must exceed |{name}| = {b!r} so the bound stays > 0, got {a!r}"})

    def vector(self) -> np.ndarray:
        """The float64 vector the time-shift and bound kernels read (``CON_*`` order)."""
        v = np.array([self.T_x, self.T_y, self.mu_1, self.mu_2, self.order,
                      *self.Qf_a, *self.Qf_b, *self.Qg_a, *self.Qg_b, self.frequency], dtype=np.float64)
        assert v.size == N_CON_PARAMS
        return v


@dataclass(frozen=True)
class Controller:
    """Gains of the virtual control (38), control law (45) and DSC filter (40), and the
    structure of the controller.

    ``law = "backstepping"`` is the paper's design; with ``basis = "rbf"``,
    ``barrier = "time_shift"`` and both ``observer`` and ``network`` on it is the proposed
    controller. ``basis = "fls"`` gives the FLS comparison (a Wang grid fuzzy logic system
    with ``network.nodes = m^8`` rules, m membership functions per input on
    ``[centre_min, centre_max]``), ``barrier = "atvblf"`` the
    ATVBLF comparison (``atvblf_beta``, ``atvblf_p``: its constants; ``atvblf_wide`` > 0 widens
    its bounds by ``atvblf_wide (1 - omega(t))`` outside the constrained period), ``barrier = "none"``
    plain backstepping on z1; ``observer = false`` / ``network = false`` drop D_hat /
    W^T H from the law. ``law = "pid"`` / ``"lqr"`` / ``"smc"`` use the sections ``[pid]`` /
    ``[lqr]`` / ``[smc]``.
    """

    k1: Pair = (15.0, 15.0)
    k2: Pair = (15.0, 15.0)
    tau: float = 0.01
    do_input: str = "commanded"
    law: str = "backstepping"
    basis: str = "rbf"
    barrier: str = "time_shift"
    observer: bool = True
    network: bool = True
    atvblf_beta: float = 0.01
    atvblf_p: float = 1.0
    atvblf_wide: float = 0.0

    def __post_init__(self) -> None:
        _normalise(self)

        _positive(self, "k1", "k2", "tau", "atvblf_beta")
        _check(math.isfinite(self.atvblf_wide) and self.atvblf_wide >= 0.0, "atvblf_wide",
               f"must be finite and >= 0, got {self.atvblf_wide!r}")
        _check(self.do_input in DO_INPUT_CODES, "do_input",
               f"must be one of {sorted(DO_INPUT_CODES)}, got {self.do_input!r}")
        for name, codes in (("law", LAW_NAMES), ("basis", BASIS_CODES), ("barrier", BARRIER_CODES)):
            _check(getattr(self, name) in codes, name, f"must be one of {sorted(codes)}, got {getattr(self, name)!r}")
        for name in ("observer", "network"):
            _check(isinstance(getattr(self, name), bool), name, f"must be true or false, got {getattr(self, name)!r}")
        _check(self.atvblf_p >= 1.0, "atvblf_p", f"must be >= 1, got {self.atvblf_p}")


@dataclass(frozen=True)
class Observer:
    """Disturbance observer (25)-(26): ``M_D = diag(M_D)`` and the initial estimate."""

    M_D: Pair = (10.0, 8.0)
    D_hat0: Pair = (0.0, 0.0)

    def __post_init__(self) -> None:
        _normalise(self)
        _positive(self, "M_D")
        _finite(self, "D_hat0")


@dataclass(frozen=True)
class Network:
    """RBF network (12) and adaptive law (46): ``Lambda_W = gain I``, ``sigma_W = sigma``."""

    nodes: int = 32
    variance: float = 16.0
    centre_min: float = -1.0
    centre_max: float = 1.0
    gain: float = 15.0
    sigma: float = 2.0
    W0: float = 0.0

    def __post_init__(self) -> None:
        _normalise(self)
        _check(isinstance(self.nodes, int) and self.nodes >= 2, "nodes", f"must be an integer >= 2, got {self.nodes!r}")
        _positive(self, "variance", "gain")
        _finite(self, "centre_min", "centre_max", "W0", "sigma")
        _check(self.sigma >= 0.0, "sigma", f"must be >= 0, got {self.sigma}")
        _check(self.centre_max > self.centre_min, "centre_max",
               f"must exceed centre_min ({self.centre_min}), got {self.centre_max}",
               {"centre_min": f"must be below centre_max ({self.centre_max}), got {self.centre_min}"})

    def centres(self) -> np.ndarray:
        """The RBF centres, shape ``(nodes, 8)`` (NOTES 1.7)."""
        return diagonal_centres(self.nodes, self.centre_min, self.centre_max)


@dataclass(frozen=True)
class Initial:
    """Initial plant state ``x1(0) = [Theta, Psi]``, ``x2(0)``, rad and rad/s."""

    x1: Pair = (0.3, -0.8)
    x2: Pair = (0.0, 0.0)

    def __post_init__(self) -> None:
        _normalise(self)
        _finite(self, "x1", "x2")


#: Longest ``name``; it names the results folder ``results/<name>/``.
MAX_NAME_LENGTH = 100


def _check_name(name: str) -> None:
    """``name`` is a folder name: 1-100 characters, no path separator, no control character,
    not starting with a dot (so ``results/<name>/`` stays inside ``results/``)."""
    bad = [c for c in name if c in "/\\" or ord(c) < 32 or ord(c) == 127 or c in "\u2028\u2029"]
    _check(0 < len(name) <= MAX_NAME_LENGTH and not name.startswith(".") and not bad and name.strip() == name,
           "name", f"must be 1-{MAX_NAME_LENGTH} characters without '/', '\\', control characters, leading dot or "
           f"surrounding spaces (it names the folder results/<name>/), got {name!r}")


@dataclass(frozen=True)
class Loop:
    """How the loop runs (:mod:`heli2dof.sim.loop`).

    ``mode = "continuous"``: plant and controller integrated together by RK4 at ``dt``, the
    controller reading the true state (the paper's idealisation). ``mode = "sampled"``: the
    controller runs at ``rate`` Hz from the sensor's output, its command held between
    samples; ``1 / rate`` must be an integer multiple of ``dt``.
    """

    mode: str = "continuous"
    rate: float = 1000.0

    def __post_init__(self) -> None:
        _normalise(self)
        _check(self.mode in LOOP_MODES, "mode",
               f"must be 'continuous' or 'sampled', got {self.mode!r}")
        _positive(self, "rate")


@dataclass(frozen=True)
class Sensor:
    """The sensor of the sampled loop (:mod:`heli2dof.components.sensor`); all off by default.

    ``counts_per_rev``: encoder counts per revolution per axis (0: no quantisation);
    ``noise_std``: Gaussian noise on the angles, rad; ``velocity``: ``"exact"`` or
    ``"filter"`` (second-order filtered derivative with ``velocity_cutoff`` Hz and
    ``velocity_damping``); ``delay``: whole samples between measuring and acting.
    """

    counts_per_rev: tuple[int, int] = (0, 0)
    noise_std: Pair = (0.0, 0.0)
    velocity: str = "exact"
    velocity_cutoff: float = 20.0
    velocity_damping: float = 0.85
    delay: int = 0

    def __post_init__(self) -> None:
        _normalise(self)
        _check(all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in self.counts_per_rev),
               "counts_per_rev", f"must be integers >= 0 (0: no quantisation), got {self.counts_per_rev!r}")
        _finite(self, "noise_std")
        _check(all(v >= 0 for v in self.noise_std), "noise_std", f"must be >= 0, got {self.noise_std!r}")
        _check(self.velocity in VELOCITY_MODES, "velocity",
               f"must be one of {', '.join(VELOCITY_MODES)}, got {self.velocity!r}")
        _positive(self, "velocity_cutoff", "velocity_damping")
        _check(isinstance(self.delay, int) and not isinstance(self.delay, bool) and self.delay >= 0, "delay",
               f"must be an integer >= 0 (samples), got {self.delay!r}")

    @property
    def ideal(self) -> bool:
        """True when the controller sees the true state exactly."""
        return self == Sensor()


@dataclass(frozen=True)
class Actuator:
    """The actuator (:mod:`heli2dof.components.actuator`): a first-order lag of the voltage
    with ``time_constant`` s per axis (0: none) and DAC quantisation in steps of
    ``dac_step`` V (0: none), behind the saturation (8)."""

    time_constant: Pair = (0.0, 0.0)
    dac_step: Pair = (0.0, 0.0)

    def __post_init__(self) -> None:
        _normalise(self)
        _finite(self, "time_constant", "dac_step")
        for name in ("time_constant", "dac_step"):
            _check(all(v >= 0 for v in getattr(self, name)), name, f"must be >= 0 (0: none), got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Rig:
    """The real-time runner's safety supervisor and the digital twin (``heli2dof rig``,
    :mod:`heli2dof.rig`); unused by the simulator.

    ``voltage_limit``: the largest |voltage| written to the rig per axis, V (Quanser's own AERO 2
    wrapper clips at 15 V; the amplifier allows 24 V): a command beyond it is clipped, not a trip.
    Trips (zero volts, motors disabled, status ``safety_stop``): a measured angle beyond
    ``angle_limit`` or a measured rate beyond ``rate_limit`` (per axis, absolute, inf: none),
    ``watchdog`` deadlines missed in a row, a non-finite command. ``twin_timeout``: the twin
    process stops by itself after this many seconds without a packet.
    """

    voltage_limit: Pair = (15.0, 15.0)
    angle_limit: Pair = (1.5, 6.3)
    rate_limit: Pair = (20.0, 20.0)
    watchdog: int = 10
    twin_timeout: float = 2.0

    def __post_init__(self) -> None:
        _normalise(self)
        _positive(self, "voltage_limit", "twin_timeout")
        for name in ("angle_limit", "rate_limit"):
            v = getattr(self, name)
            _check(all(x > 0 for x in v), name, f"must be > 0 (inf: none), got {v!r}")
        _check(self.watchdog >= 1, "watchdog", f"must be an integer >= 1 (missed deadlines in a row), "
               f"got {self.watchdog!r}")


@dataclass(frozen=True)
class Scenario:
    """Complete configuration of one run; defaults are case 1 of Section IV.

    ``dt`` is the fixed RK4 step of the plant; every ``record_every``-th step is recorded.
    ``seed`` drives every random draw of a run (sensor noise), so a run is a pure function
    of its scenario.
    """

    name: str = "custom"
    description: str = ""
    duration: float = 50.0
    dt: float = 1e-3
    record_every: int = 10
    seed: int = 0
    initial: Initial = Initial()
    plant: Plant = Plant()
    disturbance: Disturbance = Disturbance()
    reference: Reference = Reference()
    constraint: Constraint = Constraint()
    controller: Controller = Controller()
    observer: Observer = Observer()
    network: Network = Network()
    pid: PID = PID()
    lqr: LQR = LQR()
    smc: SMC = SMC()
    mpc: MPC = MPC()
    loop: Loop = Loop()
    sensor: Sensor = Sensor()
    actuator: Actuator = Actuator()
    rig: Rig = Rig()

    def __post_init__(self) -> None:
        _normalise(self)
        _check_name(self.name)
        _positive(self, "duration", "dt")
        _check(self.dt <= self.duration, "dt", f"must be <= duration ({self.duration:g}), got {self.dt:g}",
               {"duration": f"must be >= dt ({self.dt:g}), got {self.duration:g}"})
        _check(self.record_every >= 1, "record_every", f"must be an integer >= 1, got {self.record_every!r}")
        _check(self.record_every * self.dt <= self.duration * (1 + 1e-9), "record_every",
               f"record_every * dt = {self.record_every * self.dt:g} s must be <= duration ({self.duration:g} s), "
               f"or nothing after t = 0 is recorded; got record_every = {self.record_every}, dt = {self.dt:g}",
               {"dt": f"record_every * dt = {self.record_every * self.dt:g} s must be <= duration "
                      f"({self.duration:g} s), or nothing after t = 0 is recorded; got dt = {self.dt:g}",
                "duration": f"must be >= record_every * dt = {self.record_every * self.dt:g} s, or nothing after "
                            f"t = 0 is recorded; got {self.duration:g}"})
        steps = self.duration / self.dt  # inf for duration = 1e308, dt = 1e-3: checked before any int() of it
        _check(math.isfinite(steps) and steps <= MAX_STEP_COUNT, "duration",
               f"duration / dt = {steps:.3g} steps exceeds {MAX_STEP_COUNT:.3g}, the most any run can count "
               f"(the run limit is far lower: README, Limits); got duration = {self.duration:g} s, dt = {self.dt:g} s",
               {"dt": f"duration / dt = {steps:.3g} steps exceeds {MAX_STEP_COUNT:.3g}, the most any run can "
                      f"count (README, Limits); got dt = {self.dt:g} s for duration = {self.duration:g} s"})
        if self.controller.law == "mpc":
            ratio = self.loop.rate / self.mpc.rate
            _check(math.isfinite(ratio) and abs(ratio - round(ratio)) <= 1e-9 * ratio and round(ratio) >= 1,
                   "mpc.rate",
                   f"must divide loop.rate ({self.loop.rate:g} Hz), got {self.mpc.rate:g} Hz")
        if self.controller.basis == "fls":
            m = self.fls_per_input
            _check(m ** INPUT_DIM == self.network.nodes, "network.nodes",
                   f"must be m^{INPUT_DIM} (m membership functions per input, m >= 2) for controller.basis = "
                   f"\"fls\", e.g. 256 for m = 2; got {self.network.nodes}",
                   {"controller.basis": f"= \"fls\" forces network.nodes = m^{INPUT_DIM} (m membership functions per "
                                        f"input, m >= 2), but network.nodes is {self.network.nodes}: give "
                                        f"--set network.nodes=256 (m = 2) with it"})
        _check(isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0, "seed",
               f"must be an integer >= 0, got {self.seed!r}")
        if self.loop.mode == "sampled":
            period_steps = self.loop.rate * self.dt  # 0.0 when it underflows (rate = 5e-324)
            ratio = 1.0 / period_steps if period_steps > 0.0 else math.inf
            _check(math.isfinite(ratio) and ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-6 * ratio,
                   "loop.rate",
                   f"the control period 1/rate = {1.0 / self.loop.rate:g} s must be an integer multiple of dt = "
                   f"{self.dt:g} s, got rate {self.loop.rate:g} Hz")
            sub = int(round(ratio))
            _check(self.n_steps % sub == 0, "duration",
                   f"must be a whole number of control periods (1/rate = {1.0 / self.loop.rate:g} s), "
                   f"got {self.duration:g}",
                   {"loop.rate": f"the control period 1/rate = {1.0 / self.loop.rate:g} s must divide duration "
                                 f"({self.duration:g} s), got rate {self.loop.rate:g} Hz",
                    # dt sets the period too (sub = round(1 / (rate dt)) steps), so a dt that divides
                    # 1/rate only to 1e-6 can leave duration a fraction of a period short
                    "dt": f"{sub} steps of dt = {self.dt:g} s make the control period; duration "
                          f"({self.duration:g} s = {self.n_steps} steps) must be a whole number of them"})
        else:
            _check(self.sensor.ideal, "sensor",
                   "a sensor model (quantisation, noise, filtered velocity, delay) needs loop.mode = \"sampled\"")

    @property
    def fls_per_input(self) -> int:
        """Membership functions per input of the FLS: ``round(nodes^(1/8))`` (at least 2)."""
        return max(2, int(round(self.network.nodes ** (1.0 / INPUT_DIM))))

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps: ``round(duration / dt)``."""
        return int(round(self.duration / self.dt))

    @property
    def substeps(self) -> int:
        """Plant steps per control period in the sampled loop (1 in the continuous one)."""
        return int(round(1.0 / (self.loop.rate * self.dt))) if self.loop.mode == "sampled" else 1
