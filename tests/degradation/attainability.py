"""Independent attainability: an LP (or, with dead zones, a MILP) over the bounds, with scipy.

Nothing here calls an allocator: these decide whether a task *could* be delivered.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, linprog, milp

#: delivered means within this relative residual (|G f - t|_inf <= REL * |t|_inf)
REL = 1e-6
#: hqp holds its hard rows within an equality band (1e-8 in normalised, scaled rows, widened
#: 1e2x on retries): on the supply vessel that is up to ~1e-6 of the path target
HQP_REL = 1e-5


def best_alpha(G, t, lower, upper, zones=None) -> float:
    """Largest alpha in [0, 1] with ``G f = alpha t``, ``lower <= f <= upper`` (and, with
    ``zones``, each ``f_i`` either 0 or ``|f_i| >= z_i``). 0 when even alpha = 0 is infeasible."""
    G = np.atleast_2d(np.asarray(G, dtype=float))
    t = np.asarray(t, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    n = G.shape[1]
    scale = np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1e-300)
    Gs = G * scale  # variables f / scale, O(1)
    lo, hi = lower / scale, upper / scale
    row = np.maximum(np.abs(Gs).max(axis=1), 1e-300)[:, None]
    Gs, t = Gs / row, t / row[:, 0]
    zones = np.zeros(n) if zones is None else np.asarray(zones, dtype=float) / scale
    dz = np.flatnonzero(zones > 0)
    if not dz.size:
        cost = np.zeros(n + 1)
        cost[-1] = -1.0
        result = linprog(cost, A_eq=np.hstack([Gs, -t[:, None]]), b_eq=np.zeros(t.size),
                         bounds=[*zip(lo, hi, strict=True), (0.0, 1.0)], method="highs")
        return float(result.x[-1]) if result.status == 0 else 0.0
    # f_i = p_i - q_i for the dead-zone forces; z u <= p <= max(hi, 0) u, z v <= q <= ...,
    # u + v <= 1 (binaries): off, forward or reverse
    k = dz.size
    nv = n + 1 + 4 * k  # f, alpha, p, q, u, v
    P, Q, U, V = (n + 1 + j * k + np.arange(k) for j in range(4))
    rows, low, high = [], [], []

    def add(coefficients, a, b):
        line = np.zeros(nv)
        for index, value in coefficients:
            line[index] += value
        rows.append(line)
        low.append(a)
        high.append(b)

    for r in range(t.size):
        add([*((j, Gs[r, j]) for j in range(n)), (n, -t[r])], 0.0, 0.0)
    for m, i in enumerate(dz):
        add([(i, 1.0), (P[m], -1.0), (Q[m], 1.0)], 0.0, 0.0)
        add([(P[m], 1.0), (U[m], -zones[i])], 0.0, np.inf)
        add([(P[m], 1.0), (U[m], -max(hi[i], 0.0))], -np.inf, 0.0)
        add([(Q[m], 1.0), (V[m], -zones[i])], 0.0, np.inf)
        add([(Q[m], 1.0), (V[m], -max(-lo[i], 0.0))], -np.inf, 0.0)
        add([(U[m], 1.0), (V[m], 1.0)], -np.inf, 1.0)
    cost = np.zeros(nv)
    cost[n] = -1.0
    lb = np.concatenate([lo, [0.0], np.zeros(2 * k), np.zeros(2 * k)])
    ub = np.concatenate([hi, [1.0], np.full(2 * k, np.inf), np.ones(2 * k)])
    integrality = np.concatenate([np.zeros(n + 1 + 2 * k), np.ones(2 * k)])
    result = milp(cost, constraints=LinearConstraint(np.array(rows), low, high),
                  bounds=Bounds(lb, ub), integrality=integrality)
    return float(result.x[n]) if result.status == 0 else 0.0


def attainable(G, t, lower, upper, zones=None) -> bool:
    """Whether ``G f = t`` is reachable within the bounds (and dead zones)."""
    return best_alpha(G, t, lower, upper, zones) >= 1.0 - 1e-9


def delivered(residual, target, rel: float = REL) -> bool:
    """Whether a residual is within ``rel`` of the target (infinity norms)."""
    return float(np.abs(residual).max()) <= rel * max(float(np.abs(target).max()), 1e-300)
