"""Compatibility import: see :mod:`varact.allocation.allocators.qp`."""

from varact.allocation.allocators.qp import PrioritisedQP

__all__ = ["PrioritisedQP"]
