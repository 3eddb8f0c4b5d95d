"""The written-out hot path of ``qp`` gives the general path's forces to the last bit.

``allocate_weighted`` repeats what the general path does (build_qp, the backend adapter, the
solution check, ``forces_from_scaled``, the guard's clip) with fewer Python steps: the effort
scale, the bound test and the result are written out, a point strictly inside its bounds skips
the guard's clip (its forces ``x * scale_x`` are within ``[lo, hi]`` already), and the result is
filled without the constructor call. Each of these is checked here against the general path or
the constructor, bit for bit (integer views, so that -0.0 and 0.0 differ too), on problems
that take both the inside and the at-a-bound branch, and with allocators whose plans change
with the problem's structure.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from varact import allocation as al
from varact.allocation import ProblemBuilder, hot_path
from varact.allocation.base import Allocator
from varact.allocation.result import AllocationResult
from varact.control.workspace import ProblemWorkspace
from varact.guidance.tasks import Task

from .test_hot_path import random_problem


def bits(array: np.ndarray) -> np.ndarray:
    """The bit patterns of a float64 array."""
    return np.ascontiguousarray(array, dtype=np.float64).view(np.int64)


def counted_branches(monkeypatch) -> dict[str, int]:
    """Count the hot path's calls to the at-a-bound branch (``_checked_forces``)."""
    counts = {"at_bound": 0}
    real = hot_path._checked_forces

    def counting(*args):
        counts["at_bound"] += 1
        return real(*args)

    monkeypatch.setattr(hot_path, "_checked_forces", counting)
    return counts


def test_hot_forces_are_the_general_forces_bit_for_bit(monkeypatch):
    counts = counted_branches(monkeypatch)
    rng = np.random.default_rng(21)
    taken = 0
    for _ in range(400):
        problem = random_problem(rng)
        hot = al.get("qp").allocate(problem)
        general = Allocator.allocate(al.get("qp"), problem)
        np.testing.assert_array_equal(bits(hot.forces), bits(general.forces))
        assert hot.status == general.status and hot.notes == general.notes
        taken += hot.info == {"solves": 1}
    # both branches ran: strictly inside (no clip) and at a bound (saturated problems)
    assert counts["at_bound"] > 20 and taken - counts["at_bound"] > 100


def test_hqp_hot_forces_are_the_general_forces_bit_for_bit(monkeypatch):
    """hqp's optimistic QP: a point strictly inside its bounds skips the guard's clip."""
    clips = {"count": 0}
    real = hot_path._maximum

    def counting(*args, **kwargs):
        clips["count"] += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(hot_path, "_maximum", counting)
    rng = np.random.default_rng(27)
    taken = 0
    for _ in range(400):
        problem = random_problem(rng, hqp_sized=True)
        hot = al.get("hqp").allocate(problem)
        general = Allocator.allocate(al.get("hqp"), problem)
        np.testing.assert_array_equal(bits(hot.forces), bits(general.forces))
        assert hot.status == general.status and hot.notes == general.notes
        assert hot.info == general.info
        if isinstance(hot_path.allocate_banded(al.get("hqp"), problem), AllocationResult):
            taken += 1
    # the hot path took many, and clipped only some of them (a point at a bound)
    assert taken > 50 and 0 < clips["count"] < taken


@pytest.mark.parametrize("name", ["qp", "hqp"])
def test_forces_at_their_bounds_get_the_guards_clip(name):
    """Every force at the top of its rate window: ``fl(hi_x * s)`` is often not ``hi``."""
    rng = np.random.default_rng(28)
    mattered = 0
    for _ in range(150):
        n = int(rng.integers(2, 6))
        upper, lower = rng.uniform(1.0, 3.0, n), -rng.uniform(1.0, 3.0, n)
        previous = rng.uniform(0.5 * lower, 0.5 * upper)
        rates = rng.uniform(5.0, 60.0, n)
        window_hi = np.minimum(upper, previous + rates * 0.02)
        G = np.ones((1, n))  # one task: the sum of the forces, all at their window's top
        problem = al.AllocationProblem([al.Task("sum", G, [window_hi.sum()], 1, 1.0)], lower,
                                       upper, previous=previous, rate_limits=rates, dt=0.02)
        hot = al.get(name).allocate(problem)
        general = Allocator.allocate(al.get(name), problem)
        np.testing.assert_array_equal(bits(hot.forces), bits(general.forces))
        assert (hot.forces <= problem.hi).all() and (hot.forces >= problem.lo).all()
        mattered += bool((problem.hi_x * problem.scale_x != problem.hi).any())
    assert mattered > 30  # the clip changes the bits of many of these


@pytest.mark.parametrize("warm", [True, False])
def test_plans_follow_the_structure_along_a_mixed_sequence(warm):
    """One allocator, structures alternating: each problem gets its own structure's plan."""
    rng = np.random.default_rng(22)
    options = {"solver_options": {"warm_start": warm}}
    structures = [(3, 2, 1, False, (1.0, 1.0)), (4, 2, 1, False, (1.0, 2.0)),
                  (3, 1, 0, False, (1.0,)), (5, 3, 1, True, (0.5, 1.0, 2.0))]
    hot, general = al.get("qp", **options), al.get("qp", **options)
    for k in range(240):
        structure = structures[int(rng.integers(len(structures)))] if k % 3 else \
            structures[k % len(structures)]
        problem = random_problem(rng, structure=structure)
        np.testing.assert_array_equal(bits(hot.allocate(problem).forces),
                                      bits(Allocator.allocate(general, problem).forces))
    assert len(hot._plans) >= len(structures)  # (a lost force is a structure of its own)


def test_the_hot_result_is_the_constructors_result(monkeypatch):
    rng = np.random.default_rng(23)
    assert hot_path._SET_FIELDS  # the fields are the ones the hot path sets
    assert tuple(vars(al.get("qp").allocate(random_problem(rng))).keys()) == tuple(
        f.name for f in dataclasses.fields(AllocationResult))
    for _ in range(40):
        problem = random_problem(rng)
        fast = al.get("qp").allocate(problem)
        monkeypatch.setattr(hot_path, "_SET_FIELDS", False)
        built = al.get("qp").allocate(problem)  # through AllocationResult(...)
        monkeypatch.setattr(hot_path, "_SET_FIELDS", True)
        general = Allocator.allocate(al.get("qp"), problem)
        assert type(fast) is AllocationResult is type(built)
        for field in dataclasses.fields(AllocationResult):
            a, b = getattr(fast, field.name), getattr(built, field.name)
            if field.name == "forces":
                np.testing.assert_array_equal(bits(a), bits(b))
            elif field.name in ("build_time", "solve_time"):
                assert isinstance(a, float) and a >= 0.0
            else:
                assert a == b or a is b, field.name
        # the computed fields work as on the general path's result
        for name in ("achieved", "residual"):
            for task, value in getattr(fast, name).items():
                np.testing.assert_array_equal(value, getattr(general, name)[task])
        for name in ("saturated", "rate_limited", "off", "in_dead_zone", "effective"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(general, name))
        assert fast.ok and fast.summary().startswith("qp [daqp] optimal")


def _refilled_problems(rng, count: int):
    """Problems refreshed in place by a workspace (rate limits on), as the controller has them."""
    geometry = np.array([[0.0, 0.866, -0.866], [-1.0, 0.5, 0.5], [-1.0, -1.0, -1.0]])
    d = np.array([1.0, 0.7, 0.4])
    builder = ProblemBuilder(-np.full(3, 2.0), np.full(3, 2.0), M=np.diag([1.2, 1.5, 0.8]),
                             rate_limits=np.full(3, 20.0), dt=0.01)

    def stack():
        return (Task("speed", rng.normal(size=(1, 3)), rng.normal(size=1), 1, 1.0),
                Task("orientation", [[0.0, 0.0, 1.0]], rng.normal(size=1), 2, 1.0))

    workspace = ProblemWorkspace(builder, stack(), rng.normal(size=3), geometry * d,
                                 rng.uniform(-2, 2, 3), d)
    for _ in range(count):
        yield workspace.refill(stack(), rng.normal(size=3), rng.uniform(-2.2, 2.2, 3))


def test_the_scaled_bounds_are_the_problems_quotients():
    """``lo_x == lo / scale_x`` to the bit, built or refilled: the no-clip branch rests on it."""
    rng = np.random.default_rng(24)
    problems = [random_problem(rng) for _ in range(200)]
    problems += list(_refilled_problems(rng, 100))
    checked = 0
    for problem in problems:
        if problem.free.size != problem.n:
            continue  # the hot path's written-out finish is for every force free
        s = problem.scale_x
        np.testing.assert_array_equal(bits(problem.lo_x), bits(problem.lo / s))
        np.testing.assert_array_equal(bits(problem.hi_x), bits(problem.hi / s))
        checked += 1
    assert checked > 200


def test_refilled_problems_take_the_general_paths_bits():
    rng = np.random.default_rng(25)
    hot, general = al.get("qp"), al.get("qp")
    for problem in _refilled_problems(rng, 150):
        np.testing.assert_array_equal(bits(hot.allocate(problem).forces),
                                      bits(Allocator.allocate(general, problem).forces))


def test_a_value_strictly_inside_its_scaled_bounds_needs_no_clip():
    """The lemma of the no-clip branch, brute force.

    With ``b_x = fl(b / s)`` (``s > 0``) every float ``x`` with ``x < b_x`` has
    ``fl(x * s) <= b``, and every ``x > b_x`` has ``fl(x * s) >= b``: checked for the floats
    next to ``b_x`` (the tightest cases) over bounds and scales of many magnitudes, including
    powers of two (where the float spacing changes) and subnormal quotients.
    """
    rng = np.random.default_rng(26)
    bounds = np.concatenate([rng.uniform(-5, 5, 4000),
                             rng.choice([-1.0, 1.0], 4000) * 2.0 ** rng.integers(-30, 30, 4000),
                             rng.normal(size=2000) * 1e-300, rng.normal(size=2000) * 1e300])
    scales = np.concatenate([rng.uniform(0.1, 10, 4000), 2.0 ** rng.integers(-20, 20, 4000),
                             rng.uniform(1e-10, 1e10, 4000)])
    for b, s in zip(bounds, scales, strict=True):
        b_x = b / s
        below, above = b_x, b_x
        for _ in range(3):  # the three floats on each side of b_x
            below, above = np.nextafter(below, -np.inf), np.nextafter(above, np.inf)
            if np.isfinite(below) and np.isfinite(below * s):
                assert below * s <= b, (b, s)
            if np.isfinite(above) and np.isfinite(above * s):
                assert above * s >= b, (b, s)
