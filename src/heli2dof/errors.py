"""Errors raised for invalid input."""

from __future__ import annotations


class ConfigError(ValueError):
    """An invalid configuration value; ``key`` is its dotted path (``controller.k1``)."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}")

    def under(self, prefix: str) -> "ConfigError":
        """The same error with ``prefix.`` in front of its key."""
        return ConfigError(f"{prefix}.{self.key}" if prefix else self.key, self.message)


class ScenarioError(ValueError):
    """An invalid scenario file or override: names the file, the key and what was expected."""
