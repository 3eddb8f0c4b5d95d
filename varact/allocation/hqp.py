"""Compatibility import: see :mod:`varact.allocation.allocators.hqp`."""

from varact.allocation.allocators.hqp import HierarchicalQP

__all__ = ["HierarchicalQP"]
