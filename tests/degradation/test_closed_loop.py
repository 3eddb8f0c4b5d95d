"""Degradation suite, closed loop (slow): d ramps and steps while following a path.

Every run: commands within the limits and the rate limits, no thrust lost at a dead-zone edge
(no thruster-step where a non-zero command produced zero thrust), and the orientation task gives
way before the path task (the guidance mode only ever steps down: C+orientation -> C -> C' ->
none). The law-C assertions need the scale-free selector of the guidance engineer (issue 10
item 1); they are strict xfails until it is merged.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from varact.guidance import AlongPath, Circle, FixedHeading, LawSelector, Line, PathFollower
from varact.plant import RampEfficiency, StepEfficiency, crab3, seed_auv, twin_propeller
from varact.sim import simulate

pytestmark = pytest.mark.slow

RANK = {"C+orientation": 3, "C": 2, "C'": 1, "none": 0}


def _selector_keeps(vehicle, d, mode) -> bool:
    A = vehicle.geometry * d
    return LawSelector().select(0.0, A, vehicle.lower, vehicle.upper).mode == mode


CRAB_SCALE_FREE = _selector_keeps(crab3(), 0.3, "C+orientation")
TWIN_SCALE_FREE = _selector_keeps(twin_propeller(), 0.2, "C'")
needs_selector = pytest.mark.xfail(not CRAB_SCALE_FREE, strict=True,
                                   reason="needs the scale-free law selector (issue 10 item 1)")


def _crab_run(vehicle, allocator, duration=50.0):
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, speed=1.0,
                            orientation=FixedHeading(math.pi / 4))
    return simulate(vehicle, None, follower, allocator, initial_state=[0, -10, 0, 1, 0, 0],
                    duration=duration)


def _check_every_run(result):
    metrics = result.metrics
    assert metrics["limit_violations"] == 0
    assert metrics["rate_violations"] == 0
    assert metrics["dead_zone_violations"] == 0
    frame = result.timeseries
    n = result.vehicle.n_thrusters
    commands = frame[[f"command_{i}" for i in range(n)]].to_numpy()
    thrust = frame[[f"thrust_{i}" for i in range(n)]].to_numpy()
    assert not np.any((commands != 0) & (thrust == 0))  # no thrust lost at dead-zone edges
    ranks = frame.law.map(RANK).to_numpy()
    assert np.all(np.diff(ranks) <= 0), list(dict.fromkeys(frame.law))  # only steps down


@pytest.mark.parametrize("allocator", ["qp", "wls", "hqp"])
def test_crab3_loses_t1_gradually(allocator):
    vehicle = crab3().with_efficiency({0: RampEfficiency(t0=5.0, t1=20.0, v0=1.0, v1=0.0)})
    result = _crab_run(vehicle, allocator, duration=35.0)
    _check_every_run(result)
    frame = result.timeseries
    # two non-colinear thrusters remain: the path is kept all along, the orientation goes
    assert frame.y1.abs().max() < 1e-2
    assert frame[frame.t > 28].y1.abs().max() < 1e-4
    assert frame.law.iloc[0] == "C+orientation" and frame.law.iloc[-1] == "C"


@pytest.mark.parametrize("allocator", ["qp", "hqp"])
def test_crab3_dead_zone_thruster_loss_step(allocator):
    vehicle = crab3(f_max=1.3, dead_zone=0.11).with_efficiency(
        {0: StepEfficiency(time=10.0, value=0.0)})
    result = _crab_run(vehicle, allocator, duration=25.0)
    _check_every_run(result)
    assert result.metrics["dead_zone_zeroed"] == 0


def test_seed_auv_thruster_loss_step():
    vehicle = seed_auv().with_efficiency({1: StepEfficiency(time=15.0, value=0.0)})
    follower = PathFollower(Circle((0.0, 0.0), 15.0), vehicle.dynamics, speed=1.0,
                            orientation=AlongPath())
    result = simulate(vehicle, None, follower, "qp", initial_state=[0, -15, 0, 1, 0, 0],
                      duration=35.0)
    _check_every_run(result)
    assert set(result.timeseries.law) <= {"C+orientation", "C"}


@needs_selector
@pytest.mark.parametrize("allocator", ["qp", "hqp"])
def test_crab3_uniform_ramp_keeps_law_c_and_the_path(allocator):
    # every thruster ramps 1 -> 0.1 over 30 s: at 0.1 each still gives 0.2 N, twice the 0.1 N
    # the 10 m circle at 1 m/s needs, so rank-3 actuation can deliver all along
    ramp = RampEfficiency(t0=5.0, t1=35.0, v0=1.0, v1=0.1)
    vehicle = crab3().with_efficiency({i: ramp for i in range(3)})
    result = _crab_run(vehicle, allocator, duration=40.0)
    _check_every_run(result)
    frame = result.timeseries
    assert set(frame.law) <= {"C+orientation", "C"}
    assert frame.y1.abs().max() < 1e-2


@pytest.mark.xfail(not TWIN_SCALE_FREE, strict=True,
                   reason="needs the scale-free law selector (issue 10 item 1)")
def test_twin_propeller_uniform_ramp_keeps_law_c_prime():
    ramp = RampEfficiency(t0=5.0, t1=35.0, v0=1.0, v1=0.15)
    vehicle = twin_propeller().with_efficiency({0: ramp, 1: ramp})
    result = simulate(vehicle, Line((0.0, 0.0), (300.0, 0.0)), "auto", "qp",
                      initial_state=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], duration=40.0)
    _check_every_run(result)
    frame = result.timeseries
    assert set(frame.law) == {"C'"}
    assert frame.y1.abs().max() < 0.1
