"""Test utilities that ship with the package (like numpy.testing): fault injection for links."""

from .relay import FaultProfile, FaultyRelay

__all__ = ["FaultProfile", "FaultyRelay"]
