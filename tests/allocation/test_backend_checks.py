"""Approximate backends are checked before their answer is used; exact vs approximate listed.

Issue 11 item 4: osqp / proxsuite reported "optimal" with objectives far above the optimum.
"""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation as al
from varact.allocation.formulation import objective_value, priority_row_factors

from .stress import random_problem


def weighted_objective(problem, allocator, forces):
    x = (forces / problem.force_scale)[problem.free]
    factors = priority_row_factors(problem, allocator.gamma)
    return objective_value(problem, x, factors, allocator.effort)


# problems (seeds of tests/allocation/stress.py) on which these backends used to report
# "optimal" 0.4 % to 27 % above the optimum
CASES = [("osqp", 39), ("osqp", 266), ("osqp", 65), ("proxsuite", 200), ("proxqp", 52)]


@pytest.mark.parametrize(("solver", "seed"), CASES)
def test_approximate_answers_are_checked(solver, seed):
    if solver not in al.available_backends():
        pytest.skip(f"{solver} not installed")
    problem = random_problem(np.random.default_rng(seed))
    allocator = al.get("qp", solver=solver)
    result = allocator.allocate(problem)
    exact = al.get("qp", solver="quadprog")
    best = weighted_objective(problem, exact, exact.allocate(problem).forces)
    assert result.status == "optimal"
    assert weighted_objective(problem, allocator, result.forces) <= best * (1 + 1e-5) + 1e-300


def test_a_budget_cut_answer_is_replaced_by_the_exact_one_and_said_so():
    problem = random_problem(np.random.default_rng(39))
    crippled = al.get("qp", solver="osqp", solver_options={"max_iter": 3, "polishing": False})
    result = crippled.allocate(problem)
    exact = al.get("qp", solver="quadprog").allocate(problem)
    assert result.status == "optimal"
    np.testing.assert_allclose(result.forces, exact.forces, atol=1e-9 * problem.force_scale.max())
    assert sum(crippled.rejected.values()) >= 1
    assert any("quadprog" in note for note in result.notes), result.notes


def test_backends_say_whether_they_are_exact(capsys):
    from varact.allocation.backends import EXACT_BACKENDS, backend_facts

    facts = {f.name: f for f in backend_facts()}
    assert facts["daqp"].exact and facts["quadprog"].exact
    for name in ("osqp", "proxsuite", "proxqp", "clarabel"):
        if name in facts:
            assert not facts[name].exact
    assert set(facts) == set(al.available_backends())
    assert EXACT_BACKENDS >= {"daqp", "quadprog"}
    from varact.cli import main

    main(["list"])
    out = capsys.readouterr().out
    assert "daqp (exact" in out and "quadprog (exact" in out
    assert "osqp (approximate" in out
