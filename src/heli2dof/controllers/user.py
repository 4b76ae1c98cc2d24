"""Your own controller: the Python interface, loading it from a file or module, and the
built-in laws behind the same interface.

A user controller is any class (or factory) called with the scenario that returns an
object with

* ``reset(obs) -> None``, called once at t = 0 (optional);
* ``step(obs) -> u``, called once per control period, returning the two commanded
  voltages (before saturation) as a sequence of two floats;
* ``signals() -> dict[str, float]`` (optional), extra signals recorded in trajectory.csv.

It runs in the sampled loop (:mod:`heli2dof.sim.loop`) at ``loop.rate``, on the same plant,
sensor, actuator and saturation as the built-in laws. ``obs`` is an :class:`Observation`.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np

from ..errors import ControllerError, ScenarioError  # noqa: F401 - ControllerError re-exported
from ..interrupts import format_user_error, from_user, handling_signals
from ..layout import (
    C_OMEGA, C_OMEGA_DOT, C_RECORD, C_T, CTX_QF, CTX_QG, CTX_UMAX, CTX_UMIN, CTX_XD, CTX_XD_DDOT, CTX_XD_DOT,
    CTX_Y, CTX_Y_DOT, N_CTX, S_OWN, S_U1, S_U2,
)
from .base import EV_OK


class Observation:
    """What a controller may know at one sampling instant (all arrays ``[pitch, yaw]``).

    Attributes
    ----------
    t : float
        Time, s.
    y, y_dot : numpy.ndarray
        Measured angles [Theta, Psi] (rad) and the sensor's velocity estimate (rad/s), after
        the sensor model (quantisation, noise, filter, delay).
    xd, xd_dot, xd_ddot : numpy.ndarray
        Reference x_d and its first two derivatives at ``t``.
    Qf, Qg : numpy.ndarray
        Constraint bounds at ``t``: the prescribed constraint is ``-Qg < omega (y - xd) < Qf``.
    omega, omega_dot : float
        Time-shift function (16) and its rate.
    u_min, u_max : numpy.ndarray
        Saturation limits, V.
    """

    __slots__ = ("t", "y", "y_dot", "xd", "xd_dot", "xd_ddot", "Qf", "Qg", "omega", "omega_dot", "u_min", "u_max",
                 "_preview")

    def __init__(self, ctx: np.ndarray, preview=None):
        own = ctx.copy()  # one copy; the attributes are views of it (slices: fancy indexing costs ~1 us each)
        self.t = float(own[C_T])
        self.y = own[CTX_Y]
        self.y_dot = own[CTX_Y_DOT]
        self.xd = own[CTX_XD]
        self.xd_dot = own[CTX_XD_DOT]
        self.xd_ddot = own[CTX_XD_DDOT]
        self.Qf = own[CTX_QF]
        self.Qg = own[CTX_QG]
        self.omega = float(own[C_OMEGA])
        self.omega_dot = float(own[C_OMEGA_DOT])
        self.u_min = own[CTX_UMIN]
        self.u_max = own[CTX_UMAX]
        self._preview = preview

    def preview(self, t: float) -> "Observation":
        """The reference and the constraint at a future time ``t`` (``y`` and ``y_dot`` repeat the
        present measurement): every case of the paper knows its reference in advance."""
        if self._preview is None:
            raise RuntimeError("no preview available")
        return self._preview(float(t), self)

    def __repr__(self) -> str:
        return f"Observation(t={self.t:g}, y={self.y.tolist()}, xd={self.xd.tolist()})"

    def __eq__(self, other) -> bool:
        if not isinstance(other, Observation):
            return NotImplemented
        return all(np.array_equal(getattr(self, k), getattr(other, k)) for k in self.__slots__[:-1])

    __hash__ = None


def load_controller(spec: str):
    """The factory named by ``PATH.py:NAME`` or ``package.module:NAME``; ScenarioError if it cannot be had.

    Whatever the module raises while it is imported or its attribute looked up (``SystemExit``,
    a ``KeyboardInterrupt`` of its own, ``RecursionError``, ...) is bad input naming the file and
    the object; only a Ctrl-C or SIGTERM delivered to this process goes through
    (:func:`heli2dof.interrupts.from_user`).
    """
    with handling_signals():
        return _load_controller(spec)


def _load_controller(spec: str):
    path_or_module, sep, name = spec.rpartition(":")
    if not sep or not path_or_module or not name:
        raise ScenarioError(f"--controller {spec!r}: expected PATH.py:NAME or package.module:NAME")
    if path_or_module.endswith(".py") or "/" in path_or_module:
        path = Path(path_or_module)
        if not path.is_file():
            raise ScenarioError(f"{path}: no such controller file (from --controller {spec!r})")
        mod_name = f"heli2dof_user_{abs(hash(str(path.resolve())))}"
        try:
            loader = importlib.util.spec_from_file_location(mod_name, path)
            module = importlib.util.module_from_spec(loader)
            sys.modules[mod_name] = module
            loader.loader.exec_module(module)
        except BaseException as exc:  # the user's code: any failure is bad input, with its message
            sys.modules.pop(mod_name, None)
            if not from_user(exc):
                raise
            raise ScenarioError(f"{path}: importing it failed (for {name!r}): {format_user_error(exc)[0]}") from None
        where = str(path)
    else:
        try:
            module = importlib.import_module(path_or_module)
        except BaseException as exc:
            if not from_user(exc):
                raise
            raise ScenarioError(f"--controller {spec!r}: cannot import module {path_or_module!r}: "
                                f"{format_user_error(exc)[0]}") from None
        where = path_or_module
    try:
        factory = getattr(module, name)
    except AttributeError:
        raise ScenarioError(f"{where}: has no {name!r} (from --controller {spec!r})") from None
    except BaseException as exc:  # a module __getattr__ of the user's
        if not from_user(exc):
            raise
        raise ScenarioError(f"{where}: looking up {name!r} failed: {format_user_error(exc)[0]}") from None
    return factory, f"{where}:{name}"


def instantiate(factory, scenario, where: str = "controller"):
    """Call the factory with the scenario and check the result has ``step``; ScenarioError otherwise
    (whatever the user's code raises, as for :func:`load_controller`)."""
    with handling_signals():
        try:
            obj = factory(scenario)
            has_step = callable(getattr(obj, "step", None))
        except BaseException as exc:
            if not from_user(exc):
                raise
            raise ScenarioError(f"{where}: constructing it with the scenario failed: {format_user_error(exc)[0]}") \
                from None
    if not has_step:
        raise ScenarioError(f"{where}: the object it returns has no step(obs) method")
    return obj


def describe(spec: str) -> dict:
    """What a record says of the Python controller ``spec`` (``PATH.py:NAME`` or ``module:NAME``):
    ``controller`` as given, ``controller_name``, ``controller_path`` (the resolved file) and
    ``controller_sha256`` (of that file: a rerun with a changed file is told apart) and
    ``controller_resolved`` (what reruns it from any folder: the resolved path of a file)."""
    import hashlib

    target, _, name = spec.rpartition(":")
    is_file = target.endswith(".py") or "/" in target
    if is_file:
        path = Path(target).resolve()
    else:
        found = importlib.util.find_spec(target)
        path = Path(found.origin).resolve() if found is not None and found.origin else None
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest() if path is not None else None
    except OSError:
        digest = None
    return {"controller": spec, "controller_name": name, "controller_path": None if path is None else str(path),
            "controller_sha256": digest, "controller_resolved": f"{path}:{name}" if is_file else spec}


def folder_label(spec: str) -> str:
    """A folder-name part for the Python controller ``spec``: ``<file stem or module>.<NAME>``."""
    target, _, name = spec.rpartition(":")
    stem = Path(target).stem if (target.endswith(".py") or "/" in target) else target
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in f"{stem}.{name}")


def command(u, t: float) -> tuple[float, float]:
    """``u`` as two finite floats, or ControllerError saying what was wrong."""
    try:
        u1, u2 = u
        u1, u2 = float(u1), float(u2)
    except BaseException as exc:  # the user's object may raise anything while it is unpacked
        if not from_user(exc):
            raise
        raise ControllerError(f"step() at t = {t:.6g} s returned {u!r}; expected a sequence of two numbers") from None
    if not (math.isfinite(u1) and math.isfinite(u2)):
        raise ControllerError(f"step() at t = {t:.6g} s returned a non-finite command [{u1!r}, {u2!r}]")
    return u1, u2


class BuiltinController:
    """A compiled law of :data:`heli2dof.controllers.registry.LAWS` behind the Python interface:
    the same law and the same forward-Euler update of its state as the sampled loop, driven
    from Python (for the gymnasium agent test and as an example)."""

    def __init__(self, scenario, law: str | None = None):
        from .registry import LAWS

        self.scenario = scenario
        self.spec = LAWS[law or scenario.controller.law]
        self.p = np.ascontiguousarray(self.spec.parameters(scenario), dtype=np.float64)
        self.work = np.zeros(max(1, self.spec.work_size(scenario)))
        self.sig = np.zeros(S_OWN + len(self.spec.signals))
        self.h = scenario.substeps * scenario.dt  # the period exactly as the compiled loop computes it
        self.ctx = np.zeros(N_CTX)

    def _ctx(self, obs: Observation) -> np.ndarray:
        ctx = self.ctx
        ctx[C_T] = obs.t
        ctx[CTX_Y] = obs.y
        ctx[CTX_Y_DOT] = obs.y_dot
        ctx[CTX_XD] = obs.xd
        ctx[CTX_XD_DOT] = obs.xd_dot
        ctx[CTX_XD_DDOT] = obs.xd_ddot
        ctx[CTX_QF] = obs.Qf
        ctx[CTX_QG] = obs.Qg
        ctx[C_OMEGA] = obs.omega
        ctx[C_OMEGA_DOT] = obs.omega_dot
        ctx[CTX_UMIN] = obs.u_min
        ctx[CTX_UMAX] = obs.u_max
        ctx[C_RECORD] = 1.0
        return ctx

    def reset(self, obs: Observation) -> None:
        """The law's initial state ``xc`` (its spec's ``initial_state``) at the context of ``obs``, and
        its rates zeroed; raises what ``initial_state`` raises (a barrier law outside its domain)."""
        self.reset_ctx(self._ctx(obs))

    def reset_ctx(self, ctx: np.ndarray) -> None:
        """:meth:`reset` from the loop's context vector itself (the real-time runner's path)."""
        self.xc = np.ascontiguousarray(self.spec.initial_state(self.scenario, ctx, self.p), dtype=np.float64)
        self.dxc = np.zeros_like(self.xc)

    def step(self, obs: Observation):
        """One control period of the compiled law at the context of ``obs`` (:meth:`step_ctx`): its
        state advanced by forward Euler over the period; returns the commanded ``(u1, u2)``, V, and
        raises ControllerError when the law leaves its barrier's domain."""
        return self.step_ctx(self._ctx(obs))

    def step_ctx(self, ctx: np.ndarray):
        """:meth:`step` from the loop's context vector itself (no Observation: the real-time runner
        saves its ~30 us a period); the signals are then ``sig[S_OWN:]``."""
        ev = self.spec.law(ctx, self.p, self.xc, self.dxc, self.sig, self.work)
        if ev != EV_OK:
            raise ControllerError(f"the {self.spec.name} law left its barrier's domain at t = {ctx[C_T]:.6g} s")
        for j in range(self.xc.shape[0]):
            self.xc[j] += self.h * self.dxc[j]
        return float(self.sig[S_U1]), float(self.sig[S_U2])

    def signals(self) -> dict[str, float]:
        """The law's own signals of the last step (its spec's ``signals``: name -> value)."""
        return {n: float(v) for n, v in zip(self.spec.signals, self.sig[S_OWN:])}
