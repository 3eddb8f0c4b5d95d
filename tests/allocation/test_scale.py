"""Scale: the solution does not depend on the units of the tasks (L1 effort, extreme scales)."""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation as al

from .helpers import geometry

FIVE = geometry([0.3, 1.9, -2.2, 0.9, -0.7], [-1.0, -0.5, 0.2, 0.8, 1.0],
                [0.4, -0.6, 0.5, -0.3, 0.1])


def build(factor, **kwargs):
    A = FIVE * factor
    tasks = [al.Task("path", A[:2], np.array([0.8, -0.5]) * factor, 1),
             al.Task("orient", A[2:], [0.3 * factor], 2)]
    return al.AllocationProblem(tasks, -2 * np.ones(5), 2 * np.ones(5), **kwargs)


@pytest.mark.parametrize(("name", "options"), [
    ("qp", {"solver": "daqp"}), ("qp", {"solver": "quadprog"}), ("wls", {}),
    ("hqp", {"solver": "daqp"}), ("hqp", {"solver": "quadprog"}),
])
def test_l1_effort_is_relative_to_the_task_scale(name, options):
    linear = [0.0, 0.3, 0.05, 0.4, 0.0]
    base = al.get(name, **options).allocate(build(1.0, effort_linear=linear))
    small = al.get(name, **options).allocate(build(1e-6, effort_linear=linear))
    assert base.status == small.status == "optimal"
    np.testing.assert_allclose(small.forces, base.forces, atol=1e-7)
    # and the L1 term acts at both scales: a force is switched off exactly
    assert (base.forces == 0).any()


def extreme_problem(factor):
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 5))
    f = rng.uniform(-0.5, 0.5, 5)  # reachable within the unit box
    tasks = [al.Task("path", A[:2] * factor, A[:2] @ f * factor, 1),
             al.Task("orient", A[2:] * factor, A[2:] @ f * factor, 2)]
    return al.AllocationProblem(tasks, -np.ones(5), np.ones(5))


CONFIGURATIONS = [("wls", {})] + [
    (name, {"solver": solver})
    for name in ("qp", "hqp")
    for solver in ("daqp", "quadprog", "proxsuite", "proxqp", "osqp", "clarabel")
    if solver in al.available_backends()
]


@pytest.mark.parametrize("factor", [1e-170, 1e200])
@pytest.mark.parametrize(("name", "options"), CONFIGURATIONS)
def test_extreme_task_scales_solve_like_unit_scale(name, options, factor):
    unit = al.get(name, **options).allocate(extreme_problem(1.0))
    scaled = al.get(name, **options).allocate(extreme_problem(factor))
    assert unit.status == scaled.status == "optimal"
    np.testing.assert_allclose(scaled.forces, unit.forces, atol=1e-6)
    for task in scaled.problem.tasks:  # what is achieved scales with the task
        np.testing.assert_allclose(scaled.residual[task.name] / factor,
                                   unit.residual[task.name], rtol=1e-5, atol=1e-9)


def test_targets_no_force_can_approach_are_refused():
    from varact.errors import ValidationError

    with pytest.raises(ValidationError, match="path.*target"):
        al.AllocationProblem([al.Task("path", [[1e-200, 0.0]], [1e-50])], [-1, -1], [1, 1])
    with pytest.raises(ValidationError, match="overflows"):
        al.AllocationProblem([al.Task("path", [[1e300, 0.0]], [1.0])], [-1, -1], [1, 1],
                             force_scale=[1e10, 1.0])
