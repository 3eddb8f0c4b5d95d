"""Bad input to the allocators is refused at construction, naming the option (issue 11 item 5)."""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation as al
from varact.errors import ValidationError


def unbounded_problem():
    A = np.array([[1.0, 0.5, -0.2], [0.0, 1.0, 0.7]])
    return al.AllocationProblem([al.Task("a", A, [0.3, -0.4])], np.full(3, -np.inf),
                                np.full(3, np.inf))


@pytest.mark.parametrize("name", ["qp", "hqp"])
def test_quadprog_without_any_finite_bound(name):
    problem = unbounded_problem()
    result = al.get(name, solver="quadprog").allocate(problem)
    assert result.status == "optimal", result.notes
    reference = al.get(name, solver="daqp").allocate(problem)
    np.testing.assert_allclose(result.forces, reference.forces, atol=1e-9)
    if name == "hqp":  # strict: the task is met (qp trades a 1e-3 relative effort)
        assert np.abs(result.residual["a"]).max() < 1e-6


@pytest.mark.parametrize("where", ["G", "target"])
def test_complex_task_data_is_refused(where):
    G = np.array([[1.0, 2.0]], dtype=complex)  # a zero imaginary part is harmless
    target = np.array([1.0], dtype=complex)
    assert al.Task("a", G, target).G.dtype == float
    if where == "G":
        G[0, 1] += 1e-3j
    else:
        target[0] += 2j
    with pytest.raises(ValidationError, match=f"task 'a': {where}.*real"):
        al.Task("a", G, target)


@pytest.mark.parametrize(("name", "options", "named"), [
    ("hqp", {"band": -1e-8}, "band"),
    ("hqp", {"band": 0.0}, "band"),
    ("qp", {"band": -1e-8}, "band"),
    ("hqp", {"reg": -1e-8}, "reg"),
    ("hqp", {"solver_options": {"primal_tol": "tight"}}, "primal_tol"),
    ("qp", {"solver": "osqp", "solver_options": {"eps_abs": 1e-9, "no_such_setting": 1}},
     "no_such_setting"),
    ("qp", {"solver": "osqp", "solver_options": {"max_iter": "many"}}, "max_iter"),
    ("hqp", {"solver": "proxsuite", "solver_options": {"no_such_setting": 1}},
     "no_such_setting"),
    ("qp", {"solver": "quadprog", "solver_options": {"no_such_setting": 1}}, "no_such_setting"),
])
def test_bad_allocator_options_refused_at_construction(name, options, named):
    with pytest.raises(ValidationError) as info:
        al.get(name, **options)
    assert named in str(info.value)


def test_valid_solver_options_still_accepted():
    allocator = al.get("qp", solver="osqp", solver_options={"eps_abs": 1e-9})
    problem = unbounded_problem()
    assert allocator.allocate(problem).status == "optimal"
