"""The unified law: C and the turning law in one problem, weighted by the lateral authority."""

import math

import numpy as np
import pytest

from tests.guidance.ramp_study import run
from varact.guidance import Circle, PathFollower
from varact.plant import crab3, twin_propeller


def test_full_lateral_authority_is_exactly_law_c():
    vehicle = crab3()
    state = np.array([10.5, 0.3, 1.0, 0.8, 0.1, 0.05])
    stacks = []
    for unified in (False, True):
        follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, unified=unified)
        stacks.append(follower.tasks(0.0, state, vehicle.geometry, vehicle.lower,
                                     vehicle.upper))
        assert follower.mode == "C"
    switched, unified = stacks
    assert switched.names == unified.names
    for a, b in zip(switched.tasks, unified.tasks, strict=True):
        assert np.array_equal(a.S, b.S) and np.array_equal(a.target, b.target)
        assert a.weight == b.weight and a.priority == b.priority


def test_partial_authority_blends_both_laws_with_complementary_weights():
    vehicle = crab3()
    A = vehicle.geometry.copy()
    A[1] *= 0.05  # little sideways thrust left
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, unified=True)
    stack = follower.tasks(0.0, np.array([10.5, 0.3, 1.0, 0.8, 0.1, 0.05]), A)
    lam = stack.info["lambda"]
    spread = follower.decision.measures["force_spread"]
    assert lam == pytest.approx(spread / PathFollower.SPREAD_FULL) and 0.0 < lam < 1.0
    assert follower.mode == "unified" and stack.info["turning_law"] == "vectoring"
    assert set(stack.names) == {"speed", "course", "turn-thrust", "turn-heading"}
    alone = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, unified=False)
    alone.tasks(0.0, np.array([10.5, 0.3, 1.0, 0.8, 0.1, 0.05]), vehicle.geometry)
    c_stack = alone.law_c.tasks(0.0, np.array([10.5, 0.3, 1.0, 0.8, 0.1, 0.05]), alone.s)
    assert stack["course"].weight == pytest.approx(c_stack["course"].weight * lam ** 2)
    assert "turn-heading" in stack.names and stack["turn-heading"].priority == 1
    assert math.isclose(stack["turn-heading"].weight * (1 - lam) ** -2,
                        follower._vectoring.tasks(0.0, np.array(
                            [10.5, 0.3, 1.0, 0.8, 0.1, 0.05]), follower.s)["heading"].weight)


def test_unified_is_the_default_and_auto_blends_only_without_a_preferential_direction():
    assert PathFollower(Circle((0, 0), 10.0), twin_propeller().dynamics).unified is True
    auto = {"unified": "auto"}
    assert PathFollower(Circle((0, 0), 10.0), crab3().dynamics, **auto).unified is True
    assert PathFollower(Circle((0, 0), 10.0), twin_propeller().dynamics, **auto).unified is False


@pytest.mark.slow
@pytest.mark.parametrize("case", ["twin_propeller", "crab3"])
def test_ramp_of_lateral_thrust_unified_no_worse_than_switched(case):
    """Issue 12: 10 s ramp of lateral thrust 1 -> 0 (tests/guidance/ramp_study.py)."""
    switched = run(case, unified=False)
    unified = run(case, unified=True)
    assert unified["finite"] and switched["finite"]
    assert unified["max_step_fraction"] <= 1.0 + 1e-9  # within the rate limits
    assert unified["transient"] <= 1.05 * switched["transient"]
    assert unified["final_y1"] < 1e-3
    assert "unified" in unified["modes"]
