"""From an allocation problem to the dense QP the solvers see (building, not solving).

Everything here works in the problem's reduced, scaled variables ``x = f / s`` (lost forces
removed, ``s`` the force scale, see :meth:`AllocationProblem._prepare_scaled`). The objective is

    J(x) = sum_r rho_r (G_r x - t_r)^2  +  mu sum_i e_i (x_i - xp_i)^2  +  h_ref sum_i c_i |x_i|

with ``rho_r`` a factor per task row (its weight times its level's priority weight), ``e`` the
quadratic effort weights, ``c`` the linear (L1) effort weights and ``mu = effort * h_1``. The
L1 term is scaled by ``h_ref``, the mean diagonal of the row-weighted task Hessian, so it is
*relative* to the tasks too (without ``h_ref`` it would dominate tasks scaled by 1e-6 by 1e12).

What the quadratic effort prices: the **commanded force**, once. The variables are commanded
forces and the task rows already carry the efficiencies (``A = A' diag(d)``), so a uniform ``e``
already makes a weak thruster's *useful* force ``d_i f_i`` cost ``1 / d_i^2`` times more; no
further efficiency weight is applied (see :func:`~varact.allocation.efficiency_effort`).

How it is normalised: against the **priority-1 block** (:func:`effort_curvature`). ``h_1`` is the
smallest curvature ``rho_r``-weighted of one force in the most important level's rows,
``min_i sum_{r in level 1} rho_r Gs_ri^2`` (floored at ``EFFORT_FLOOR`` times the largest, for
forces that do not move the priority-1 task). So for *every* force the effort is at most
``effort`` times its priority-1 curvature: the effort pulls a reachable priority-1 task off by
about ``effort / sigma^2`` (relative; ``sigma`` the smallest singular value of the
column-normalised priority-1 rows), whatever ``d`` is, and dropping a lower level (which changes
nothing in the priority-1 block) never softens the levels that remain. With the default
``effort = 1e-8`` of ``qp`` and ``wls`` a reachable path task is delivered to 1e-6 relative.
Multiplying every task row and its target by a constant still leaves the solution unchanged.

Hard rows (equalities of ``qp(path="hard")`` and of ``hqp``) become two-sided constraints on the
normalised rows, ``|G_r x / |G_r| - t_r / |G_r|| <= band``.

The L1 effort is exact: each force with ``c_i > 0`` is split into ``x_i = p_i - q_i`` with
``p_i, q_i >= 0``, so the solvers see a smooth QP whose solution has ``x_i = 0`` exactly when
switching off is optimal. Half of the force's effort curvature ``eps_i`` is moved from ``x_i^2``
onto ``p_i^2 + q_i^2``: since one part is 0 at the optimum this leaves the QP unchanged, and
makes it strictly convex along ``p_i + q_i`` with a curvature relative to the effort (a tiny
proximal term there makes an ill-conditioned QP that active-set solvers solve inexactly).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from varact.allocation.problem import AllocationProblem

__all__ = ["QPData", "build_qp", "effort_curvature", "objective_value", "priority_row_factors"]

Array = NDArray[np.float64]

_NO_SPLIT = np.zeros(0, dtype=np.intp)  # shared, never written

#: Smallest priority-1 curvature used for the effort scale, relative to the largest one (a force
#: whose column in the priority-1 rows is (almost) zero would otherwise make the effort vanish).
EFFORT_FLOOR = 1e-4

#: Proximal weight on the split parts of an L1-weighted force (relative to the normalised H).
SPLIT_PROXIMAL = 1e-9


@dataclass
class QPData:
    """A dense QP ``min 0.5 y'Hy + h'y, lo <= y <= hi, cl <= C y <= cu`` and how to read it.

    Attributes
    ----------
    H, h, lo, hi, C, cl, cu : ndarray
        The solver data.
    nx : int
        Number of reduced scaled force variables ``x``; ``y`` has ``nx`` plus one extra
        variable per L1-split force.
    split : ndarray of int
        Indices (into ``x``) of the split forces; ``y[nx + j]`` is the negative part of
        ``x[split[j]]``.
    description : str
        What the QP is (allocator, stage).
    offset : float
        The constant the solver objective leaves out: ``0.5 y'Hy + h'y + offset`` is the
        objective's value in the solver's units (>= 0), against which the solution check
        measures an approximate backend's suboptimality.
    """

    H: Array
    h: Array
    lo: Array
    hi: Array
    C: Array
    cl: Array
    cu: Array
    nx: int
    split: NDArray[np.intp] = field(default_factory=lambda: _NO_SPLIT)
    description: str = ""
    offset: float = 0.0

    def x_from_y(self, y: Array) -> Array:
        """Return the scaled forces ``x`` for a solver solution ``y``."""
        if not self.split.size:
            return y
        x = y[: self.nx].copy()
        x[self.split] -= y[self.nx :]
        return x

    def y_bounds(self, lo_x: Array, hi_x: Array) -> tuple[Array, Array]:
        """Return the bounds on ``y`` for bounds ``lo_x <= x <= hi_x``."""
        if not self.split.size:
            return lo_x, hi_x
        s = self.split
        lo = np.concatenate((lo_x, np.maximum(-hi_x[s], 0.0)))
        hi = np.concatenate((hi_x, np.maximum(-lo_x[s], 0.0)))
        lo[s] = np.maximum(lo_x[s], 0.0)
        hi[s] = np.maximum(hi_x[s], 0.0)
        return lo, hi


_EMPTY = np.zeros(0)  # shared, never written (daqp needs writable buffers)
_NO_ROWS: dict[int, Array] = {}


def _no_rows(nx: int) -> Array:
    """A shared (0, nx) matrix (no general constraints); never written."""
    empty = _NO_ROWS.get(nx)
    if empty is None:
        empty = np.zeros((0, nx))
        _NO_ROWS[nx] = empty
    return empty


_DIAGONALS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _diagonal(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the diagonal of a (size x size) matrix (cached)."""
    if size not in _DIAGONALS:
        _DIAGONALS[size] = np.diag_indices(size)
    return _DIAGONALS[size]


def priority_row_factors(problem: AllocationProblem, gamma: float, levels=None) -> Array:
    """Return ``rho_r = weight_r * gamma^(L-1-j)`` for the rows of the chosen levels, else 0.

    Parameters
    ----------
    problem
        The problem.
    gamma
        Ratio between the weights of consecutive priority levels (>= 1).
    levels
        Indices (into ``problem.levels``) of the weighted levels; default all. The most
        important chosen level gets ``gamma^(L-1)``, the least important 1.
    """
    n_levels = len(problem.levels)
    if levels is None:
        return problem.row_weights * gamma ** (n_levels - 1.0 - problem.row_levels)
    chosen = list(levels)
    powers = np.zeros(n_levels)
    for rank, j in enumerate(chosen):
        powers[j] = gamma ** (len(chosen) - 1 - rank)
    return problem.row_weights * powers[problem.row_levels]


def effort_curvature(problem: AllocationProblem, row_factors: Array) -> float:
    """Return ``h_1``, the curvature the effort is relative to (``mu = effort * h_1``).

    ``h_1 = max(min_i c_i, EFFORT_FLOOR * max_i c_i)`` with ``c_i = sum_r rho_r Gs_ri^2`` over
    the rows of the most important level (the priority-1 block) and the free scaled forces.
    When the priority-1 rows carry no factor (they are hard constraints, ``qp(path="hard")`` and
    ``hqp``), ``rho_r`` is their row weight times the largest factor (1 if there is none), so
    the effort has the same size relative to the priority-1 block in every mode.

    Parameters
    ----------
    problem
        The problem (its scaled form).
    row_factors
        ``rho_r`` per stacked task row.
    """
    top = problem.level_rows[0]
    rows = problem.Gs[top]
    factors = row_factors[top]
    if not factors.any():
        largest = float(row_factors.max()) if row_factors.size else 0.0
        factors = problem.row_weights[top] * (largest if largest > 0 else 1.0)
    if rows.shape[1] == 0:
        return problem.h_ref
    curvature = factors @ (rows * rows)
    largest = float(curvature.max())
    if not largest > 0:
        return problem.h_ref
    return max(float(curvature.min()), EFFORT_FLOOR * largest)


def build_qp(
    problem: AllocationProblem,
    row_factors: Array,
    effort: float,
    *,
    hard_rows: NDArray[np.intp] | None = None,
    hard_targets: Array | None = None,
    band: float = 1e-8,
    lo_x: Array | None = None,
    hi_x: Array | None = None,
    description: str = "",
) -> QPData:
    """Build the QP minimising :math:`J` (module docstring), optionally with hard rows.

    Parameters
    ----------
    problem
        The problem (its scaled form).
    row_factors
        ``rho_r`` per stacked task row (0 drops the row from the objective).
    effort
        Relative effort weight (``mu = effort * h_1``, :func:`effort_curvature`), > 0.
    hard_rows, hard_targets
        Stacked-row indices held as equalities, and the values of the *normalised* rows
        ``G_r x / |G_r|`` they must take (default: the targets). Rows must be held
        (``problem.held``: a non-negligible norm).
    band
        Half-width of the equality band, in normalised row units.
    lo_x, hi_x
        Bounds on ``x``; default the problem's effective bounds.
    description
        Stored on the result, for inspection.
    """
    Gs = problem.Gs
    t = problem.ts
    mu = effort * effort_curvature(problem, row_factors)
    Gw = Gs * row_factors[:, None]
    H = Gs.T @ Gw
    H[_diagonal(H.shape[0])] += mu * problem.e_x
    nx = Gs.shape[1]
    g = Gw.T @ t
    if problem.has_preferred:
        g += mu * (problem.e_x * problem.xp)
    # normalise H to O(1) (any positive factor gives the same solution; this one is cheap)
    top = problem.h_ref * (float(row_factors.max()) + effort) if row_factors.size else 1.0
    inv = 1.0 / top if top > 0 else 1.0
    H *= inv
    g *= -inv
    lo = problem.lo_x if lo_x is None else lo_x
    hi = problem.hi_x if hi_x is None else hi_x
    if hard_rows is not None and len(hard_rows):
        C = problem.Gn[hard_rows]
        goal = problem.tn[hard_rows] if hard_targets is None else hard_targets
        cl = goal - band
        cu = goal + band
    else:
        C = _no_rows(nx)
        cl = cu = _EMPTY
    offset = 0.5 * inv * float(row_factors @ (t * t))
    if problem.has_preferred:
        offset += 0.5 * inv * mu * float(problem.e_x @ (problem.xp * problem.xp))
    if not problem.has_linear_effort:
        return QPData(H, g, lo, hi, C, cl, cu, nx, _NO_SPLIT, description, offset)
    c = problem.c_x
    split = np.flatnonzero(c > 0)
    ns = split.size
    ny = nx + ns
    # half of each split force's effort curvature moves onto its two parts: at the optimum one
    # part is 0, so eps (p^2 + q^2) = eps x^2 and the QP is unchanged, but it is now strictly
    # convex along p + q with curvature eps (relative to the effort), not only the 1e-9 proximal
    eps = 0.5 * (mu * inv) * problem.e_x[split]
    H[split, split] -= eps
    eps = eps + SPLIT_PROXIMAL
    Hy = np.zeros((ny, ny))
    Hy[:nx, :nx] = H
    cross = -H[:, split]
    Hy[:nx, nx:] = cross
    Hy[nx:, :nx] = cross.T
    Hy[nx:, nx:] = H[np.ix_(split, split)]
    Hy[split, split] += eps
    Hy[nx + np.arange(ns), nx + np.arange(ns)] += eps
    half_c = 0.5 * c[split] * (problem.h_ref * inv)  # L1 relative to the tasks
    hy = np.concatenate((g, -g[split] + half_c))
    hy[split] += half_c
    Cy = np.hstack((C, -C[:, split])) if C.shape[0] else np.zeros((0, ny))
    data = QPData(Hy, hy, lo, hi, Cy, cl, cu, nx, split, description, offset)
    data.lo, data.hi = data.y_bounds(lo, hi)
    return data


def objective_value(problem: AllocationProblem, x: Array, row_factors: Array, effort: float):
    """Return :math:`J(x)` (module docstring) for reduced scaled forces ``x``."""
    r = problem.Gs @ x - problem.ts
    mu = effort * effort_curvature(problem, row_factors)
    dx = x - problem.xp
    linear = problem.h_ref * (problem.c_x @ np.abs(x))
    return float(row_factors @ (r * r) + mu * (problem.e_x @ (dx * dx)) + linear)
