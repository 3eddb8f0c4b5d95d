"""The allocator comparison suite: every library scenario x every allocator (issue 6).

Each scenario states its expectations in ``[expect]`` (keys documented in
``varact.sim.library``); the runs come from the session-scoped campaign in ``conftest.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from varact import allocation
from varact.sim import load_scenario
from varact.sim.columns import residual_column, target_column
from varact.sim.library import library_scenarios

SCENARIOS = {name: load_scenario(path) for name, path in library_scenarios().items()}
ALLOCATORS = allocation.available()
CONSTRAINED = [name for name in ALLOCATORS if allocation.get(name).respects_limits]
UNCONSTRAINED = [name for name in ALLOCATORS if name not in CONSTRAINED]
PRIORITISED = ["qp", "hqp"]


def _cases(allocators, predicate=lambda expect: True):
    return [pytest.param(scenario, allocator, id=f"{scenario}-{allocator}")
            for scenario, loaded in SCENARIOS.items() if predicate(loaded.expect)
            for allocator in allocators]


def _modes(result) -> list[str]:
    laws = list(result.timeseries["law"])
    return [law for i, law in enumerate(laws) if i == 0 or law != laws[i - 1]]


def _tail_y1(result, tail: float) -> float:
    frame = result.timeseries
    t = frame["t"].to_numpy()
    return float(np.abs(frame["y1"].to_numpy()[t >= t[-1] - tail + 1e-9]).max())


def _path_tasks(result) -> list[str]:
    return [name for name, level in result.task_priorities.items() if level == 1]


# ---------------------------------------------------------------------------------------------
# every run


@pytest.mark.parametrize(("scenario", "allocator"), _cases(ALLOCATORS))
def test_run_completes_with_finite_forces(library_run, scenario, allocator):
    result = library_run(scenario, allocator)
    assert len(result.timeseries) == round(SCENARIOS[scenario].duration
                                           * SCENARIOS[scenario].control_rate)
    assert np.isfinite(result.commands()).all() and np.isfinite(result.thrusts()).all()
    assert not result.metrics["diverged"]
    assert result.metrics["alloc_fallbacks"] == 0


@pytest.mark.parametrize(("scenario", "allocator"), _cases(CONSTRAINED))
def test_constrained_allocators_show_zero_violations(library_run, scenario, allocator):
    metrics = library_run(scenario, allocator).metrics
    assert metrics["limit_violations"] == 0
    assert metrics["rate_violations"] == 0
    assert metrics["dead_zone_violations"] == 0


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_scenario_hold_limits_list_is_every_allocator_that_claims_constraints(scenario):
    assert sorted(SCENARIOS[scenario].expect["hold_limits"]) == sorted(CONSTRAINED)


@pytest.mark.parametrize(("scenario", "allocator"), _cases(ALLOCATORS))
def test_violations_are_recorded_as_they_happened(library_run, scenario, allocator):
    """Recount the violations from the commands: the metrics hide nothing (pinv-zeta too)."""
    result = library_run(scenario, allocator)
    vehicle = result.vehicle
    commands = result.commands()
    slack = 1e-9 * np.maximum(np.maximum(np.abs(vehicle.lower), np.abs(vehicle.upper)), 1.0)
    beyond = (commands > vehicle.upper + slack) | (commands < vehicle.lower - slack)
    magnitude = np.abs(commands)
    zones = vehicle.dead_zones
    inside = (magnitude > 0) & (magnitude < zones)  # the actuator's definition, exactly
    allowed = vehicle.rate_limits * result.dt
    too_fast = np.abs(np.diff(commands, axis=0)) > allowed * (1 + 1e-9) + 1e-9
    metrics = result.metrics
    assert metrics["limit_violations"] == int(beyond.sum())
    assert metrics["dead_zone_violations"] == int(inside.sum())
    assert metrics["rate_violations"] == int(too_fast.sum())
    excess = np.maximum(commands - vehicle.upper, vehicle.lower - commands).max()
    assert metrics["limit_violation_max"] == pytest.approx(max(0.0, float(excess)), abs=1e-12)


# ---------------------------------------------------------------------------------------------
# qp and hqp: convergence, law sequence, command steps at faults, orientation given up first


@pytest.mark.parametrize(("scenario", "allocator"),
                         _cases(PRIORITISED, lambda e: "converges" in e))
def test_prioritised_allocators_converge_where_the_actuation_allows(library_run, scenario,
                                                                   allocator):
    expect = SCENARIOS[scenario].expect
    result = library_run(scenario, allocator)
    metrics = result.metrics
    if not expect["converges"]:
        assert not metrics["settled"]
        return
    assert metrics["settled"], f"|y1| at the end: {abs(result.timeseries.y1.iloc[-1]):.3g} m"
    assert _tail_y1(result, expect.get("tail", 5.0)) <= expect["threshold"]
    if "settle_by" in expect:
        assert metrics["settling_time"] <= expect["settle_by"]


@pytest.mark.parametrize(("scenario", "allocator"), _cases(PRIORITISED, lambda e: "laws" in e))
def test_guidance_goes_through_the_expected_laws(library_run, scenario, allocator):
    assert _modes(library_run(scenario, allocator)) == SCENARIOS[scenario].expect["laws"]


def _has_faults(scenario: str) -> bool:
    return bool(SCENARIOS[scenario].vehicle.efficiency.events())


@pytest.mark.parametrize(("scenario", "allocator"),
                         [p for p in _cases(PRIORITISED) if _has_faults(p.values[0])])
def test_command_step_at_fault_instants_stays_below_the_rate_limit(library_run, scenario,
                                                                   allocator):
    result = library_run(scenario, allocator)
    allowed = result.vehicle.rate_limits * result.dt
    assert np.isfinite(allowed).all(), "fault scenarios give every thruster a rate limit"
    commands = result.commands()
    t = result.time
    window = SCENARIOS[scenario].metric_options.fault_window
    for fault in result.fault_times:
        rows = np.flatnonzero((t >= fault - 1e-9) & (t <= fault + window))
        steps = np.abs(commands[rows] - commands[rows - 1])
        assert (steps <= allowed * (1 + 1e-9) + 1e-12).all(), f"fault at {fault:g} s"
    assert result.metrics["max_command_step_after_faults"] <= allowed.max() * (1 + 1e-9)


@pytest.mark.parametrize(("scenario", "allocator"),
                         _cases(PRIORITISED, lambda e: "orientation_dropped_at" in e))
def test_orientation_is_dropped_not_the_path_when_actuation_is_lost(library_run, scenario,
                                                                    allocator):
    expect = SCENARIOS[scenario].expect
    result = library_run(scenario, allocator)
    frame = result.timeseries
    t = frame["t"].to_numpy()
    drop = expect["orientation_dropped_at"]
    before = (t >= drop - 1.0) & (t < drop - 1e-9)
    after = t >= drop - 1e-9
    assert (frame["law"][before] == "C+orientation").all()
    assert np.isfinite(frame["orientation_error"][before]).all()
    # from the fault on: no orientation task, but the path tasks at every step ...
    assert not (frame["law"][after] == "C+orientation").any()
    assert not (frame["law"][after] == "none").any()
    assert frame["orientation_error"][after].isna().all()
    for name in _path_tasks(result):
        assert np.isfinite(frame[target_column(name, 0)][after]).all()
    # ... achieved once the transient of the switch is over, and the path held
    tail = expect.get("tail", 5.0)
    late = t >= t[-1] - tail + 1e-9
    residual = np.sqrt(sum(frame[residual_column(name)][late].to_numpy() ** 2
                           for name in _path_tasks(result)))
    assert residual.max() < 1e-3
    assert _tail_y1(result, tail) <= expect["threshold"]


@pytest.mark.parametrize(("scenario", "allocator"),
                         _cases(PRIORITISED, lambda e: "orientation_resumed_at" in e))
def test_orientation_resumes_when_the_thruster_returns(library_run, scenario, allocator):
    expect = SCENARIOS[scenario].expect
    result = library_run(scenario, allocator)
    frame = result.timeseries
    t = frame["t"].to_numpy()
    back = expect["orientation_resumed_at"]
    end = expect.get("orientation_dropped_at", t[-1] + result.dt)
    assert frame["orientation_error"][t < back - 1e-9].isna().all()
    during = (t >= back - 1e-9) & (t < end - 1e-9)
    assert (frame["law"][during] == "C+orientation").all()
    error = frame["orientation_error"][during].to_numpy()
    assert np.isfinite(error).all()
    # the heading was free while T1 was off: it starts far off, and is brought back
    assert abs(error[0]) > 10 * expect["orientation_error"]
    last_second = t[during] >= end - 1.0
    assert np.abs(error[last_second]).max() <= expect["orientation_error"]


@pytest.mark.parametrize(("scenario", "allocator"),
                         _cases(PRIORITISED, lambda e: e.get("saturates", False)))
def test_saturating_scenario_saturates_and_still_holds_the_path(library_run, scenario,
                                                                allocator):
    expect = SCENARIOS[scenario].expect
    result = library_run(scenario, allocator)
    assert result.metrics["saturation_fraction"] > 0.1
    assert _tail_y1(result, expect.get("tail", 5.0)) <= expect["threshold"]


@pytest.mark.parametrize(("scenario", "allocator"),
                         _cases(ALLOCATORS, lambda e: "offset_at_least" in e))
def test_a_model_that_leaves_an_offset_leaves_it(library_run, scenario, allocator):
    expect = SCENARIOS[scenario].expect
    result = library_run(scenario, allocator)
    assert _tail_y1(result, expect.get("tail", 5.0)) >= expect["offset_at_least"]


# ---------------------------------------------------------------------------------------------
# events: a double failure is an event, not a crash


@pytest.mark.parametrize(("scenario", "allocator"), _cases(ALLOCATORS, lambda e: "expect_event"
                                                           in e))
def test_expected_event_is_raised_and_the_thrusters_ramp_down(library_run, scenario,
                                                              allocator):
    expect = SCENARIOS[scenario].expect
    result = library_run(scenario, allocator)
    events = result.events_of(expect["expect_event"])
    assert len(events) == 1
    assert events[0].time == pytest.approx(expect["event_at"], abs=result.dt)
    t = result.time
    after = t >= events[0].time - 1e-9
    assert (result.timeseries["law"][after] == "none").all()
    # the safe stop (issue 12): the remaining thruster slows the vehicle and holds its heading
    # as far as it can, within the rate limits, instead of cutting to zero
    speed = np.hypot(result.timeseries.u, result.timeseries.v).to_numpy()[after]
    assert speed[-1] <= speed[0] + 1e-9
    assert result.metrics["rate_violations"] == 0 or allocator in UNCONSTRAINED


# ---------------------------------------------------------------------------------------------
# pinv-zeta, the report's allocator: its behaviour recorded, not hidden


@pytest.mark.parametrize("scenario", [s for s, loaded in SCENARIOS.items()
                                      if "pinv_zeta_follows" in loaded.expect])
def test_pinv_zeta_follows_the_path_where_the_report_says_it_does(library_run, scenario):
    expect = SCENARIOS[scenario].expect
    result = library_run(scenario, "pinv-zeta")
    follows = result.metrics["settled"] and _tail_y1(result, expect.get("tail", 5.0)) \
        <= expect["threshold"]
    assert follows == expect["pinv_zeta_follows"]


@pytest.mark.parametrize("scenario", [s for s, loaded in SCENARIOS.items()
                                      if "pinv_zeta_violates" in loaded.expect])
def test_pinv_zeta_violations_are_what_the_scenario_states(library_run, scenario):
    metrics = library_run(scenario, "pinv-zeta").metrics
    total = metrics["limit_violations"] + metrics["rate_violations"] \
        + metrics["dead_zone_violations"]
    assert (total > 0) == SCENARIOS[scenario].expect["pinv_zeta_violates"]


def test_pinv_zeta_is_the_unconstrained_reference():
    assert UNCONSTRAINED == ["pinv-zeta"]
    assert {"qp", "hqp", "wls"} <= set(CONSTRAINED)


def test_pinv_zeta_limit_excess_is_reported_in_newtons(library_run):
    """In the aggressive scenario the report's allocator asks beyond 2 N; the excess shows."""
    metrics = library_run("crab3-aggressive", "pinv-zeta").metrics
    assert metrics["limit_violations"] > 0
    assert metrics["limit_violation_max"] > 0.01
    assert not math.isnan(metrics["limit_violation_max"])
