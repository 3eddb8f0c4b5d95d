"""Effort weights that know thruster efficiency.

A thruster with efficiency ``d_i`` produces ``d_i f_i`` of useful force for a command ``f_i``.
The quadratic effort of the allocators prices the **commanded force** ``f_i`` (see
:mod:`varact.allocation.formulation`), and the task rows carry ``d`` (``A = A' diag(d)``), so a
uniform quadratic weight already makes a weak thruster's useful force cost ``1 / d_i^2`` times
more: the efficiency is counted there, once. Two weights follow:

- quadratic: ``effort_weight_i = 1`` (an extra ``1 / d_i^2`` would count the efficiency twice,
  ``1 / d^4`` per unit of useful force, and make the effort override a reachable path task);
- linear (L1): ``effort_linear_i = linear * min(1 / d_i - 1, cap)``, the cost of the *wasted*
  part, zero for a healthy thruster. A positive L1 weight switches the weak thruster off
  (exactly 0) as soon as the others can do its work at a smaller total cost: the report's "turn a
  motor off to save energy" case.

A lost thruster (``d_i = 0``) gets the capped values; the constrained allocators hold it at zero
anyway.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, check_nonnegative, check_positive
from varact.errors import ValidationError

__all__ = ["efficiency_effort"]


def efficiency_effort(
    efficiency: ArrayLike, *, linear: float = 0.0, cap: float = 1e4
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return ``(effort_weight, effort_linear)`` for efficiencies ``d`` in [0, 1].

    Parameters
    ----------
    efficiency
        ``d_i`` per thruster (dimensionless).
    linear
        Scale of the L1 weight (dimensionless, relative to the forces' scale), >= 0.
    cap
        Largest L1 factor ``1 / d_i - 1``, >= 1.

    Returns
    -------
    effort_weight, effort_linear : ndarray
        Ones (commanded force is priced, the rows carry ``d``), and the L1 weights.
    """
    d = as_finite_array("efficiency", efficiency)
    if d.ndim != 1 or (d < 0).any() or (d > 1).any():
        raise ValidationError("efficiency", "a 1-D array of values in [0, 1]", d)
    linear = check_nonnegative("linear", linear)
    cap = check_positive("cap", cap)
    if cap < 1:
        raise ValidationError("cap", "a value >= 1", cap)
    return checked_efficiency_effort(d, linear, cap)


def checked_efficiency_effort(d: NDArray[np.float64], linear: float, cap: float
                              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`efficiency_effort` of checked arguments, without validation.

    For a builder that checked them once: ``d`` (n,) in [0, 1], ``linear >= 0``, ``cap >= 1``.
    """
    with np.errstate(divide="ignore"):
        inverse = np.where(d > 0, 1.0 / np.where(d > 0, d, 1.0), np.inf)
    wasted = np.minimum(inverse - 1.0, cap)
    return np.ones_like(d), linear * wasted
