"""Checks of a QP solution before it is accepted: feasibility and the KKT conditions.

A backend's word is not taken for it: an active-set solver can return a point outside its box
on a badly scaled problem, and a first-order solver stopped by its iteration or time budget
returns a point that is feasible but far from optimal. Both checks work on the solver data of a
:class:`~varact.allocation.formulation.QPData` (variables scaled to O(1), constraint rows of
unit norm), so their tolerances are relative.

- :func:`violation`: largest violation of the bounds and of the general constraints;
- :func:`kkt_residual`: the stationarity residual ``|H y + h - A_act' lambda|`` with the
  multipliers of the (nearly) active constraints found by non-negative least squares, relative
  to ``1 + |H y| + |h|``; 0 at an exact optimum, whatever the solver.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

__all__ = ["FEASIBILITY_TOL", "KKT_TOL", "kkt_residual", "violation"]

Array = NDArray[np.float64]

#: Largest bound or constraint violation accepted (scaled forces and normalised rows).
FEASIBILITY_TOL = 1e-7

#: Largest relative KKT (stationarity) residual accepted from an approximate backend.
KKT_TOL = 1e-6

#: A constraint within this distance of its bound counts as active in :func:`kkt_residual`.
ACTIVE_TOL = 1e-7


def violation(y: Array, lo: Array, hi: Array, C: Array, cl: Array, cu: Array) -> float:
    """Return the largest violation of ``lo <= y <= hi`` and ``cl <= C y <= cu`` (>= 0).

    Violations are relative to ``1 + |bound|``; NaN in ``y`` counts as infinite.
    """
    if not np.isfinite(y).all():
        return float("inf")
    worst = max(_below(y, lo), _below(-y, -hi))
    if C.shape[0]:
        v = C @ y
        worst = max(worst, _below(v, cl), _below(-v, -cu))
    return worst


def _below(value: Array, bound: Array) -> float:
    """Largest relative amount by which ``value`` lies below a finite ``bound`` (>= 0)."""
    finite = np.isfinite(bound)
    if not finite.any():
        return 0.0
    b = bound[finite]
    return float(np.max((b - value[finite]) / (1.0 + np.abs(b)), initial=0.0))


def _active(value: Array, bound: Array) -> NDArray[np.bool_]:
    """``value`` within :data:`ACTIVE_TOL` of a finite lower ``bound``."""
    with np.errstate(invalid="ignore"):
        near = value - bound <= ACTIVE_TOL * (1.0 + np.abs(bound))
    return near & np.isfinite(bound)


def kkt_residual(
    H: Array, h: Array, y: Array, lo: Array, hi: Array, C: Array, cl: Array, cu: Array
) -> float:
    """Return the relative stationarity residual of ``min 0.5 y'Hy + h'y`` at ``y``.

    The gradient must be a non-negative combination of the outward normals of the constraints
    active at ``y`` (within :data:`ACTIVE_TOL`); the best such combination is found by
    non-negative least squares and the residual ``|grad - combination|`` is divided by
    ``1 + |H y| + |h|``.
    """
    if not np.isfinite(y).all():
        return float("inf")
    n = y.size
    grad = H @ y + h
    columns = []
    eye = np.eye(n)
    at_lo = _active(y, lo)
    at_hi = _active(-y, -hi)
    if at_lo.any():
        columns.append(eye[:, at_lo])  # grad = +lambda e_i at a lower bound
    if at_hi.any():
        columns.append(-eye[:, at_hi])
    if C.shape[0]:
        v = C @ y
        low = _active(v, cl)
        high = _active(-v, -cu)
        if low.any():
            columns.append(C[low].T)
        if high.any():
            columns.append(-C[high].T)
    scale = 1.0 + float(np.linalg.norm(H @ y)) + float(np.linalg.norm(h))
    if not columns:
        return float(np.linalg.norm(grad)) / scale
    M = np.hstack(columns)
    _weights, residual = nnls(M, grad, maxiter=50 * M.shape[1])
    return float(residual) / scale
