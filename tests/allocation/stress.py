"""Hostile random allocation problems and an independent lexicographic reference.

Shared by the property test (``test_stress_property.py``, a small count) and the full campaign
(``benchmarks/stress_allocation.py``, 10^4 problems). Nothing here uses varact's allocation
code paths: the reference works in force space, with scipy's bounded least squares (``bvls``)
for the first level, quadprog for the lower levels (the levels above held in a thin band), and
enumerates the dead-zone pieces (brute force).

Definitions (per level ``j``, rows weighted by their task weights):

- ``scale_j = |t_j| + |G_j diag(s)|_2`` (the task's target and what forces at their scale
  ``s`` produce), at least ``ROUND_OFF`` times the largest level's (a level of round-off rows
  is judged against the problem's scale);
- the *gap* of an allocation is ``(|r_j| - |r_j^ref|) / scale_j`` with ``r`` the weighted
  residual;
- a level is *attainable* when ``|r_j^ref| <= ATTAINED * scale_j`` and *unattainable* when
  ``|r_j^ref| > UNATTAINED * scale_j`` (in between, no status is judged: the allocator's band is
  ``1e-8`` of a row).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import quadprog
from scipy.optimize import lsq_linear

from varact import allocation as al

ATTAINED = 1e-9
UNATTAINED = 1e-6
#: a level whose scale is below this fraction of the largest level's is made of round-off rows
ROUND_OFF = 1e-6


# ----------------------------------------------------------------------------- problems
def random_problem(rng: np.random.Generator) -> al.AllocationProblem:
    """One hostile problem: n = 2-8, 1-3 levels, scale 1e-3..1e5 N, every kind of limit."""
    n = int(rng.integers(2, 9))
    scale = 10.0 ** rng.uniform(-3, 5)
    d = rng.choice([1.0, 1.0, 1.0, 0.5, 0.2, 0.01, 0.0], size=n)
    upper = scale * rng.uniform(0.3, 3.0, n)
    lower = -scale * rng.uniform(0.0, 3.0, n)
    one_sided = rng.random(n) < 0.2
    lower[one_sided] = 0.0
    pinned = rng.random(n) < 0.1
    lower[pinned] = upper[pinned] = np.where(rng.random(pinned.sum()) < 0.5, 0.0,
                                             upper[pinned] * rng.uniform(-0.5, 1, pinned.sum()))
    kwargs: dict = {"efficiency": d}
    if rng.random() < 0.3:  # dead zones on at most 3 forces (brute force stays small)
        zones = np.zeros(n)
        which = rng.choice(n, size=min(n, int(rng.integers(1, 4))), replace=False)
        zones[which] = scale * rng.uniform(0.05, 0.3, which.size)
        kwargs["dead_zones"] = zones
    if rng.random() < 0.3:
        kwargs["previous"] = rng.uniform(lower, upper)
        kwargs["rate_limits"] = scale * rng.uniform(0.5, 20.0, n)
        kwargs["dt"] = 0.05
    if rng.random() < 0.4:
        kwargs["effort_linear"] = rng.uniform(0.0, 0.5, n) * (rng.random(n) < 0.7)
    if rng.random() < 0.4:
        weight, linear = al.efficiency_effort(d, linear=float(rng.choice([0.0, 0.3])))
        kwargs["effort_weight"] = weight
        if linear.any():
            kwargs["effort_linear"] = linear
    n_levels = int(rng.integers(1, 4))
    rows = [int(rng.integers(1, 4)) for _ in range(n_levels)]
    G = _task_matrix(rng, sum(rows), n) * d / scale * 10.0 ** rng.uniform(-3, 3)
    f_star = _admissible(rng, lower, upper, kwargs)
    tasks = []
    start = 0
    for j, k in enumerate(rows):
        Gj = G[start:start + k]
        start += k
        kind = rng.random()
        if kind < 0.5:
            target = Gj @ f_star  # attainable
        elif kind < 0.8:
            target = Gj @ f_star * rng.uniform(0.5, 4.0)  # maybe not
        else:
            target = rng.normal(size=k) * np.abs(Gj).sum(axis=1).max() * scale
        weight = rng.uniform(0.5, 2.0, k) if rng.random() < 0.3 else 1.0
        tasks.append(al.Task(f"level{j + 1}", Gj, target, j + 1, weight))
    return al.AllocationProblem(tasks, lower, upper, **kwargs)


def _task_matrix(rng, m, n):
    kind = rng.random()
    if kind < 0.4:  # planar thrusters: surge, sway, yaw rows
        a = rng.uniform(-np.pi, np.pi, n)
        x, y = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        base = np.vstack((np.cos(a), np.sin(a), x * np.sin(a) - y * np.cos(a)))
        G = base[rng.integers(0, 3, m)] if m > 3 else base[:m]
        G = G + 0.0 * rng.normal(size=G.shape)
    elif kind < 0.8:
        G = rng.normal(size=(m, n))
    else:  # rank deficient and round-off rows
        G = np.outer(rng.normal(size=m), rng.normal(size=n)) + 1e-16 * rng.normal(size=(m, n))
    if rng.random() < 0.15:
        G[-1] = 1.2e-16 * rng.normal(size=n)  # a round-off row
    return G


def _admissible(rng, lower, upper, kwargs):
    """A force vector within the effective bounds, outside the dead zones."""
    lo, hi = lower.copy(), upper.copy()
    if "previous" in kwargs:
        step = kwargs["rate_limits"] * kwargs["dt"]
        lo = np.clip(kwargs["previous"] - step, lower, upper)
        hi = np.clip(kwargs["previous"] + step, lower, upper)
    f = rng.uniform(lo, hi)
    zones = kwargs.get("dead_zones")
    if zones is not None:
        for i in np.flatnonzero(np.abs(f) < zones):
            options = [c for c in (0.0, zones[i], -zones[i]) if lo[i] <= c <= hi[i]]
            f[i] = options[int(rng.integers(len(options)))] if options else f[i]
    return f


# ----------------------------------------------------------------------------- reference
@dataclass
class Reference:
    """Lexicographic optimum: weighted residual norm per level (force space)."""

    residuals: np.ndarray
    scales: np.ndarray
    forces: np.ndarray | None = None
    failed: bool = False
    notes: list[str] = field(default_factory=list)


def level_scales(problem) -> np.ndarray:
    """``scale_j`` (module docstring) per level."""
    out = []
    s = problem.force_scale
    for task_rows in problem.level_rows:
        w = np.sqrt(problem.row_weights[task_rows])
        G = problem.G[task_rows] * w[:, None] * s
        t = problem.target[task_rows] * w
        out.append(float(np.linalg.norm(t) + np.linalg.norm(G, 2)))
    out = np.array(out)
    if not (out > 0).any():
        return np.ones_like(out)
    return np.maximum(out, ROUND_OFF * out.max())


def level_residuals(problem, forces) -> np.ndarray:
    """Weighted residual norm of each level for ``forces`` (N)."""
    r = (problem.G @ forces - problem.target) * np.sqrt(problem.row_weights)
    return np.array([float(np.linalg.norm(r[rows])) for rows in problem.level_rows])


def effective_box(problem):
    """Effective bounds recomputed from the problem's inputs (not its precomputed ones)."""
    lo, hi = problem.lower.copy(), problem.upper.copy()
    if problem.previous is not None and np.isfinite(problem.rate_limits).any():
        step = problem.rate_limits * problem.dt
        lo = np.clip(problem.previous - step, problem.lower, problem.upper)
        hi = np.clip(problem.previous + step, problem.lower, problem.upper)
    return lo, hi


def piece_boxes(problem):
    """Every combination of dead-zone pieces, as (lo, hi) boxes; lost forces held near 0."""
    lo, hi = effective_box(problem)
    lost = problem.efficiency == 0 if problem.efficiency is not None else ~problem.G.any(0)
    options = []
    for i in range(problem.n):
        z = problem.dead_zones[i]
        if lost[i]:
            value = min(max(0.0, lo[i]), hi[i])
            if value != 0 and abs(value) < z:
                edge = np.sign(value) * z
                value = edge if lo[i] <= edge <= hi[i] else value
            options.append([(value, value)])
            continue
        if z == 0:
            options.append([(lo[i], hi[i])])
            continue
        pieces = []
        if lo[i] <= 0 <= hi[i]:
            pieces.append((0.0, 0.0))
        if max(lo[i], z) <= hi[i]:
            pieces.append((max(lo[i], z), hi[i]))
        if lo[i] <= min(hi[i], -z):
            pieces.append((lo[i], min(hi[i], -z)))
        options.append(pieces or [(lo[i], hi[i])])  # window inside the zone: the window wins
    for combo in itertools.product(*options):
        yield np.array([c[0] for c in combo]), np.array([c[1] for c in combo])


def reference(problem) -> Reference:
    """The lexicographic optimum over every dead-zone piece combination (module docstring)."""
    scales = level_scales(problem)
    best: Reference | None = None
    for lo, hi in piece_boxes(problem):
        candidate = _lexicographic(problem, lo, hi, scales)
        if candidate.failed:
            continue
        if best is None or _less(candidate.residuals, best.residuals, scales):
            best = candidate
    if best is None:
        return Reference(np.full(len(scales), np.nan), scales, failed=True)
    return best


def _less(a, b, scales, tol=1e-10):
    for u, v, s in zip(a, b, scales, strict=True):
        if u < v - tol * s:
            return True
        if u > v + tol * s:
            return False
    return False


def _lexicographic(problem, lo, hi, scales) -> Reference:
    s = problem.force_scale
    free = lo < hi
    x = np.where(free, 0.0, lo / s)  # scaled forces
    lo_x, hi_x = lo[free] / s[free], hi[free] / s[free]
    w = np.sqrt(problem.row_weights)
    held_rows: list[np.ndarray] = []
    held_values: list[np.ndarray] = []
    held_tol: list[np.ndarray] = []
    residuals = []
    for j, rows in enumerate(problem.level_rows):
        A = problem.G[rows][:, free] * s[free] * w[rows, None] / scales[j]
        b = (problem.target[rows] * w[rows] - problem.G[rows][:, ~free] @ (x[~free] * s[~free])
             * w[rows]) / scales[j]
        if not free.any():
            y = np.zeros(0)
        elif j == 0:
            y = lsq_linear(A, b, bounds=(lo_x, hi_x), method="bvls", tol=1e-14,
                           lsmr_tol="auto").x
            y = np.clip(y, lo_x, hi_x)
        else:
            y = _quadprog_stage(A, b, lo_x, hi_x, held_rows, held_values, held_tol)
            if y is None:
                return Reference(np.full(len(scales), np.nan), scales, failed=True)
        value = A @ y
        residuals.append(float(np.linalg.norm(value - b)) * scales[j])
        held_rows.append(A)
        held_values.append(value)
        held_tol.append(np.full(value.shape, 1e-10) + 1e-12 * np.abs(value))
    forces = x * s
    forces[free] = 0.0
    if free.any():
        forces[free] = y * s[free]
    return Reference(np.array(residuals), scales, forces)


def _quadprog_stage(A, b, lo, hi, held_rows, held_values, held_tol):
    """min |A y - b|^2 + 1e-12 |y|^2 within the box, the levels above held in their bands."""
    k = A.shape[1]
    H = A.T @ A + 1e-12 * np.eye(k)
    q = A.T @ b
    blocks = [np.eye(k), -np.eye(k)]
    rhs = [lo, -hi]
    for R, v, tol in zip(held_rows, held_values, held_tol, strict=True):
        blocks += [R, -R]
        rhs += [v - tol, -(v + tol)]
    C = np.vstack(blocks).T
    for attempt in (1.0, 10.0, 100.0):
        widened = [r if i < 2 else r - (attempt - 1) * 1e-10 for i, r in enumerate(rhs)]
        try:
            return quadprog.solve_qp(H, q, C, np.concatenate(widened), 0)[0]
        except ValueError:
            continue
    return None


# ----------------------------------------------------------------------------- judging
@dataclass
class Verdict:
    """How one allocation compares with the reference."""

    gaps: np.ndarray
    status: str
    false_infeasible: bool
    false_optimal: bool
    inadmissible: bool
    reference_failed: bool


def judge(problem, result, ref: Reference) -> Verdict:
    """Compare ``result`` (an AllocationResult) with the reference ``ref``."""
    f = result.forces
    lo, hi = effective_box(problem)
    tol = 1e-9 * problem.force_scale
    z = problem.dead_zones
    window_in_zone = ((lo > 0) & (hi < z)) | ((hi < 0) & (lo > -z))
    inside = (np.abs(f) > tol) & (np.abs(f) < z * (1 - 1e-9)) & ~window_in_zone
    lost = problem.efficiency == 0 if problem.efficiency is not None else np.zeros(problem.n, bool)
    lost_moving = lost & (np.abs(f) > np.maximum(np.abs(np.clip(0.0, lo, hi)), z) + tol)
    inadmissible = bool(((f < lo - tol) | (f > hi + tol)).any() or inside.any()
                        or lost_moving.any() or not np.isfinite(f).all())
    mine = level_residuals(problem, f)
    if ref.failed:
        return Verdict(np.full(mine.shape, np.nan), result.status, False, False, inadmissible,
                       True)
    gaps = (mine - ref.residuals) / ref.scales
    names = set(result.infeasible_tasks)
    false_inf = false_opt = False
    for j in range(len(problem.level_rows)):
        level_names = {t.name for t in problem.tasks if t.priority == problem.levels[j]}
        reported = bool(level_names & names)
        if result.status == "fallback":
            continue
        if reported and ref.residuals[j] <= ATTAINED * ref.scales[j] and gaps[:j].max(
                initial=0) <= 1e-6:
            false_inf = True
        if not reported and (ref.residuals[j] > UNATTAINED * ref.scales[j]
                             or mine[j] > UNATTAINED * ref.scales[j]):
            false_opt = True
    return Verdict(gaps, result.status, false_inf, false_opt, inadmissible, False)
