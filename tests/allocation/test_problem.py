"""Problem validation, rate limits, and building a problem from a guidance task stack."""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation as al
from varact.errors import ValidationError

from .helpers import CRAB3


def tasks(n=3):
    return [al.Task("path", CRAB3[:2, :n], [0.1, 0.2], 1), al.Task("o", CRAB3[2:, :n], [0.3], 2)]


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"lower": [0, 0, np.nan]}, "lower"),
        ({"lower": [-1, -1]}, r"shape \(3,\).*shape \(2,\)"),
        ({"lower": [1, -1, -1], "upper": [0, 1, 1]}, r"lower\[0\]"),
        ({"dead_zones": [0.1, -0.1, 0]}, "dead_zones"),
        ({"rate_limits": [1, 1, 1]}, "dt"),
        ({"rate_limits": [1, 1, 1], "dt": 0.1}, "previous"),
        ({"rate_limits": [1, 0, 1], "dt": 0.1, "previous": [0, 0, 0]}, "rate_limits"),
        ({"efficiency": [1, 1.5, 1]}, "efficiency"),
        ({"effort_weight": [1, 0, 1]}, "effort_weight"),
        ({"preferred": [0, np.inf, 0]}, "preferred"),
    ],
)
def test_bad_problem_inputs(kwargs, match):
    args = {"lower": -np.ones(3), "upper": np.ones(3)}
    args.update(kwargs)
    lower, upper = args.pop("lower"), args.pop("upper")
    with pytest.raises(ValidationError, match=match):
        al.AllocationProblem(tasks(), lower, upper, **args)


def test_bad_task_inputs():
    with pytest.raises(ValidationError, match="target"):
        al.Task("t", np.eye(3), [1, 2])
    with pytest.raises(ValidationError, match="priority"):
        al.Task("t", np.eye(3), [1, 2, 3], priority=-1)
    with pytest.raises(ValidationError, match="NaN|finite"):
        al.Task("t", [[1, np.nan]], [1])
    with pytest.raises(ValidationError, match="columns"):
        al.AllocationProblem(
            [al.Task("a", np.eye(3), np.zeros(3)), al.Task("b", np.eye(2), np.zeros(2))],
            -np.ones(3),
            np.ones(3),
        )
    with pytest.raises(ValidationError, match="AllocationProblem"):
        al.get("qp").allocate("not a problem")


def test_rate_limits_intersect_bounds():
    problem = al.AllocationProblem(
        tasks(), -np.ones(3), np.ones(3), previous=[0.9, 0.0, -3.0], rate_limits=[1, 1, 1], dt=0.5
    )
    np.testing.assert_allclose(problem.lo, [0.4, -0.5, -1.0])
    np.testing.assert_allclose(problem.hi, [1.0, 0.5, -1.0])  # previous far outside: bound wins
    assert any("conflicts" in note for note in problem.notes)
    result = al.get("qp").allocate(problem)
    assert result.rate_limited[0] or result.forces[0] > 0.4
    assert result.forces[2] == -1.0


class GuidanceTask:
    def __init__(self, name, S, target, priority, weight=1.0):
        self.name, self.S, self.target = name, np.atleast_2d(S), np.atleast_1d(target)
        self.priority, self.weight = priority, weight


class Stack:
    def __init__(self, tasks):
        self.tasks = tasks


def test_problem_from_tasks_builds_affine_map():
    rng = np.random.default_rng(2)
    M = np.diag([3.0, 4.0, 2.0])
    bias = rng.normal(size=3)
    A = CRAB3 * [0.5, 1, 1]
    S_path = rng.normal(size=(2, 3))
    stack = Stack(
        [GuidanceTask("path", S_path, [0.2, 0.1], 1), GuidanceTask("o", [0, 0, 1], 0.3, 2, 2.0)]
    )
    problem = al.problem_from_tasks(
        stack, M, bias, A, -np.ones(3), np.ones(3), efficiency=[0.5, 1, 1]
    )
    f = rng.normal(size=3)
    nu_dot = np.linalg.solve(M, A @ f - bias)
    path = problem.tasks[0]
    np.testing.assert_allclose(path.G @ f - path.target, S_path @ nu_dot - [0.2, 0.1], atol=1e-12)
    assert problem.tasks[1].weights[0] == 2.0 and problem.actuation is not None
    same = al.problem_from_tasks(
        stack.tasks, None, bias, A, -np.ones(3), np.ones(3), M_inv=np.linalg.inv(M)
    )
    np.testing.assert_allclose(same.G, problem.G)
    eff = al.problem_from_tasks(
        stack,
        M,
        bias,
        A,
        -np.ones(3),
        np.ones(3),
        efficiency=[0.5, 1, 1],
        effort="efficiency",
        effort_linear=0.1,
    )
    np.testing.assert_allclose(eff.effort_weight, [4, 1, 1])
    np.testing.assert_allclose(eff.effort_linear, [0.1, 0, 0])
    with pytest.raises(ValidationError, match="S"):
        al.problem_from_tasks(
            [GuidanceTask("bad", np.eye(2), [0, 0], 1)], M, bias, A, -np.ones(3), np.ones(3)
        )
    with pytest.raises(ValidationError, match="task_stack"):
        al.problem_from_tasks(3.0, M, bias, A, -np.ones(3), np.ones(3))


def test_problem_from_vehicle_with_plant_preset():
    plant = pytest.importorskip("varact.plant")
    vehicle = plant.crab3()
    state = np.array([0.0, 0.0, 0.1, 0.5, 0.1, 0.2])
    stack = [
        GuidanceTask("path", np.eye(3)[:2], [0.1, 0.0], 1),
        GuidanceTask("o", [0, 0, 1], 0.2, 2),
    ]
    problem = al.problem_from_vehicle(vehicle, 0.0, state, stack, previous=np.zeros(3), dt=0.05)
    result = al.get("hqp").allocate(problem)
    tau = vehicle.actuation_matrix(0.0, state) @ result.forces
    nu_dot = vehicle.dynamics.accelerations(state, tau)
    np.testing.assert_allclose(nu_dot[:2], [0.1, 0.0], atol=1e-6)
    assert (np.abs(result.forces) <= vehicle.upper + 1e-12).all()
