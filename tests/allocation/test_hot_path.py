"""The hot path of ``qp`` (weighted) and ``hqp`` gives what the general path gives.

``Allocator.allocate(allocator, problem)`` is the general path (the guard around
``ConstrainedAllocator.solve``: ``build_qp``, the backend adapter, the solution check,
``forces_from_scaled``); ``allocator.allocate(problem)`` takes the hot path when it applies
(varact.allocation.hot_path). On many random problems (degraded and lost thrusters, saturation,
rate limits, preferred forces, non-uniform effort weights, one to three levels) both give the
same forces (to 1e-12 relative), status, notes and solve counts, on fresh allocators and along
warm-started sequences; the hot path is taken where it should be, and a point outside its bounds
is still rejected (never clipped into place).
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from varact import allocation as al
from varact.allocation import hot_path
from varact.allocation.base import Allocator
from varact.allocation.qp import PrioritisedQP
from varact.allocation.result import AllocationResult, Status

RTOL = 1e-12


def random_problem(rng: np.random.Generator, n: int | None = None, structure=None,
                   hqp_sized: bool = False) -> al.AllocationProblem:
    """A random problem; ``structure`` fixes the task layout (for warm sequences)."""
    if structure is None:
        n = int(rng.integers(2, 8)) if n is None else n
        top = int(rng.integers(1, min(3, n) + 1))
        rest = 0 if hqp_sized and top >= n else int(rng.integers(0, 3))
        if hqp_sized:
            rest = min(rest, n - top)
        constraint = bool(rng.random() < 0.25) and (not hqp_sized or top + rest < n)
        weights = rng.choice([1.0, 2.0, 0.5], size=top)
        structure = (n, top, rest, constraint, tuple(weights))
    n, top, rest, constraint, weights = structure
    d = rng.choice([1.0, 1.0, 0.6, 0.2, 0.05], size=n)
    case = rng.random()
    if case < 0.3:
        d[rng.integers(n)] = 0.0  # a lost thruster
    G = rng.normal(size=(top + rest + constraint, n)) * d
    f_ref = rng.uniform(-1.0, 1.0, n)
    push = rng.choice([0.5, 1.0, 3.0, 10.0])  # above 1: often saturating
    target = G @ f_ref * push + rng.normal(scale=0.05, size=G.shape[0])
    tasks = [al.Task("path", G[:top], target[:top], 1, np.array(weights))]
    if rest:
        tasks.append(al.Task("optional", G[top:top + rest], target[top:top + rest], 2, 1.0))
    if constraint:
        tasks.append(al.Task("premise", G[-1:], target[-1:], 0, 1.0))
    upper = rng.uniform(0.5, 3.0, n)
    lower = -rng.uniform(0.3, 3.0, n)
    if rng.random() < 0.2:
        upper[rng.integers(n)] = np.inf
    kwargs: dict = {"efficiency": d}
    if rng.random() < 0.5:
        kwargs["previous"] = rng.uniform(1.2 * lower, 1.2 * np.minimum(upper, 4.0))
        kwargs["rate_limits"] = rng.uniform(5.0, 60.0, n)
        kwargs["dt"] = 0.02
    if rng.random() < 0.3:
        kwargs["effort_weight"] = rng.uniform(0.5, 3.0, n)
    if rng.random() < 0.2:
        kwargs["preferred"] = rng.uniform(-0.3, 0.3, n)
    return al.AllocationProblem(tasks, lower, upper, **kwargs)


def assert_same(hot, general):
    scale = max(1.0, float(np.abs(general.forces).max()))
    np.testing.assert_allclose(hot.forces, general.forces, rtol=RTOL, atol=RTOL * scale)
    assert hot.status == general.status
    assert hot.notes == general.notes
    assert hot.infeasible_tasks == general.infeasible_tasks
    assert hot.info == general.info
    assert hot.allocator == general.allocator and hot.solver == general.solver


@pytest.mark.parametrize("solver", ["daqp", "quadprog"])
def test_qp_hot_path_equals_the_general_path_on_random_problems(solver):
    rng = np.random.default_rng(11)
    taken = solved = 0
    for _ in range(300):
        problem = random_problem(rng)
        direct = hot_path.allocate_weighted(al.get("qp", solver=solver), problem)
        general = Allocator.allocate(al.get("qp", solver=solver), problem)
        assert_same(al.get("qp", solver=solver).allocate(problem), general)
        if isinstance(direct, AllocationResult):
            assert_same(direct, general)
            taken += 1
        solved += general.status != Status.FALLBACK
    # a box QP always takes it, unless the solver fails (then the general path falls back)
    assert taken == solved > 290


@pytest.mark.parametrize("solver", ["daqp", "quadprog"])
def test_hqp_hot_path_equals_the_general_path_on_random_problems(solver):
    rng = np.random.default_rng(12)
    taken = refused = 0
    for _ in range(300):
        problem = random_problem(rng, hqp_sized=True)
        direct = hot_path.allocate_banded(al.get("hqp", solver=solver), problem)
        general = Allocator.allocate(al.get("hqp", solver=solver), problem)
        assert_same(al.get("hqp", solver=solver).allocate(problem), general)
        if isinstance(direct, AllocationResult):
            assert_same(direct, general)
            taken += 1
        elif direct is not None:  # the optimistic QP was solved and not taken
            refused += 1
            assert direct[1] is None or general.status != Status.OPTIMAL or \
                general.info["solves"] > 1
    # many problems are attainable (one QP decides); the saturated ones go level by level
    assert taken > 50 and refused > 10


@pytest.mark.parametrize("name", ["qp", "hqp"])
@pytest.mark.parametrize("warm", [True, False])
def test_warm_started_sequences_agree(name, warm):
    """Fixed structures, changing data: the persistent solver sees the same QPs either way."""
    rng = np.random.default_rng(13)
    options = {"solver_options": {"warm_start": warm}}
    for n, top, rest in ((3, 2, 1), (4, 2, 1), (6, 3, 2), (3, 1, 0)):
        structure = (n, top, rest, False, (1.0,) * top)
        hot, general = al.get(name, **options), al.get(name, **options)
        for _ in range(150):
            problem = random_problem(rng, structure=structure)
            assert_same(hot.allocate(problem), Allocator.allocate(general, problem))


def test_a_point_outside_the_bounds_is_rejected_not_clipped(monkeypatch):
    rng = np.random.default_rng(14)
    problem = random_problem(rng, n=4)
    allocator = al.get("qp")
    allocator.allocate(problem)  # the daqp model exists
    backend = allocator.backend
    real = type(backend).solve_stacked

    def outside(self, H, h, C, bu, bl):
        x, status, iterations = real(self, H, h, C, bu, bl)
        x = x.copy()
        x[0] = bu[0] + 1e-3  # beyond the upper bound by far more than the tolerance
        return x, status, iterations

    monkeypatch.setattr(type(backend), "solve_stacked", outside)
    answer = hot_path.allocate_weighted(allocator, problem)
    assert not isinstance(answer, AllocationResult)  # handed to the general path to judge
    result = allocator.allocate(problem)
    reference = Allocator.allocate(al.get("qp", solver="quadprog"), problem)
    scale = max(1.0, float(np.abs(reference.forces).max()))
    np.testing.assert_allclose(result.forces, reference.forces, rtol=1e-6, atol=1e-6 * scale)
    assert allocator.rejected["daqp"] >= 1
    assert any("rejected" in note for note in result.notes)


def test_a_subclass_that_changes_the_convex_solve_is_not_bypassed():
    class Halved(PrioritisedQP):
        name = "halved"

        def convex(self, problem, lo_x, hi_x):
            solution = super().convex(problem, lo_x, hi_x)
            solution.x = solution.x * 0.5
            return solution

    problem = random_problem(np.random.default_rng(15), n=4)
    plain = Allocator.allocate(al.get("qp"), problem).forces
    np.testing.assert_allclose(Halved().allocate(problem).forces,
                               np.clip(0.5 * plain, problem.lo, problem.hi), rtol=1e-12,
                               atol=1e-12)


@pytest.mark.parametrize("name", ["qp", "hqp"])
def test_a_pickled_allocator_keeps_the_hot_path_and_its_answers(name):
    rng = np.random.default_rng(16)
    allocator = al.get(name)
    structure = (4, 2, 1, False, (1.0, 1.0))
    for _ in range(5):
        allocator.allocate(random_problem(rng, structure=structure))
    restored = pickle.loads(pickle.dumps(allocator))  # no solver objects: a cold start
    assert restored._plans == {} and restored._hot
    general = al.get(name)  # cold too, and then warm-started along the same problems
    for _ in range(20):
        problem = random_problem(rng, structure=structure)
        assert_same(restored.allocate(problem), Allocator.allocate(general, problem))
