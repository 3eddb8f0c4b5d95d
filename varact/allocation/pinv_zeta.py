"""Compatibility import: see :mod:`varact.allocation.allocators.pinv_zeta`."""

from varact.allocation.allocators.pinv_zeta import PinvZeta, numerical_rank, zeta_rows

__all__ = ["PinvZeta", "numerical_rank", "zeta_rows"]
