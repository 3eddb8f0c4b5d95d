"""Shared builders and independent references for the allocation tests.

The references here are written from the documented objective (varact.allocation.formulation)
in *force* space, with quadprog / scipy, and do not reuse the allocators' code paths.
"""

from __future__ import annotations

import itertools

import numpy as np
import quadprog
from hypothesis import strategies as st

from varact import allocation as al

CRAB3 = np.array([[0.0, 0.866, -0.866], [-1.0, 0.5, 0.5], [-1.0, -1.0, -1.0]])

CONSTRAINED = ("qp", "hqp", "wls")
EXACT_BACKENDS = ("daqp", "quadprog")
ALL_BACKENDS = tuple(al.available_backends())


def geometry(angles, xs, ys):
    """A' (3 x n) from thruster angles and positions."""
    a = np.asarray(angles, float)
    return np.vstack(
        [np.cos(a), np.sin(a), np.asarray(xs) * np.sin(a) - np.asarray(ys) * np.cos(a)]
    )


def path_orient_tasks(G, path_target, orient_target, *, weight=1.0):
    """Two levels: rows 0-1 (path) at priority 1, row 2 (orientation) at priority 2."""
    return [
        al.Task("path", G[:2], path_target, 1, weight),
        al.Task("orient", G[2:3], orient_target, 2),
    ]


@st.composite
def problems(draw, n_min=2, n_max=6, dead_zones=False, rate=False, lost=True, linear=False):
    """Random geometry, efficiencies (some 0), targets, bounds, optional extras."""
    n = draw(st.integers(n_min, n_max))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    Ap = geometry(rng.uniform(-np.pi, np.pi, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n))
    d = rng.choice([1.0, 1.0, 0.5, 0.2], size=n)
    if lost and draw(st.booleans()):
        d[rng.integers(n)] = 0.0
    upper = rng.uniform(0.5, 3.0, n)
    lower = -rng.uniform(0.3, 3.0, n)
    scale = draw(st.sampled_from([0.1, 1.0, 4.0]))
    target = rng.normal(size=3) * scale
    kwargs = {"efficiency": d}
    if dead_zones:
        kwargs["dead_zones"] = rng.uniform(0.0, 0.3, n) * (rng.random(n) < 0.7)
    if rate:
        kwargs["previous"] = rng.uniform(lower, upper)
        kwargs["rate_limits"] = rng.uniform(1.0, 20.0, n)
        kwargs["dt"] = 0.05
    if linear:
        kwargs["effort_linear"] = rng.uniform(0, 0.5, n)
    A = Ap * d
    tasks = path_orient_tasks(A, target[:2], target[2:])
    return al.AllocationProblem(tasks, lower, upper, **kwargs)


#: default relative effort of qp and wls
EFFORT = 1e-8


def h_ref(problem, factors=None):
    """Effort curvature h_1 (documented in formulation.py), computed here independently.

    The smallest curvature of one free scaled force in the priority-1 rows (weighted by the
    row factors, or by the row weights when those are 0), floored at 1e-4 of the largest.
    """
    free = ~problem.lost
    s = problem.force_scale[free]
    top = [t for t in problem.tasks if t.priority == min(t.priority for t in problem.tasks)]
    G1 = np.vstack([t.G for t in top])[:, free] * s
    rows = sum(t.n_rows for t in top)
    w = np.concatenate([t.weights for t in top])
    if factors is not None and np.any(factors[:rows]):
        w = np.asarray(factors[:rows], dtype=float)
    elif factors is not None and np.max(factors) > 0:
        w = w * np.max(factors)
    curvature = w @ G1**2 if free.any() else np.zeros(0)
    if not curvature.size or curvature.max() <= 0:
        Gs = problem.G[:, free] * s
        value = float((problem.row_weights[:, None] * Gs**2).sum(axis=0).mean()) if free.any() \
            else 0.0
        return value if value > 0 else 1.0
    return max(float(curvature.min()), 1e-4 * float(curvature.max()))


def l1_scale(problem):
    """Scale of the L1 effort: the mean diagonal of the row-weighted task Hessian (scaled
    forces), computed here independently (documented in formulation.py)."""
    free = ~problem.lost
    if not free.any():
        return 1.0
    Gs = problem.G[:, free] * problem.force_scale[free]
    value = float(problem.row_weights @ (Gs**2).sum(axis=1)) / free.sum()
    return value if value > 0 else 1.0


def weighted_factors(problem, gamma):
    levels = {p: j for j, p in enumerate(problem.levels)}
    L = len(problem.levels)
    out = []
    for task in sorted(problem.tasks, key=lambda t: t.priority):
        out.extend(task.weights * gamma ** (L - 1 - levels[task.priority]))
    return np.array(out)


def objective(problem, f, gamma, effort=EFFORT, factors=None):
    """J(f) of the weighted QP, in force space (documented formula)."""
    rho = weighted_factors(problem, gamma) if factors is None else factors
    r = problem.G @ f - problem.target
    free = ~problem.lost
    s = problem.force_scale
    mu = effort * h_ref(problem, rho)
    dx = ((f - problem.preferred) / s)[free]
    return float(
        rho @ (r * r)
        + mu * problem.effort_weight[free] @ (dx * dx)
        + l1_scale(problem) * problem.effort_linear[free] @ np.abs(f[free] / s[free])
    )


def reference_qp(problem, gamma, effort=EFFORT, lo=None, hi=None, factors=None):
    """Minimise J with quadprog over the free forces within [lo, hi] (no L1 term)."""
    assert not problem.effort_linear.any()
    rho = weighted_factors(problem, gamma) if factors is None else factors
    free = np.flatnonzero(~problem.lost)
    lo = problem.lo if lo is None else lo
    hi = problem.hi if hi is None else hi
    s = problem.force_scale[free]
    G = problem.G[:, free]
    mu = effort * h_ref(problem, rho)
    E = np.diag(mu * problem.effort_weight[free] / s**2)
    H = G.T @ (rho[:, None] * G) + E
    b = G.T @ (rho * problem.target) + E @ problem.preferred[free]
    k = free.size
    C = np.hstack([np.eye(k), -np.eye(k)])
    rhs = np.concatenate([lo[free], -hi[free]])
    norm = np.abs(H).max()
    x = quadprog.solve_qp(H / norm, b / norm, C, rhs, 0)[0]
    f = np.zeros(problem.n)
    f[~problem.lost] = 0.0
    f[free] = np.clip(x, lo[free], hi[free])
    f[problem.lost] = np.clip(0.0, problem.lo[problem.lost], problem.hi[problem.lost])
    return f


def brute_force_dead_zones(problem, gamma, effort=EFFORT):
    """Enumerate every {off, forward, reverse} combination; return the best J and forces."""
    pieces = []
    for i in range(problem.n):
        lo, hi, z = problem.lo[i], problem.hi[i], problem.dead_zones[i]
        if problem.lost[i] or z == 0:
            pieces.append([(lo, hi)])
            continue
        options = []
        if lo <= 0 <= hi:
            options.append((0.0, 0.0))
        if max(lo, z) <= hi:
            options.append((max(lo, z), hi))
        if lo <= min(hi, -z):
            options.append((lo, min(hi, -z)))
        pieces.append(options)
    best = (np.inf, None)
    for combo in itertools.product(*pieces):
        lo = np.array([c[0] for c in combo])
        hi = np.array([c[1] for c in combo])
        f = reference_qp_pinned(problem, gamma, effort, lo, hi)
        value = objective(problem, f, gamma, effort)
        if value < best[0]:
            best = (value, f)
    return best


def reference_qp_pinned(problem, gamma, effort, lo, hi):
    """reference_qp where lo == hi pins a force (quadprog needs strictly feasible boxes)."""
    pinned = lo >= hi
    if not pinned.any():
        return reference_qp(problem, gamma, effort, lo, hi)
    lo2 = np.where(pinned, lo - 1e-13, lo)
    hi2 = np.where(pinned, hi + 1e-13, hi)
    f = reference_qp(problem, gamma, effort, lo2, hi2)
    f[pinned] = lo[pinned]
    return f
