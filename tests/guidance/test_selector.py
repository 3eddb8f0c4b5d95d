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
    assert "rank 2" in event.reason and f"T{lost + 1} lost" in event.reason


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
    assert "T1 lost, T3 lost" in event.reason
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


def test_measures_are_singular_value_ratios_and_scale_free():
    # two equal thrusters at angle phi: sigma_2 / sigma_1 of [e1, e2] is tan(phi / 2)
    for phi in (0.2, 0.7, 1.2, math.pi / 2):
        A = np.array([[1.0, math.cos(phi)], [0.0, math.sin(phi)], [0.3, -0.3]])
        assert actuation_measures(A)["force_spread"] == pytest.approx(math.tan(phi / 2))
    A = crab_geometry() * np.array([0.5, 0.8, 1.0])
    measures = actuation_measures(A)
    sigma = np.sqrt(np.sort(np.linalg.eigvalsh(A @ A.T))[::-1])  # independent of the SVD
    assert measures["rank3_spread"] == pytest.approx(sigma[2] / sigma[0])
    # an equal pair at arms +-L either side of the forward axis: turn spread 1
    pair = np.array([[1.0, 1.0], [0.0, 0.0], [0.4, -0.4]])
    assert actuation_measures(pair, 0.4)["turn_spread"] == pytest.approx(1.0)
    for scale in (0.3, 0.01, 7.0):  # uniform weakening changes none of them
        scaled = actuation_measures(scale * A)
        for key, value in measures.items():
            assert scaled[key] == pytest.approx(value, rel=1e-12, abs=1e-15)


def test_uniform_weakening_keeps_the_law():
    """Issue 10 item 1: crab3 at d = 0.3 is rank 3 with 0.6 N per thruster: law C."""
    vehicle = crab3()
    decision = LawSelector().select(0.0, vehicle.geometry * 0.3, vehicle.lower, vehicle.upper)
    assert decision.mode == "C+orientation"
    twin = twin_propeller()
    decision = LawSelector().select(0.0, twin.geometry * 0.2, twin.lower, twin.upper)
    assert decision.law == "C'"


def test_twin_propeller_ramped_to_zero_gives_up_only_at_zero():
    twin = twin_propeller()
    selector = LawSelector()
    for k, d in enumerate(np.linspace(1.0, 0.0, 201)):
        decision = selector.select(0.01 * k, twin.geometry * d, twin.lower, twin.upper)
        if d > 0.0:
            assert decision.law == "C'", f"gave up at d = {d:.3f}"
    assert decision.law == "none"
    assert [e.new for e in selector.events] == ["C'", "none"]


def test_capability_keeps_law_c_while_weak_thrusters_can_deliver():
    from varact.guidance.selector import lateral_capability

    vehicle = crab3()
    A = vehicle.geometry * np.array([0.02, 0.02, 1.0])
    # the shape alone: T1 and T2 are weak next to T3, the forces nearly colinear
    assert actuation_measures(A)["force_spread"] < 0.05
    capability = lateral_capability(A, vehicle.lower, vehicle.upper)
    # brute force over the vertices of the bounds box: the weakest direction's best push
    vertices = np.array(np.meshgrid(*[(lo, hi) for lo, hi in zip(vehicle.lower, vehicle.upper,
                                                                   strict=True)])).reshape(3, -1)
    pushes = A[:2] @ vertices
    angles = np.linspace(0.0, 2 * math.pi, 72, endpoint=False)
    best = [max(math.cos(a) * pushes[0] + math.sin(a) * pushes[1]) for a in angles]
    assert capability == pytest.approx(min(best))
    enough = LawSelector().select(0.0, A, vehicle.lower, vehicle.upper, demand=capability / 2)
    assert enough.law == "C" and "can still push" in enough.reason
    short = LawSelector().select(0.0, A, vehicle.lower, vehicle.upper, demand=capability * 3)
    # nothing else can steer (T3 alone ties force and moment): C as far as it goes, not none
    assert short.law == "C" and "as far as the weak thrusters allow" in short.reason
    assert "T1 at 2 % of the strongest, T2 at 2 % of the strongest" in short.reason
    # a pair that pushes along x and turns, plus a weak sideways thruster
    pair = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 0.02], [0.4, -0.4, 0.0]])
    lower, upper = -np.ones(3), np.ones(3)
    assert LawSelector().select(0.0, pair, lower, upper, demand=0.01).law == "C"
    assert LawSelector().select(0.0, pair, lower, upper, demand=0.1).law == "C'"
    # hysteresis: once in C, kept down to half the demand, left below it
    selector = LawSelector()
    selector.select(0.0, pair, lower, upper, demand=0.01)
    assert selector.select(1.0, pair, lower, upper, demand=0.03).law == "C"
    assert selector.select(2.0, pair, lower, upper, demand=0.05).law == "C'"


def test_reasons_name_the_thrusters():
    twin = twin_propeller()
    selector = LawSelector(thruster_names=["starboard", "port"])
    selector.select(0.0, twin.geometry, twin.lower, twin.upper)
    decision = selector.select(1.0, twin.geometry * [0.0, 1.0], twin.lower, twin.upper)
    assert decision.law == "none"
    assert decision.reason.startswith("starboard lost: the remaining thrusters push along one "
                                      "line")


def test_selector_validation():
    with pytest.raises(ValueError):
        LawSelector(on_threshold=0.01, off_threshold=0.02)
    with pytest.raises(ValueError):
        LawSelector().select(0.0, np.full((3, 3), np.nan))
    with pytest.raises(ValueError):
        LawSelector().select(0.0, np.ones((2, 3)))
