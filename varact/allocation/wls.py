"""Compatibility import: see :mod:`varact.allocation.allocators.wls`."""

from varact.allocation.allocators.wls import WeightedLeastSquares

__all__ = ["WeightedLeastSquares"]
