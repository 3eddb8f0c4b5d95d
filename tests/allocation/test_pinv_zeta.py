"""pinv-zeta against the source report's formulas (eqs. 16-20) on hand-made cases."""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation as al

from .helpers import CRAB3


class GuidanceTask:
    """Duck-typed guidance task (name, S, target, priority, weight)."""

    def __init__(self, name, S, target, priority, weight=1.0):
        self.name, self.S, self.target = name, np.atleast_2d(S), np.atleast_1d(target)
        self.priority, self.weight = priority, weight


def report_case(d, beta=0.3, nu=0.8, r=0.2, m=1.0, J=1.0):
    """Rigid body of eq. (9): the report's B (eq. 17), b, and the equivalent task stack."""
    B = np.array(
        [
            [np.cos(beta) / m, np.sin(beta) / m, 0.0],
            [-np.sin(beta) / (m * nu), np.cos(beta) / (m * nu), 0.0],
            [0.0, 0.0, 1.0 / J],
        ]
    )
    b = np.array([0.0, -r, 0.0])
    A = CRAB3 * np.asarray(d, float)
    u, v = nu * np.cos(beta), nu * np.sin(beta)
    M = np.diag([m, m, J])
    bias = np.array([-m * r * v, m * r * u, 0.0])  # n(nu) of the rigid body, eq. (9)
    T = np.array([[np.cos(beta), np.sin(beta), 0.0], [-np.sin(beta) / nu, np.cos(beta) / nu, 0.0]])
    y_d = np.array([0.4, -0.7, 0.9])  # (nu_dot, beta_dot, theta_ddot) wanted
    stack = [GuidanceTask("path", T, y_d[:2], 1), GuidanceTask("orient", [0, 0, 1], y_d[2], 2)]
    return B, b, A, M, bias, stack, y_d


def zeta(rank):
    if rank <= 1:
        return np.zeros((0, 3))
    if rank == 2:
        return np.eye(3)[:2]
    return np.eye(3)


@pytest.mark.parametrize(
    "d,rank",
    [
        ([1, 1, 1], 3),
        ([0.5, 1, 0.7], 3),
        ([0, 1, 1], 2),
        ([1, 0, 1], 2),
        ([0, 0, 1], 1),
        ([0, 0, 0], 0),
    ],
)
def test_matches_report_equation_20(d, rank):
    B, b, A, M, bias, stack, y_d = report_case(d)
    Z = zeta(rank)
    expected = np.linalg.pinv(Z @ B @ A) @ (Z @ (y_d - b)) if Z.shape[0] else np.zeros(3)
    problem = al.problem_from_tasks(stack, M, bias, A, -np.inf * np.ones(3), np.inf * np.ones(3))
    result = al.get("pinv-zeta").allocate(problem)
    assert result.info["rank"] == rank
    np.testing.assert_allclose(result.forces, expected, atol=1e-12)
    if rank == 3:  # eq. (18): the exact inverse achieves every task
        np.testing.assert_allclose(B @ A @ result.forces + b, y_d, atol=1e-12)
    if rank == 2:  # eq. (19): the path rows are achieved, the orientation dropped
        np.testing.assert_allclose((B @ A @ result.forces + b)[:2], y_d[:2], atol=1e-12)
        assert result.info["dropped_tasks"] == ("orient",)


def test_rank_tolerance_is_relative_and_documented():
    A = CRAB3 * np.array([1e-10, 1.0, 1.0])
    problem = al.AllocationProblem(
        [al.Task("p", A[:2], [0.1, 0.2], 1), al.Task("o", A[2:], [0.3], 2)],
        -np.ones(3),
        np.ones(3),
        actuation=A,
    )
    assert al.get("pinv-zeta").allocate(problem).info["rank"] == 2  # 1e-10 < 1e-9 * sigma_max
    assert al.get("pinv-zeta", rank_tol=1e-12).allocate(problem).info["rank"] == 3


def test_unbounded_as_efficiency_vanishes_and_ignores_limits():
    forces = []
    for d1 in (1e-1, 1e-2, 1e-3):
        A = CRAB3 * np.array([d1, 1, 1])
        problem = al.AllocationProblem(
            [al.Task("p", A[:2], [0.1, 0.2], 1), al.Task("o", A[2:], [0.3], 2)],
            -np.ones(3),
            np.ones(3),
        )
        forces.append(np.abs(al.get("pinv-zeta").allocate(problem).forces).max())
    assert forces[2] > 5 * forces[1] > 25 * forces[0] > 1  # grows like 1 / d, beyond the limits


def test_pinv_clip_is_clipped_zeta():
    A = CRAB3 * np.array([0.05, 1, 1])
    problem = al.AllocationProblem(
        [al.Task("p", A[:2], [0.1, 0.2], 1), al.Task("o", A[2:], [0.3], 2)],
        -np.ones(3),
        np.ones(3),
    )
    raw = al.get("pinv-zeta").allocate(problem).forces
    np.testing.assert_array_equal(al.get("pinv-clip").allocate(problem).forces, np.clip(raw, -1, 1))
