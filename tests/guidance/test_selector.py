"""Law selection from the actuation matrix (conditions 13 and 24) with hysteresis."""

import math

import numpy as np
import pytest

from varact.guidance import LawSelector, actuation_measures, forward_axis
from varact.plant import Thruster, actuation_matrix, crab3, seed_auv, twin_propeller


def crab_geometry():
    return crab3().geometry


def test_crab3_all_thrusters_gives_law_c_with_orientation():
    selector = LawSelector()
    decision = selector.select(0.0, crab_geometry())
    assert decision.law == "C" and decision.orientation and decision.can_follow
    assert decision.mode == "C+orientation"
    assert selector.events[0].previous is None and selector.events[0].new == "C+orientation"


@pytest.mark.parametrize("lost", [0, 1, 2])
def test_crab3_one_thruster_lost_gives_law_c_without_orientation(lost):
    selector = LawSelector()
    selector.select(0.0, crab_geometry())
    efficiency = np.ones(3)
    efficiency[lost] = 0.0
    decision = selector.select(1.5, crab_geometry() * efficiency)
    assert decision.law == "C" and not decision.orientation
    event = selector.events[-1]
    assert (event.time, event.previous, event.new) == (1.5, "C+orientation", "C")
    assert "rank 2" in event.reason


def test_two_opposite_thrusters_give_c_prime_with_the_right_axis():
    thrusters = [Thruster.from_polar(1.0, bearing, -math.pi / 2, f_min=-2.0, f_max=2.0)
                 for bearing in (math.pi / 2, -math.pi / 2)]
    A = actuation_matrix(thrusters)  # both push along body x, on lines y = +-1
    decision = LawSelector().select(0.0, A)
    assert decision.law == "C'"
    assert abs(math.sin(decision.forward_axis)) < 1e-12
    # the same pair rotated by 90 degrees (bearings 0 and pi): forward axis along y
    rotated = [Thruster.from_polar(1.0, bearing, -math.pi / 2, f_min=-2.0, f_max=2.0)
               for bearing in (0.0, math.pi)]
    decision = LawSelector().select(0.0, actuation_matrix(rotated))
    assert decision.law == "C'" and abs(math.cos(decision.forward_axis)) < 1e-12


def test_twin_propeller_forward_axis_is_ahead():
    vehicle = twin_propeller()
    decision = LawSelector().select(0.0, vehicle.geometry, vehicle.lower, vehicle.upper)
    assert decision.law == "C'" and decision.forward_axis == pytest.approx(0.0, abs=1e-12)
    # pushing along -x with asymmetric limits: the axis follows the stronger direction
    A = -vehicle.geometry
    assert forward_axis(A, vehicle.lower, vehicle.upper) == pytest.approx(math.pi, abs=1e-12)
    assert abs(forward_axis(A, -vehicle.upper, -vehicle.lower)) < 1e-12


def test_single_thruster_cannot_follow():
    selector = LawSelector()
    selector.select(0.0, crab_geometry())
    decision = selector.select(3.0, crab_geometry() * np.array([0.0, 1.0, 0.0]))
    assert decision.law == "none" and not decision.can_follow
    event = selector.events[-1]
    assert event.new == "none" and event.time == 3.0 and "cannot be followed" in event.reason
    # colinear on one line (a thruster and its mirror pushing along the same line): rank 1
    same_line = np.array([[1.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    assert LawSelector().select(0.0, same_line).law == "none"
    assert LawSelector().select(0.0, np.zeros((3, 3))).law == "none"


def test_seed_auv_loses_thruster_1_and_keeps_law_c():
    vehicle = seed_auv()
    selector = LawSelector()
    assert selector.select(0.0, vehicle.geometry).mode == "C+orientation"
    assert selector.select(1.0, vehicle.geometry * [0, 1, 1]).mode == "C"


def switches(selector, matrices):
    for k, A in enumerate(matrices):
        selector.select(0.01 * k, A)
    return len(selector.events) - 1


def test_slowly_decreasing_efficiency_does_not_chatter():
    rng = np.random.default_rng(1)
    ramp = np.linspace(1.0, 0.0, 4000)
    noisy = np.clip(ramp + 0.003 * rng.standard_normal(ramp.size), 0.0, 1.0)
    matrices = [crab_geometry() * np.array([d, 1.0, 1.0]) for d in noisy]
    selector = LawSelector(on_threshold=0.1, off_threshold=0.05)
    assert switches(selector, matrices) == 1
    assert [e.new for e in selector.events] == ["C+orientation", "C"]
    # the same ramp with (almost) no hysteresis does chatter: the test can fail
    assert switches(LawSelector(on_threshold=0.1, off_threshold=0.0999), matrices) > 3


def test_measures_are_those_of_conditions_13_and_24():
    A = crab_geometry() * np.array([0.5, 0.8, 1.0])
    measures = actuation_measures(A)
    # max_{i<j} d_i d_j |sin(a_j - a_i)|, all pairs 120 deg apart
    assert measures["non_colinear"] == pytest.approx(0.8 * 1.0 * math.sin(2 * math.pi / 3))
    assert measures["rank3"] == pytest.approx(abs(np.linalg.det(A)))


def test_selector_validation():
    with pytest.raises(ValueError):
        LawSelector(on_threshold=0.01, off_threshold=0.02)
    with pytest.raises(ValueError):
        LawSelector().select(0.0, np.full((3, 3), np.nan))
    with pytest.raises(ValueError):
        LawSelector().select(0.0, np.ones((2, 3)))
