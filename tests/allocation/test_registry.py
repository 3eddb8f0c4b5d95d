"""Registry, plug-ins and the guard around every allocator."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from varact import allocation as al
from varact.allocation import registry
from varact.errors import PluginError, UnknownAllocatorError, ValidationError

from .helpers import problems
from .test_constrained import assert_admissible


class ClippedLeastSquares(al.Allocator):
    """The small custom allocator of docs/allocators.md: least squares, then clipped."""

    name = "clipped-lsq"

    def __init__(self, *, rcond: float = 1e-12) -> None:
        super().__init__()
        self.rcond = rcond

    def solve(self, problem):
        forces = np.linalg.lstsq(problem.G, problem.target, rcond=self.rcond)[0]
        forces = np.clip(forces, problem.lo, problem.hi)
        return al.fallback.respect_dead_zones(problem, forces)


@pytest.fixture
def registered():
    al.register("clipped-lsq", ClippedLeastSquares, replace=True)
    yield
    al.unregister("clipped-lsq")


def test_builtins_listed():
    assert {"pinv-zeta", "pinv-clip", "redistributed", "wls", "qp", "hqp"} <= set(al.available())


@settings(max_examples=20, deadline=None, derandomize=True)
@given(problem=problems(dead_zones=True, rate=True))
def test_custom_allocator_passes_the_builtin_checks(problem):
    al.register("clipped-lsq", ClippedLeastSquares, replace=True)
    try:
        allocator = al.get("clipped-lsq", rcond=1e-10)
        result = allocator.allocate(problem)
        assert result.allocator == "clipped-lsq"
        assert_admissible(problem, result)
    finally:
        al.unregister("clipped-lsq")


def test_plain_function_can_be_registered(registered):
    al.register("zeros", lambda: lambda problem: np.zeros(problem.n), replace=True)
    try:
        problem = al.AllocationProblem([al.Task("t", np.eye(2), [1, 2])], -np.ones(2), np.ones(2))
        result = al.get("zeros").allocate(problem)
        assert result.status == "optimal" and (result.forces == 0).all()
    finally:
        al.unregister("zeros")


@pytest.mark.parametrize(
    "behaviour,reason",
    [
        (lambda p: np.full(p.n, np.nan), "non-finite"),
        (lambda p: np.zeros(p.n + 1), "shape"),
        (lambda p: 1 / 0, "ZeroDivisionError"),
        (lambda p: "forces", "returned"),
    ],
)
def test_broken_plugin_is_caught_and_reported(behaviour, reason):
    al.register("broken", lambda: behaviour, replace=True)
    try:
        problem = al.AllocationProblem(
            [al.Task("t", np.eye(2), [0.5, -0.5])], -np.ones(2), np.ones(2), previous=[0.1, 0.2]
        )
        allocator = al.get("broken")
        result = allocator.allocate(problem)
        assert result.status == "fallback"
        assert np.isfinite(result.forces).all() and (np.abs(result.forces) <= 1).all()
        assert isinstance(result.info["error"], PluginError)
        assert any(reason in note for note in result.notes)
        assert allocator.stats["fallbacks"] == 1
    finally:
        al.unregister("broken")


def test_unknown_name_lists_known_ones():
    with pytest.raises(UnknownAllocatorError) as info:
        al.get("qpp")
    message = str(info.value)
    assert "qpp" in message and "hqp" in message and "pinv-zeta" in message
    assert isinstance(info.value, KeyError)


def test_unknown_option_and_bad_values():
    with pytest.raises(ValidationError, match="gama"):
        al.get("qp", gama=10)
    with pytest.raises(ValidationError, match="solver"):
        al.get("qp", solver="gurobi-not-installed")
    with pytest.raises(ValidationError, match="path"):
        al.get("qp", path="firm")
    with pytest.raises(ValidationError, match="gamma"):
        al.get("wls", gamma=0.5)
    with pytest.raises(ValidationError, match="effort"):
        al.get("hqp", effort=0.0)
    with pytest.raises(ValidationError, match="dead_zones"):
        al.get("qp", dead_zones="sometimes")


def test_entry_points_are_discovered(monkeypatch):
    class FakeEntryPoint:
        name = "from-entry-point"
        value = "pkg.mod:Factory"

        def load(self):
            return ClippedLeastSquares

    class BrokenEntryPoint:
        name = "broken-entry-point"
        value = "pkg.missing:Nothing"

        def load(self):
            raise ImportError("no module named pkg")

    monkeypatch.setattr(registry, "_entry_points_loaded", False)
    monkeypatch.setattr(
        registry.metadata,
        "entry_points",
        lambda group: (
            [FakeEntryPoint(), BrokenEntryPoint()] if group == registry.ENTRY_POINT_GROUP else []
        ),
    )
    try:
        assert "from-entry-point" in al.available()
        assert isinstance(al.get("from-entry-point"), ClippedLeastSquares)
        with pytest.raises(PluginError, match="no module named pkg"):
            al.get("broken-entry-point")
    finally:
        al.unregister("from-entry-point")
        registry._BROKEN.pop("broken-entry-point", None)


def test_solver_failure_falls_back_and_is_counted():
    allocator = al.get("qp")

    class Failing:
        name = "failing"
        min_regularisation = 0.0

        def solve(self, *args):
            return al.backends.BackendSolution(None, "failed")

    allocator.backend = Failing()
    problem = al.AllocationProblem([al.Task("t", np.eye(2), [3.0, -0.5])], -np.ones(2), np.ones(2))
    result = allocator.allocate(problem)
    assert result.status == "fallback" and result.fallback == "lsq_linear"
    np.testing.assert_allclose(result.forces, [1.0, -0.5], atol=1e-6)
    assert allocator.stats["fallbacks"] == 1
