"""Every error heli2dof raises, under one root, :class:`Heli2dofError`.

Two families sit under it:

- :class:`InputError`: bad input of any kind (a scenario key, a file, an argument, an initial
  condition outside the barrier's domain). The command line catches this one class and exits
  with status 2 and the message, never a traceback.
- run-time conditions that a caller handles by type: :class:`BarrierDomainError` (the loop
  left the barrier's domain; the run ends ``barrier_singular``), :class:`ControllerError` (a
  user's controller failed; the run ends ``controller_error``), :class:`RigError`,
  :class:`SafetyTrip` (the rig runner stops at zero volts).

Each class keeps the builtin base it always had (``ValueError``, ``RuntimeError``, ...), so
code that caught those still works.
"""

from __future__ import annotations

from pathlib import Path


def exception_text(exc: BaseException) -> str:
    """``Type: message`` of an exception (``Type`` alone when its message is empty): how a failure
    heli2dof did not raise itself (a socket's, an SDK's, a user's) is named in a message."""
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


class Heli2dofError(Exception):
    """The root of every error heli2dof raises on purpose."""


class InputError(Heli2dofError, ValueError):
    """Bad input of any kind: the command line exits with status 2 and this message."""


class ConfigError(InputError):
    """An invalid configuration value; ``key`` is its dotted path (``controller.k1``).

    ``related`` maps other keys of the same check to the message that blames them instead
    (``T_y >= T_x`` fails: ``T_y`` is blamed, unless only ``T_x`` was given by ``--set``).
    """

    def __init__(self, key: str, message: str, related: dict | None = None):
        self.key = key
        self.message = message
        self.related = dict(related or {})
        super().__init__(f"{key}: {message}")

    def under(self, prefix: str) -> "ConfigError":
        """The same error with ``prefix.`` in front of its key (and of its related keys)."""
        if not prefix:
            return ConfigError(self.key, self.message, self.related)
        return ConfigError(f"{prefix}.{self.key}", self.message,
                           {f"{prefix}.{k}": m for k, m in self.related.items()})


class ScenarioError(InputError):
    """An invalid scenario file or override: names the file, the key and what was expected."""


class SweepError(ScenarioError):
    """Invalid sweep input (spec, output folder, backend): names the file and the key."""


class OutputError(InputError):
    """An output path that cannot be used: a file where a folder is needed, not writable, ..."""


class OutputBusy(OutputError):
    """The output folder is locked by another running heli2dof process."""


class InfeasibleInitialCondition(InputError):
    """The initial tracking error lies outside the controller's barrier domain at t = 0."""


class ResourceLimitError(InputError):
    """A run that would exceed a stated resource limit (README, "Limits")."""


class RequestError(InputError, TypeError):
    """A Python API call with an argument of the wrong kind (``simulate(None)``)."""


class TheoryError(ScenarioError):
    """The scenario is outside Theorem 1's scope (another law or structure)."""


class DamagedStore(SweepError):
    """A file of a sweep's store cannot be used; ``files`` maps each one to the reason."""

    def __init__(self, out: Path, files: dict):
        self.files = dict(files)
        first, why = next(iter(self.files.items()))
        more = f" (and {len(self.files) - 1} more file(s))" if len(self.files) > 1 else ""
        super().__init__(f"{first}: damaged ({why}){more}; run 'heli2dof sweep SPEC --out {out}' again: it sets "
                         "the damaged files aside in damaged/ and reruns the runs they held")

class ProtocolError(InputError):
    """A packet that is not one of the rig protocol's (wrong magic, version, type or size)."""


class BarrierDomainError(Heli2dofError, ArithmeticError):
    """The tracking error left the barrier's domain: ``omega z1`` reached ``Q_f`` or ``-Q_g``
    (the barrier of (28) is singular there), on ``axis`` (``"pitch"`` or ``"yaw"``) at ``time``
    (s), past the bound by ``amount`` (rad). The run ends with status ``barrier_singular``."""

    def __init__(self, axis: str, time: float, amount: float):
        self.axis = axis
        self.time = float(time)
        self.amount = float(amount)
        super().__init__(f"{axis} barrier singular at t = {self.time:.6g} s "
                         f"(omega z1 past its bound by {self.amount:.3g} rad)")


class ControllerError(Heli2dofError, RuntimeError):
    """A user controller raised, or returned something that is not two finite numbers."""


class RigError(Heli2dofError, RuntimeError):
    """The rig interface failed (no reply from the twin, an HILError): the runner stops safely."""


class SafetyTrip(Heli2dofError):
    """The rig's supervisor stopped the run; ``str(trip)`` is the reason."""
