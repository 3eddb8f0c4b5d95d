"""The quadratic effort prices commanded force once, relative to the priority-1 block (issue 10).

A reachable priority-1 task is delivered in full (1e-6 relative) by the weighted allocators for
every efficiency down to where the limits make it unreachable; attainability is decided here
independently, by a linear program over the bounds (scipy), never by the allocator under test.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from varact import allocation as al
from varact.plant import supply_vessel

from .helpers import CRAB3

RELATIVE = 1e-6
#: supply vessel: rows X [N], Y [N], N / (L/2) [N] (notebook 08)
SWAY_ROWS = np.array([[1.0], [1.0], [1.0 / 38.1]])
SWAY = np.array([0.0, 150e3, 0.0])


def attainable(G, target, lower, upper) -> bool:
    """Whether ``G f = target`` has a solution within ``lower <= f <= upper`` (an LP)."""
    result = linprog(np.zeros(G.shape[1]), A_eq=G, b_eq=target,
                     bounds=list(zip(lower, upper, strict=True)), method="highs")
    return result.status == 0


def sway_problem(d_tunnel: float) -> al.AllocationProblem:
    vessel = supply_vessel()
    d = np.array([d_tunnel] * 4 + [1.0, 1.0])
    weight, _ = al.efficiency_effort(d)  # the closed loop's default effort="efficiency"
    G = SWAY_ROWS * vessel.geometry * d
    return al.AllocationProblem([al.Task("force", G, SWAY)], vessel.lower, vessel.upper,
                                effort_weight=weight, efficiency=d)


@pytest.mark.parametrize("d_tunnel", [0.25, 0.2])
@pytest.mark.parametrize("name", ["qp", "wls"])
def test_supply_vessel_delivers_the_reachable_150_kN_of_sway(name, d_tunnel):
    problem = sway_problem(d_tunnel)
    assert attainable(problem.G, SWAY, problem.lower, problem.upper)  # independent check
    result = al.get(name).allocate(problem)
    assert np.abs(result.forces).max() <= 800e3
    assert np.all(result.forces >= problem.lower) and np.all(result.forces <= problem.upper)
    np.testing.assert_allclose(result.achieved["force"], SWAY, rtol=0, atol=RELATIVE * 150e3)


def test_supply_vessel_sway_unreachable_below_the_limit():
    # 4 tunnels x 200 kN x d = 150 kN at d = 0.1875: below it the LP says no, and qp saturates
    assert not attainable(sway_problem(0.18).G, SWAY, sway_problem(0.18).lower,
                          sway_problem(0.18).upper)
    result = al.get("qp").allocate(sway_problem(0.18))
    np.testing.assert_allclose(result.forces[:4], 200e3, rtol=1e-6)


def crab_problem(d, target, orientation=None):
    A = CRAB3 * np.asarray(d, dtype=float)
    tasks = [al.Task("path", A[:2], target, 1)]
    if orientation is not None:
        tasks.append(al.Task("orient", A[2:], [orientation], 2))
    weight, _ = al.efficiency_effort(d)
    return al.AllocationProblem(tasks, -2.0 * np.ones(3), 2.0 * np.ones(3), efficiency=d,
                                effort_weight=weight)


@pytest.mark.parametrize("name", ["qp", "wls"])
@pytest.mark.parametrize(("pattern", "orientation"), [
    ("uniform", None), ("uniform", 0.0), ("T2 weakens", None), ("T2 weakens", 0.0),
    ("T1 lost, T2 weakens", None)])
def test_reachable_path_delivered_in_full_for_every_d(name, pattern, orientation):
    target = np.array([0.6, -0.9])
    checked = 0
    for level in np.linspace(1.0, 0.02, 50):
        d = {"uniform": [level] * 3, "T2 weakens": [1.0, level, 1.0],
             "T1 lost, T2 weakens": [0.0, level, 1.0]}[pattern]
        problem = crab_problem(d, target, orientation)
        if not attainable(problem.G[:2], target, problem.lower, problem.upper):
            continue
        if orientation is not None and not attainable(problem.G, [*target, orientation],
                                                      problem.lower, problem.upper):
            continue  # weighted mode trades levels (1/gamma) when they cannot both be met
        checked += 1
        result = al.get(name).allocate(problem)
        error = np.abs(result.residual["path"]).max()
        assert error <= RELATIVE * np.abs(target).max(), (d, error)
    assert checked >= 10  # the sweep reaches down towards unreachability


def test_dropping_a_level_does_not_soften_the_path():
    # the same path task with and without the orientation level: same effort scale, same error
    d = [0.3, 0.15, 1.0]  # rank 3: both levels attainable together
    alone = crab_problem(d, [0.05, 0.02])
    with_level = crab_problem(d, [0.05, 0.02], orientation=0.0)
    qp = al.get("qp")
    factors_alone = qp.factors(alone)
    qp_2 = al.get("qp")
    factors_two = qp_2.factors(with_level)
    # in the units of the task (the QP rows are divided by 2**task_exponent, see problem.py)
    ratio_alone = (al.formulation.effort_curvature(alone, factors_alone) / factors_alone[0]
                   * 4.0**alone.task_exponent)
    ratio_two = (al.formulation.effort_curvature(with_level, factors_two) / factors_two[0]
                 * 4.0**with_level.task_exponent)
    assert ratio_alone == pytest.approx(ratio_two, rel=1e-12)
    for problem in (alone, with_level):
        error = np.abs(al.get("qp").allocate(problem).residual["path"]).max()
        assert error <= RELATIVE * 0.05


def test_efficiency_effort_counts_efficiency_once():
    weight, linear = al.efficiency_effort([1.0, 0.5, 0.0], linear=0.1)
    np.testing.assert_array_equal(weight, 1.0)  # the rows already carry d
    np.testing.assert_allclose(linear[:2], [0.0, 0.1])


def test_a_builder_refuses_an_effort_cap_below_one_when_built():
    """The cap is checked once, when the builder is made (its problems use it unchecked)."""
    from varact.allocation import ProblemBuilder
    from varact.errors import ValidationError

    with pytest.raises(ValidationError, match="effort_cap"):
        ProblemBuilder(-np.ones(3), np.ones(3), M=np.eye(3), effort_cap=0.5)


@pytest.mark.parametrize("linear", [0.0, 0.2])
def test_the_builder_effort_arrays_are_those_of_efficiency_effort(linear):
    """Whatever d (0, weak, 1), the builder's effort arrays equal efficiency_effort's, bit for bit
    (without an L1 scale it hands the same two arrays for every d)."""
    from varact.allocation import ProblemBuilder

    builder = ProblemBuilder(-np.ones(3), np.ones(3), M=np.eye(3), effort="efficiency",
                             effort_linear=linear)
    rng = np.random.default_rng(3)
    for d in (np.ones(3), np.array([0.0, 0.5, 1.0]), rng.uniform(0, 1, 3), np.full(3, 1e-300)):
        weight, wasted = builder._effort(d)
        want_weight, want_wasted = al.efficiency_effort(d, linear=linear)
        assert weight.tobytes() == want_weight.tobytes()
        assert wasted.tobytes() == want_wasted.tobytes()
        assert not weight.flags.writeable and not wasted.flags.writeable
