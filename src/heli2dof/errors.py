"""Errors raised for invalid input.

Every error the command line turns into exit status 2 with a message (and no traceback)
derives from :class:`InputError`, except :class:`ConfigError` (raised by the configuration
objects themselves, from Python) and :class:`InfeasibleInitialCondition` (raised by
``simulate``), which are caught by name.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input of any kind: the command line exits with status 2 and this message."""


class ConfigError(ValueError):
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


class InfeasibleInitialCondition(ValueError):
    """The initial tracking error lies outside the controller's barrier domain at t = 0."""


class ResourceLimitError(InputError):
    """A run that would exceed a stated resource limit (README, "Limits")."""


class RequestError(InputError, TypeError):
    """A Python API call with an argument of the wrong kind (``simulate(None)``)."""
