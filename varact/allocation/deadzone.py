"""Dead zones: each force is 0 or ``|f_i| >= z_i``, solved by branch and bound.

The feasible set of force ``i`` is the union of up to three *pieces* inside its effective bounds
``[lo_i, hi_i]``: off ``{0}``, forward ``[max(lo_i, z_i), hi_i]`` and reverse
``[lo_i, min(hi_i, -z_i)]``. The search starts from the convex relaxation (every force in
``[lo_i, hi_i]``); at a node whose solution has some force strictly inside its dead zone it
branches on the deepest such force, one child per remaining piece, nearest piece first (depth
first), and prunes a node whose relaxed objective is not below the best admissible solution found
so far (relaxations are lower bounds, so the result is the exact optimum).

Objectives are compared as tuples, lexicographically, with a relative tolerance ``rtol``; a
single-level allocator uses a 1-tuple, ``hqp`` one entry per level plus its effort.

Bounded work: at most ``max_nodes`` convex solves. When the limit is hit, the best admissible
solution found is returned (or, if none yet, the first relaxation with each offending force
moved to its nearest piece and the rest re-solved), and the caller reports status
``"work_limit"``. Exhaustive enumeration of ``3^n`` piece combinations is what the tests compare
against for ``n <= 6``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.dead_zone import EDGE_RTOL

__all__ = ["BranchAndBoundResult", "branch_and_bound", "key_less", "pieces"]

Array = NDArray[np.float64]


def key_less(a: tuple[float, ...], b: tuple[float, ...], rtol: float = 1e-9) -> bool:
    """True when objective tuple ``a`` is lexicographically smaller than ``b`` beyond ``rtol``."""
    for u, v in zip(a, b, strict=False):
        tol = rtol * max(abs(u), abs(v)) + 1e-14
        if u < v - tol:
            return True
        if u > v + tol:
            return False
    return False


def pieces(lo: float, hi: float, z: float) -> list[tuple[float, float]]:
    """Return the admissible pieces ``(low, high)`` of one force (see the module docstring)."""
    out: list[tuple[float, float]] = []
    if lo <= 0.0 <= hi:
        out.append((0.0, 0.0))
    a = max(lo, z)
    if a <= hi:
        out.append((a, hi))
    b = min(hi, -z)
    if lo <= b:
        out.append((lo, b))
    return out


@dataclass
class BranchAndBoundResult:
    """Outcome of :func:`branch_and_bound`.

    Attributes
    ----------
    solution : Any
        The best admissible convex solution (an object with ``x`` and ``key``), or None.
    nodes : int
        Convex solves performed.
    hit_limit : bool
        True when ``max_nodes`` stopped the search.
    notes : list of str
        Remarks (e.g. a force with no admissible piece).
    """

    solution: Any
    nodes: int
    hit_limit: bool
    notes: list[str] = field(default_factory=list)


def branch_and_bound(
    convex: Callable[[Array, Array], Any],
    lo: Array,
    hi: Array,
    zones: Array,
    *,
    max_nodes: int = 256,
    rtol: float = 1e-9,
    tol: float = EDGE_RTOL,
) -> BranchAndBoundResult:
    """Minimise over the dead-zone pieces by branch and bound.

    Parameters
    ----------
    convex
        ``convex(lo, hi)`` solves the convex relaxation with bounds ``lo <= x <= hi`` and returns
        an object with attributes ``x`` (ndarray) and ``key`` (tuple), or None if infeasible.
    lo, hi
        Bounds of the variables (already scaled).
    zones
        Dead zone of each variable (same scaling), 0 where none.
    max_nodes
        Largest number of convex solves.
    rtol
        Relative tolerance of objective comparisons.
    tol
        A value counts as outside the dead zone when ``|x| >= z (1 - tol)`` or ``|x| <= tol z``
        (the edge band of :mod:`varact.dead_zone`; the problem snaps edge values exactly onto
        ``+-z`` when it unscales them, :meth:`AllocationProblem.forces_from_scaled`).
    """
    notes: list[str] = []
    dz = np.flatnonzero(zones > 0)
    z = zones[dz]
    lo_d, hi_d = lo[dz], hi[dz]
    has_off = (lo_d <= 0.0) & (hi_d >= 0.0)
    fwd_lo = np.maximum(lo_d, z)
    rev_hi = np.minimum(hi_d, -z)
    has_fwd = fwd_lo <= hi_d
    has_rev = lo_d <= rev_hi
    empty = ~(has_off | has_fwd | has_rev)
    if empty.any():
        # the rate-limit window lies inside the dead zone and excludes 0: the rate limit wins
        # (the actuator could not reach an admissible value in one step anyway)
        for i in dz[empty]:
            notes.append(
                f"force {int(i)}: its rate-limit window lies inside its dead zone; "
                "kept in the window (it produces no thrust this step)"
            )
    # root relaxation: the hull of each force's pieces
    lo = lo.copy()
    hi = hi.copy()
    keep = ~empty
    lo[dz[keep]] = np.where(has_rev, lo_d, np.where(has_off, 0.0, fwd_lo))[keep]
    hi[dz[keep]] = np.where(has_fwd, hi_d, np.where(has_off, 0.0, rev_hi))[keep]
    candidates = dz[keep]
    cand_z = zones[candidates]
    low_cut = tol * cand_z
    high_cut = cand_z * (1 - tol)
    piece_cache: dict[int, list[tuple[float, float]]] = {}

    def piece_list(i: int) -> list[tuple[float, float]]:
        options = piece_cache.get(i)
        if options is None:
            options = piece_cache[i] = pieces(lo[i], hi[i], zones[i])
        return options

    def offenders(x: Array) -> list[int]:
        magnitude = np.abs(x[candidates])
        inside = (magnitude > low_cut) & (magnitude < high_cut)
        return candidates[inside].tolist() if inside.any() else []

    best = None
    first = None
    nodes = 0
    stack = [(lo, hi)]
    hit_limit = False
    while stack:
        if nodes >= max_nodes:
            hit_limit = True
            break
        node_lo, node_hi = stack.pop()
        nodes += 1
        solution = convex(node_lo, node_hi)
        if solution is None:
            continue
        if first is None:
            first = (solution, node_lo, node_hi)
        if best is not None and not key_less(solution.key, best.key, rtol):
            continue
        bad = offenders(solution.x)
        if not bad:
            best = solution
            # values within tol * z of 0 count as off: make them exactly 0 (when allowed)
            x = solution.x
            tiny = candidates[np.abs(x[candidates]) <= low_cut]
            if tiny.size:
                ok = tiny[(node_lo[tiny] <= 0) & (node_hi[tiny] >= 0)]
                x[ok] = 0.0
            continue
        x = solution.x
        depth = {i: min(abs(x[i]), zones[i] - abs(x[i])) for i in bad}
        branch = max(bad, key=lambda i: depth[i])
        children = []
        for low, high in piece_list(branch):
            low = max(low, node_lo[branch])
            high = min(high, node_hi[branch])
            if low > high:
                continue
            distance = max(low - x[branch], x[branch] - high, 0.0)
            child_lo = node_lo.copy()
            child_hi = node_hi.copy()
            child_lo[branch] = low
            child_hi[branch] = high
            children.append((distance, child_lo, child_hi))
        children.sort(key=lambda c: c[0], reverse=True)  # nearest popped first
        stack.extend((c[1], c[2]) for c in children)
    if best is None and first is not None:
        # rounding heuristic: move each offender to its nearest piece, fix it, re-solve once
        solution, node_lo, node_hi = first
        x = solution.x
        round_lo = node_lo.copy()
        round_hi = node_hi.copy()
        for i in offenders(x):
            low, high = min(piece_list(i), key=lambda p: max(p[0] - x[i], x[i] - p[1], 0.0))
            round_lo[i], round_hi[i] = low, high
        nodes += 1
        best = convex(round_lo, round_hi)
        if best is not None and offenders(best.x):
            best = None
    return BranchAndBoundResult(best, nodes, hit_limit, notes)
