"""Scenarios: the validated configuration of a run, its TOML files, overrides and fair variants.

``config`` holds the immutable configuration objects, ``files`` reads and writes the TOML
files (the functions below), ``variants`` derives the fair variants, and ``shipped/``
holds the scenario files that come with the package.
"""

from .files import apply_overrides, dumps, from_dict, load, override, parse_override, save, shipped, to_dict

__all__ = ["apply_overrides", "dumps", "from_dict", "load", "override", "parse_override", "save", "shipped", "to_dict"]
