"""Compatibility import: see :mod:`varact.allocation.allocators.redistributed`."""

from varact.allocation.allocators.redistributed import Redistributed

__all__ = ["Redistributed"]
