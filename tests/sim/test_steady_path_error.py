"""Default ``qp`` (and ``wls``) leave no effort-induced steady path error (issue 10, item 2).

Before the effort was priced once and normalised against the priority-1 block, the weighted
allocators settled with a standing cross-track error: 3.5 cm for crab3 with d = (0, 0.15, 1)
on a 10 m circle, 4.1e-5 m from rest at the centre of a 5 m circle, 2e-5 m nominal.
"""

from __future__ import annotations

import pytest

from varact.guidance import Circle, PathFollower
from varact.plant import ConstantEfficiency, crab3
from varact.sim import simulate

STEADY = 1e-6  # m


def steady_y1(allocator, d, radius, initial, duration=60.0, orientation=True):
    vehicle = crab3()
    if d is not None:
        vehicle = vehicle.with_efficiency([ConstantEfficiency(value) for value in d])
    if orientation:
        law = "auto"
        path = Circle((0.0, 0.0), radius)
    else:
        law = PathFollower(Circle((0.0, 0.0), radius), vehicle.dynamics, speed=1.0,
                           orientation=None)
        path = None
    result = simulate(vehicle, path, law, allocator, initial_state=initial, duration=duration)
    frame = result.timeseries
    return float(frame[frame.t > duration - 10.0].y1.abs().max())


@pytest.mark.slow
def test_weak_and_lost_thrusters_no_standing_error():
    # d = (0, 0.15, 1): the weak thruster must carry part of the path task (base: 3.5 cm)
    assert steady_y1("qp", [0.0, 0.15, 1.0], 10.0, [0, -10, 0, 1, 0, 0]) <= STEADY


@pytest.mark.slow
@pytest.mark.parametrize("allocator", ["qp", "wls"])
def test_from_rest_at_the_centre_no_orientation(allocator):
    # started at rest at the centre of a 5 m circle, no orientation task (base: 4.1e-5 m)
    assert steady_y1(allocator, None, 5.0, [0, 0, 0, 0, 0, 0], orientation=False) <= STEADY


@pytest.mark.slow
@pytest.mark.parametrize("d", [None, [0.0, 1.0, 1.0]], ids=["nominal", "T1 lost"])
def test_nominal_and_one_thruster_lost(d):
    assert steady_y1("qp", d, 10.0, [0, -10, 0, 1, 0, 0]) <= STEADY


@pytest.mark.slow
def test_no_thrust_lost_at_the_dead_zone_edge_closed_loop():
    # f_max = 1.3 puts the allocators' scale where z / s * s is one ulp below z = 0.11
    vehicle = crab3(f_max=1.3, dead_zone=0.11)
    result = simulate(vehicle, Circle((0.0, 0.0), 10.0), "auto", "hqp",
                      initial_state=[0, -10, 0, 1, 0, 0], duration=60.0)
    frame = result.timeseries
    commands = frame[[f"command_{i}" for i in range(3)]].to_numpy()
    thrust = frame[[f"thrust_{i}" for i in range(3)]].to_numpy()
    zeroed = int(((commands != 0) & (thrust == 0)).sum())
    assert zeroed == 0  # base: 6001 thruster-steps zeroed
    assert float(frame[frame.t > 50].y1.abs().max()) < 2e-3  # base: 2.9 cm
    assert result.metrics["dead_zone_zeroed"] == 0
    assert result.metrics["dead_zone_violations"] == 0
