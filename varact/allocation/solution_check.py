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
    worst = 0.0
    if y.size:
        worst = float(max(np.max((lo - y) / (1.0 + np.abs(lo)), initial=0.0),
                          np.max((y - hi) / (1.0 + np.abs(hi)), initial=0.0)))
    if C.shape[0]:
        v = C @ y
        worst = max(worst, float(np.max((cl - v) / (1.0 + np.abs(cl)), initial=0.0)),
                    float(np.max((v - cu) / (1.0 + np.abs(cu)), initial=0.0)))
    return worst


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
    at_lo = y - lo <= ACTIVE_TOL * (1.0 + np.abs(lo))
    at_hi = hi - y <= ACTIVE_TOL * (1.0 + np.abs(hi))
    if at_lo.any():
        columns.append(eye[:, at_lo])  # grad = +lambda e_i at a lower bound
    if at_hi.any():
        columns.append(-eye[:, at_hi])
    if C.shape[0]:
        v = C @ y
        low = v - cl <= ACTIVE_TOL * (1.0 + np.abs(cl))
        high = cu - v <= ACTIVE_TOL * (1.0 + np.abs(cu))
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
