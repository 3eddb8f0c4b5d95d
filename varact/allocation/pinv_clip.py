"""Compatibility import: see :mod:`varact.allocation.allocators.pinv_clip`."""

from varact.allocation.allocators.pinv_clip import PinvClip

__all__ = ["PinvClip"]
