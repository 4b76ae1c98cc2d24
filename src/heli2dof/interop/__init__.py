"""Interoperability: the plant as a python-control system (:mod:`heli2dof.interop.control`)."""

from .control import plant_nlsys

__all__ = ["plant_nlsys"]
