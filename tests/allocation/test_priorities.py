"""Priority semantics: strict (hqp, hard qp) versus weighted (qp) on crab3 with limits."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from varact import allocation as al

from .helpers import CRAB3, h_ref, objective, problems, reference_qp, weighted_factors


def crab_problem(d, path, orient, limit=2.0):
    A = CRAB3 * np.asarray(d, float)
    tasks = [al.Task("path", A[:2], path, 1), al.Task("orient", A[2:], [orient], 2)]
    return al.AllocationProblem(tasks, -limit * np.ones(3), limit * np.ones(3), efficiency=d)


def test_path_exact_when_orientation_is_not_attainable():
    problem = crab_problem([1, 1, 1], [0.5, -0.4], 5.0)  # |torque| 5 needs forces > 2 N
    for name, options in (("hqp", {}), ("qp", {"path": "hard"})):
        result = al.get(name, **options).allocate(problem)
        assert np.abs(result.residual["path"]).max() < 1e-7, name
        assert abs(result.residual["orient"][0]) > 0.1
        if name == "hqp":  # every level is strict: the orientation level is reported
            assert result.infeasible_tasks == ("orient",)
        else:  # only priority 1 is hard, and it is attained
            assert result.status == "optimal"
    weighted = al.get("qp", gamma=1e4).allocate(problem)
    # stated bound: gamma |r_path|^2 <= J(hqp forces), since the weighted optimum beats them
    strict = al.get("hqp").allocate(problem).forces
    bound = np.sqrt(objective(problem, strict, 1e4) / 1e4)
    assert np.linalg.norm(weighted.residual["path"]) <= bound
    assert np.linalg.norm(weighted.residual["path"]) > 1e-7  # and it is really weighted


def test_hard_path_not_attainable_reports_and_gets_closest():
    problem = crab_problem([1, 1, 1], [8.0, 0.0], 0.0)  # far beyond the limits
    for name, options in (("hqp", {}), ("qp", {"path": "hard"})):
        result = al.get(name, **options).allocate(problem)
        assert result.status == "task_infeasible"
        assert "path" in result.infeasible_tasks
        # closest attainable: equals the single-level optimum of the path level alone
        alone = al.AllocationProblem(
            [problem.tasks[0]], problem.lower, problem.upper, efficiency=problem.efficiency
        )
        best = reference_qp(alone, 1.0, effort=1e-9)
        r_best = np.linalg.norm(alone.tasks[0].residual(best))
        assert np.linalg.norm(result.residual["path"]) == pytest.approx(r_best, rel=1e-6)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(problem=problems(n_min=3, n_max=6, rate=True), solver=st.sampled_from(["daqp", "quadprog"]))
def test_hqp_is_lexicographic(problem, solver):
    result = al.get("hqp", solver=solver).allocate(problem)
    assert result.status in ("optimal", "task_infeasible")
    path = problem.tasks[0]
    # level 1: the single-level optimum of level 1 (reference: quadprog, tiny regulariser)
    alone = al.AllocationProblem(
        [path],
        problem.lower,
        problem.upper,
        efficiency=problem.efficiency,
        previous=problem.previous,
        rate_limits=problem.rate_limits,
        dt=problem.dt,
    )
    best1 = reference_qp(alone, 1.0, effort=1e-9)
    r1_best = float(np.sum(path.residual(best1) ** 2))
    r1 = float(np.sum(result.residual["path"] ** 2))
    scale = float(np.sum(path.target**2)) + 1e-6
    assert r1 <= r1_best + 1e-6 * (r1_best + scale)
    # level 2: optimal among the forces keeping level 1 (reference: heavily weighted QP)
    factors = np.concatenate([np.full(2, 1e6), np.ones(1)])
    best12 = reference_qp(problem, 1.0, effort=1e-7, factors=factors)
    r2_ref = float(np.sum(problem.tasks[1].residual(best12) ** 2))
    r2 = float(np.sum(result.residual["orient"] ** 2))
    # (the reference is itself a 1e6-weighted approximation of the strict hierarchy)
    assert r2 <= r2_ref + 1e-5 * (r2_ref + float(np.sum(problem.tasks[1].target ** 2)) + 1e-3)


def test_effort_scale_invariance():
    rng = np.random.default_rng(5)
    A = rng.normal(size=(3, 5))
    t = rng.normal(size=3)
    lo, hi = -np.ones(5), np.ones(5)
    base = al.AllocationProblem(
        [al.Task("a", A[:2], t[:2], 1), al.Task("b", A[2:], t[2:], 2)], lo, hi
    )
    scaled = al.AllocationProblem(
        [al.Task("a", 1e-6 * A[:2], 1e-6 * t[:2], 1), al.Task("b", 1e-6 * A[2:], 1e-6 * t[2:], 2)],
        lo,
        hi,
    )
    for name in ("qp", "hqp", "wls"):
        np.testing.assert_allclose(
            al.get(name).allocate(base).forces, al.get(name).allocate(scaled).forces, atol=1e-7
        )
    assert h_ref(base) > 0 and weighted_factors(base, 10.0)[0] == 10.0
