"""Strict priorities (hqp) never miss an attainable level: reproducers and a property test.

The property test compares hqp with an independent lexicographic reference (bvls for level 1,
quadprog for the lower levels, brute force over the dead-zone pieces: tests/allocation/stress.py)
on hostile random problems; benchmarks/stress_allocation.py runs the same check on 10^4.
"""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation as al

from .stress import judge, level_residuals, random_problem, reference

SOLVERS = ("daqp", "quadprog")


@pytest.mark.parametrize("solver", SOLVERS)
def test_l1_effort_does_not_enter_the_level_stages(solver):
    G = 1e-3 * np.array([[1.0, 0.5, -0.3], [0.2, -1.0, 0.4]])
    target = G @ np.array([0.5, -0.3, 0.7])  # attainable within the unit box
    problem = al.AllocationProblem(
        [al.Task("a", G, target, 1)], -np.ones(3), np.ones(3), effort_linear=0.3
    )
    result = al.get("hqp", solver=solver).allocate(problem)
    assert result.status == "optimal"
    assert np.linalg.norm(result.residual["a"]) <= 1e-6 * np.linalg.norm(target)
    assert (np.abs(result.forces) <= 1.0).all()
    # the L1 effort still acts where it may: among the exact solutions, fewest forces used
    assert np.count_nonzero(result.forces) == 2


@pytest.mark.parametrize("solver", SOLVERS)
def test_round_off_row_with_round_off_target_is_attained(solver):
    G = np.array([[1.0, 1.0, -1.0], [1.2e-16, 0.0, 1.2e-16]])
    problem = al.AllocationProblem(
        [al.Task("a", G, [0.5, 2.4e-17], 1)], -np.ones(3), np.ones(3)
    )
    result = al.get("hqp", solver=solver).allocate(problem)
    assert result.status == "optimal" and result.infeasible_tasks == ()
    assert abs(result.residual["a"][0]) <= 1e-7


@pytest.mark.parametrize("solver", SOLVERS)
def test_large_effort_weights_do_not_bias_the_level_stages(solver):
    G = np.array([[1.0, 1.0], [1.0, -1.0]])
    tasks = [al.Task("path", G[:1], [1.5], 1), al.Task("orient", G[1:], [5.0], 2)]
    # the weights the efficiency effort gives d = 0.5 and d <= 0.01 (its cap)
    problem = al.AllocationProblem(tasks, -np.ones(2), np.ones(2), effort_weight=[4.0, 1e4])
    result = al.get("hqp", solver=solver).allocate(problem)
    assert result.infeasible_tasks == ("orient",)  # path is attainable: x = (1, 0.5)
    assert abs(result.residual["path"][0]) <= 1e-6
    # orient: the best the box allows with path held, x1 - x2 = 1 - 0.5
    assert result.residual["orient"][0] == pytest.approx(0.5 - 5.0, abs=1e-6)


@pytest.mark.slow
def test_hqp_matches_the_lexicographic_reference_on_hostile_problems():
    count = 500
    failures = {solver: [] for solver in SOLVERS}
    for seed in range(100_000, 100_000 + count):
        problem = random_problem(np.random.default_rng(seed))
        ref = reference(problem)
        assert not ref.failed, seed
        for solver in SOLVERS:
            result = al.get("hqp", solver=solver).allocate(problem)
            verdict = judge(problem, result, ref)
            bad = []
            if verdict.gaps[0] > 1e-6:
                bad.append(f"level-1 gap {verdict.gaps[0]:.1e}")
            if verdict.false_infeasible or verdict.false_optimal:
                bad.append(f"false status {result.status} {result.infeasible_tasks}")
            if verdict.inadmissible:
                bad.append("inadmissible forces")
            if result.status == "fallback":
                bad.append("fallback")
            if bad:
                failures[solver].append((seed, bad, level_residuals(problem, result.forces)))
    assert failures == {solver: [] for solver in SOLVERS}
