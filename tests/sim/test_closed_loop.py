import math

import numpy as np
import pytest

from varact.guidance import Circle, FixedHeading, Line, PathFollower
from varact.plant import StepEfficiency, crab3, twin_propeller
from varact.sim import METRIC_NAMES, MetricOptions, simulate


def _crab_on_circle(allocator, vehicle, duration=40.0, threshold=0.05, **kwargs):
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, speed=1.0,
                            orientation=FixedHeading(math.pi / 4))
    return simulate(vehicle, None, follower, allocator, initial_state=[-4, -12, 0, 0.5, 0, 0],
                    duration=duration, metric_options=MetricOptions(settle_threshold=threshold),
                    **kwargs)


@pytest.mark.parametrize("allocator", ["qp", "hqp", "pinv-zeta"])
def test_crab3_nominal_converges_to_the_circle(allocator):
    result = _crab_on_circle(allocator, crab3(), duration=40.0, threshold=0.01)
    metrics = result.metrics
    assert metrics["settled"] and metrics["settling_time"] < 30.0
    assert metrics["y1_max_after_settling"] < 0.01
    assert not metrics["diverged"]
    frame = result.timeseries
    late = frame[frame.t > 30]
    # on the circle: the speed reaches its reference and the heading its target
    assert np.allclose(late.nu, 1.0, atol=1e-3)
    assert np.abs(late.orientation_error).max() < 1e-2
    assert set(METRIC_NAMES) <= set(metrics)


def test_thruster_loss_qp_hqp_hold_the_path_and_limits_pinv_zeta_violations_recorded():
    vehicle = crab3(f_max=0.5).with_efficiency({0: StepEfficiency(time=20.0, value=0.0)})
    results = {name: _crab_on_circle(name, vehicle, duration=60.0)
               for name in ("qp", "hqp", "pinv-zeta")}
    for name in ("qp", "hqp"):
        metrics = results[name].metrics
        assert metrics["settled"] and metrics["y1_max_after_settling"] < 0.05, name
        assert metrics["limit_violations"] == 0 and metrics["rate_violations"] == 0, name
        frame = results[name].timeseries
        # the lost thruster is commanded exactly zero after the fault
        assert (frame[frame.t >= 20.0].command_0 == 0.0).all(), name
        # the orientation task is dropped at the loss, the path is not
        assert set(frame[frame.t < 20.0].law) == {"C+orientation"}
        assert set(frame[frame.t >= 20.0].law) == {"C"}
    reference = results["pinv-zeta"].metrics
    assert reference["limit_violations"] > 0 and reference["limit_violation_max"] > 0.1
    # the violations are of the commanded forces: the produced thrust never exceeds the limit
    thrust = results["pinv-zeta"].thrusts()
    assert np.abs(thrust).max() <= 0.5 + 1e-12
    kinds = [(e.kind, e.time) for e in results["qp"].events]
    assert ("fault", 20.0) in kinds and ("law-switch", 20.0) in kinds


def test_controller_estimate_differs_from_truth():
    # the controller believes thruster 0 still works after it is lost
    vehicle = crab3().with_efficiency({0: StepEfficiency(time=5.0, value=0.0)})
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics)
    result = simulate(vehicle, None, follower, "qp", initial_state=[0, -10, 0, 1, 0, 0],
                      duration=10.0, estimated_efficiency=[1.0, 1.0, 1.0])
    frame = result.timeseries
    after = frame[frame.t >= 5.0]
    assert (after.efficiency_0 == 0.0).all() and (after.estimate_0 == 1.0).all()
    assert (after.thrust_0.abs() > 0).any()  # commanded (uselessly) because believed working
    assert set(after.law) == {"C"}  # the selector sees the believed rank-3 actuation (no task)


def test_zero_order_hold_and_finer_integration_agree():
    vehicle = crab3()
    common = dict(initial_state=[0, -11, 0, 0.5, 0, 0], duration=5.0, control_rate=20.0)
    coarse = simulate(vehicle, Circle((0, 0), 10.0), "auto", "qp", **common)
    fine = simulate(vehicle, Circle((0, 0), 10.0), "auto", "qp", integration_step=0.0125,
                    **common)
    assert len(coarse.timeseries) == len(fine.timeseries) == 100
    # same held commands, integrated at 50 ms and 12.5 ms: RK4 agrees closely
    difference = np.abs(coarse.timeseries[["x", "y"]].to_numpy()
                        - fine.timeseries[["x", "y"]].to_numpy()).max()
    assert difference < 1e-4
    with pytest.raises(ValueError, match="integration_step"):
        simulate(vehicle, Circle((0, 0), 10.0), "auto", "qp", integration_step=0.03, **common)


@pytest.mark.parametrize(("end", "stops"), [("stop", True), ("hold", False)])
def test_open_path_end_stops_or_holds(end, stops):
    vehicle = twin_propeller()
    follower = PathFollower(Line((0, 0), (12, 0)), vehicle.dynamics, speed=1.0, end=end)
    result = simulate(vehicle, None, follower, "qp", initial_state=[0, 0.5, 0, 1.0, 0, 0],
                      duration=30.0)
    ends = result.events_of("path-end")
    assert len(ends) == 1
    assert 8.0 < ends[0].time < 16.0
    final_time = result.timeseries.t.iloc[-1]
    if stops:
        assert final_time == pytest.approx(ends[0].time)
        assert result.metrics["stopped"] == "path-end"
    else:
        assert final_time == pytest.approx(30.0 - 0.01)
        assert (result.timeseries.s <= 12.0 + 1e-9).all()  # never extrapolated


def test_divergence_is_detected_and_stops_the_run():
    vehicle = crab3()
    result = simulate(vehicle, Circle((0, 0), 10.0), "auto", "qp",
                      initial_state=[0, -30, 0, 0.5, 0, 0], duration=20.0,
                      metric_options=MetricOptions(divergence_bound=5.0))
    assert result.metrics["diverged"] is True
    assert result.events_of("diverged")
    assert result.timeseries.t.iloc[-1] < 1.0


def test_rank_one_actuation_is_an_event_not_a_crash():
    vehicle = crab3().with_efficiency({0: StepEfficiency(2.0, 0.0), 1: StepEfficiency(2.0, 0.0)})
    result = simulate(vehicle, Circle((0, 0), 10.0), "auto", "qp",
                      initial_state=[0, -10, 0, 1.0, 0, 0], duration=4.0)
    cannot = result.events_of("cannot-follow")
    assert len(cannot) == 1 and cannot[0].time == pytest.approx(2.0)
    frame = result.timeseries
    after = frame[frame.t >= 2.0]
    assert set(after.law) == {"none"}
    # the safe stop (issue 12): the remaining thruster slows the vehicle and holds its heading
    # as far as it can, within its rate limit (20 N/s), never an abrupt zero
    assert result.metrics["rate_violations"] == 0
    speed = np.hypot(after.u, after.v).to_numpy()
    assert speed[-1] < speed[0] and np.abs(after.r).max() < 0.5
    assert np.abs(np.diff(after.command_2.to_numpy())).max() <= 20.0 * result.dt + 1e-9


def test_bad_simulate_arguments():
    vehicle = crab3()
    circle = Circle((0, 0), 10.0)
    with pytest.raises(ValueError, match="initial_state"):
        simulate(vehicle, circle, initial_state=[0, 0, 0])
    with pytest.raises(ValueError, match="duration"):
        simulate(vehicle, circle, duration=-1.0)
    with pytest.raises(KeyError, match="known allocators"):
        simulate(vehicle, circle, allocator="nope")
    with pytest.raises(ValueError, match="law"):
        simulate(vehicle, circle, law=3)
    with pytest.raises(ValueError, match=r"dead_zone.*rate_limit \* dt"):
        simulate(crab3(dead_zone=0.5, rate_limit=20.0), circle, duration=1.0,
                 control_rate=50.0)
    with pytest.raises(ValueError, match=r"estimated_efficiency\[1\]"):
        simulate(vehicle, circle, duration=0.1,
                 estimated_efficiency=lambda t, state: [1.0, 1.2, 1.0])
