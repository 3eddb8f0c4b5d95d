"""Constrained allocators on random problems: limits, dead zones, optimality, lost thrusters."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from varact import allocation as al
from varact.allocation.backends import BACKEND_ACCURACY

from .helpers import (
    ALL_BACKENDS,
    CONSTRAINED,
    EFFORT,
    EXACT_BACKENDS,
    brute_force_dead_zones,
    objective,
    problems,
    reference_qp,
)

SETTINGS = settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


def make(name, solver=None, **options):
    if solver is not None and name != "wls":
        options["solver"] = solver
    return al.get(name, **options)


def assert_admissible(problem, result, rtol=1e-9, allow_fallback=False):
    f = result.forces
    scale = np.maximum(problem.force_scale, 1.0)
    assert f.shape == (problem.n,)
    assert np.isfinite(f).all()
    assert (f >= problem.lower - rtol * scale).all() and (f <= problem.upper + rtol * scale).all()
    assert (f >= problem.lo - rtol * scale).all() and (f <= problem.hi + rtol * scale).all(), (
        "rate limit violated"
    )
    z = problem.dead_zones
    inside = (np.abs(f) > 0) & (np.abs(f) < z * (1 - 1e-9))
    # a rate-limit window inside the dead zone that excludes 0 has no admissible value:
    # the rate limit wins there (documented), so only the other forces are checked
    no_admissible = (problem.lo > 0) & (problem.hi < z) | (problem.hi < 0) & (problem.lo > -z)
    assert not (inside & ~no_admissible).any(), f"dead zone violated: {f} zones {z}"
    for task in problem.tasks:
        np.testing.assert_allclose(result.achieved[task.name], task.G @ f, atol=1e-12)
    allowed = ("optimal", "task_infeasible", "work_limit") + (
        ("fallback",) if allow_fallback else ()
    )
    assert result.status in allowed, result.notes


@pytest.mark.parametrize("name", CONSTRAINED + ("pinv-clip", "redistributed"))
@SETTINGS
@given(problem=problems(dead_zones=True, rate=True))
def test_forces_admissible_every_allocator(name, problem):
    result = al.get(name).allocate(problem)
    assert_admissible(problem, result)
    if name in CONSTRAINED:  # lost: exactly 0, or as close to it as the rate limit allows
        nearest_zero = np.clip(0.0, problem.lo, problem.hi)
        lost = problem.lost
        moved = np.abs(result.forces[lost]) - np.abs(nearest_zero[lost])
        # exactly the value nearest 0, or the edge of the dead zone when that value is inside it
        assert ((moved == 0) | (np.abs(result.forces[lost]) == problem.dead_zones[lost])).all()


@pytest.mark.parametrize("solver", ALL_BACKENDS)
@pytest.mark.parametrize("name", ("qp", "hqp"))
@settings(max_examples=20, deadline=None, derandomize=True)
@given(problem=problems(dead_zones=True, rate=True))
def test_forces_admissible_every_backend(name, solver, problem):
    result = make(name, solver).allocate(problem)
    # first-order / interior-point backends may fail on thin equality bands (a few % of these
    # random problems with hqp): the fallback must then still be admissible
    assert_admissible(problem, result, rtol=1e-9, allow_fallback=solver not in EXACT_BACKENDS)
    assert result.solver == solver


@pytest.mark.parametrize("name", CONSTRAINED)
@SETTINGS
@given(problem=problems(lost=True))
def test_lost_thruster_exactly_zero(name, problem):
    result = al.get(name).allocate(problem)
    assert (result.forces[problem.efficiency == 0] == 0.0).all()


@pytest.mark.parametrize("name,solver", [("qp", s) for s in EXACT_BACKENDS] + [("wls", None)])
@SETTINGS
@given(problem=problems(rate=True), gamma=st.sampled_from([1.0, 10.0, 1e3]))
def test_weighted_optimal_against_quadprog(name, solver, problem, gamma):
    result = make(name, solver, gamma=gamma).allocate(problem)
    reference = reference_qp(problem, gamma)
    j_alloc = objective(problem, result.forces, gamma)
    j_ref = objective(problem, reference, gamma)
    assert j_alloc <= j_ref + 1e-6 * (abs(j_ref) + 1e-9)
    scale = problem.force_scale
    np.testing.assert_allclose(result.forces / scale, reference / scale, atol=1e-6)


@pytest.mark.parametrize("solver", [s for s in ALL_BACKENDS if s not in EXACT_BACKENDS])
@settings(max_examples=10, deadline=None, derandomize=True)
@given(problem=problems(rate=True))
def test_first_order_backends_within_their_documented_accuracy(solver, problem):
    gamma = 1e3
    result = al.get("qp", solver=solver, gamma=gamma).allocate(problem)
    reference = reference_qp(problem, gamma)
    tol = BACKEND_ACCURACY[solver]
    j_alloc = objective(problem, result.forces, gamma)
    j_ref = objective(problem, reference, gamma)
    assert j_alloc <= j_ref + tol * (abs(j_ref) + 1e-6)
    np.testing.assert_allclose(
        result.forces / problem.force_scale, reference / problem.force_scale, atol=10 * tol
    )


def kkt_residual(problem, f, gamma, effort=EFFORT):
    """Projected-gradient residual of the weighted QP at f (0 at the optimum)."""
    from .helpers import h_ref, weighted_factors

    rho = weighted_factors(problem, gamma)
    free = ~problem.lost
    s = problem.force_scale
    mu = effort * h_ref(problem, rho)
    grad = 2 * problem.G.T @ (rho * (problem.G @ f - problem.target))
    grad += 2 * mu * problem.effort_weight * (f - problem.preferred) / s**2
    step = np.clip(f - grad * s**2, problem.lo, problem.hi) - f
    return np.abs(step[free] / s[free]).max() if free.any() else 0.0


@SETTINGS
@given(problem=problems(rate=True))
def test_qp_kkt_residual_small(problem):
    result = al.get("qp", gamma=100.0).allocate(problem)
    grad_scale = 1 + 2 * 100.0 * np.abs(problem.G).max() ** 2 * problem.force_scale.max() ** 2
    assert kkt_residual(problem, result.forces, 100.0) <= 1e-8 * grad_scale


@pytest.mark.parametrize("name", ("qp", "wls"))
@settings(max_examples=20, deadline=None, derandomize=True)
@given(problem=problems(n_min=2, n_max=5, dead_zones=True, rate=True))
def test_dead_zones_exact_equals_brute_force(name, problem):
    gamma = 100.0
    result = al.get(name, gamma=gamma).allocate(problem)
    assert result.status == "optimal"
    best, _ = brute_force_dead_zones(problem, gamma)
    j_alloc = objective(problem, result.forces, gamma)
    assert j_alloc <= best + 1e-6 * (abs(best) + 1e-9)
    assert j_alloc >= best - 1e-6 * (abs(best) + 1e-9)  # and it is admissible (brute force is min)


def test_dead_zone_six_thrusters_brute_force():
    rng = np.random.default_rng(7)
    for _ in range(3):
        n = 6
        a = rng.uniform(-np.pi, np.pi, n)
        A = np.vstack([np.cos(a), np.sin(a), rng.uniform(-1, 1, n)])
        tasks = [al.Task("path", A[:2], rng.normal(size=2) * 0.5, 1), al.Task("o", A[2:], [0.2], 2)]
        problem = al.AllocationProblem(tasks, -np.ones(n), np.ones(n), dead_zones=np.full(n, 0.25))
        # a larger effort than the default: the quadprog reference needs a well-conditioned H
        result = al.get("qp", gamma=100.0, effort=1e-4).allocate(problem)
        best, _ = brute_force_dead_zones(problem, 100.0, effort=1e-4)
        value = objective(problem, result.forces, 100.0, effort=1e-4)
        assert value == pytest.approx(best, rel=1e-6, abs=1e-12)


def test_dead_zone_work_limit_reported():
    rng = np.random.default_rng(3)
    n = 8
    a = rng.uniform(-np.pi, np.pi, n)
    A = np.vstack([np.cos(a), np.sin(a), rng.uniform(-1, 1, n)])
    tasks = [al.Task("path", A[:2], [0.05, -0.03], 1), al.Task("o", A[2:], [0.02], 2)]
    problem = al.AllocationProblem(tasks, -np.ones(n), np.ones(n), dead_zones=np.full(n, 0.3))
    result = al.get("qp", max_nodes=2).allocate(problem)
    assert result.status == "work_limit"
    assert any("work limit" in note for note in result.notes)
    assert_admissible(problem, result)


def test_efficiency_effort_switches_weak_thruster_off():
    # four thrusters, any three can do the job; thruster 3 is weak
    A_geo = np.array(
        [[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0], [1.0, -1.0, 1.0, -1.0]]
    ) + np.array([[0.0, 0.0, 0.0, 0.3], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    d = np.array([1.0, 1.0, 1.0, 0.4])
    A = A_geo * d
    for name in CONSTRAINED:
        weight, linear = al.efficiency_effort(d, linear=0.05)
        plain = al.AllocationProblem(
            [al.Task("all", A, [0.3, 0.2, 0.1])], -2 * np.ones(4), 2 * np.ones(4)
        )
        aware = al.AllocationProblem(
            [al.Task("all", A, [0.3, 0.2, 0.1])],
            -2 * np.ones(4),
            2 * np.ones(4),
            effort_weight=weight,
            effort_linear=linear,
            efficiency=d,
        )
        f_plain = al.get(name).allocate(plain).forces
        result = al.get(name).allocate(aware)
        assert f_plain[3] != 0.0
        assert result.forces[3] == 0.0, (name, result.forces)
        assert np.abs(result.residual["all"]).max() < 1e-3


def test_linear_effort_matches_sign_enumeration():
    from .helpers import h_ref, l1_scale

    rng = np.random.default_rng(11)
    n = 4
    a = rng.uniform(-np.pi, np.pi, n)
    A = np.vstack([np.cos(a), np.sin(a), rng.uniform(-1, 1, n)])
    problem = al.AllocationProblem(
        [al.Task("all", A, [0.4, -0.2, 0.3])],
        -np.ones(n),
        np.ones(n),
        effort_linear=[0.0, 0.2, 0.0, 0.1],
    )
    result = al.get("qp", solver="quadprog").allocate(problem)
    # enumerate the signs of the two L1 forces with quadprog on each orthant
    import itertools

    import quadprog

    mu = EFFORT * h_ref(problem)
    best = np.inf
    for signs in itertools.product((-1.0, 1.0), repeat=2):
        lo = problem.lo.copy()
        hi = problem.hi.copy()
        c = np.zeros(n)
        for k, i in enumerate((1, 3)):
            if signs[k] > 0:
                lo[i] = 0.0
            else:
                hi[i] = 0.0
            c[i] = signs[k] * l1_scale(problem) * problem.effort_linear[i]
        H = A.T @ A + mu * np.eye(n)
        b = A.T @ problem.target - 0.5 * c
        C = np.hstack([np.eye(n), -np.eye(n)])
        f = quadprog.solve_qp(H, b, C, np.concatenate([lo, -hi - 1e-13 * (hi == lo)]), 0)[0]
        value = objective(problem, f, 1.0)
        best = min(best, value)
    assert objective(problem, result.forces, 1.0) == pytest.approx(best, rel=1e-7, abs=1e-12)


def test_build_returns_the_qp_for_inspection():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(3, 4))
    problem = al.AllocationProblem([al.Task("t", A, [0.1, 0.2, 0.3])], -np.ones(4), np.ones(4))
    qp = al.get("qp").build(problem)
    assert isinstance(qp, al.QPData)
    assert qp.H.shape == (4, 4) and qp.C.shape == (0, 4)
    hard = al.get("qp", path="hard").build(problem)
    assert hard.C.shape == (3, 4)
    assert al.get("pinv-zeta").build(problem) is None
