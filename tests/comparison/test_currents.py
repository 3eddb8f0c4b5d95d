"""The library's current scenarios: what the controller knows of the current decides the offset.

Each feed-forward scenario has a still-water-model twin (same vehicle, path, current and
start); the runs come from the session's library campaign (``conftest.py``).
"""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation
from varact.plant import KnownCurrentModel
from varact.sim.library import load_library

#: feed-forward scenario -> its still-water-model twin
TWINS = {
    "twin-current-line-known": "twin-current-line-still",
    "twin-current-circle-known": "twin-current-circle-still",
}
#: scenario estimating the current (CurrentObserver) -> its still-water-model twin
ESTIMATED = {
    "twin-current-line-estimate": "twin-current-line-still",
    "twin-current-circle-estimate": "twin-current-circle-still",
}
CURRENT_SCENARIOS = [*TWINS, *TWINS.values(), *ESTIMATED, "twin-current-loss",
                     "twin-waves-noise"]
ALLOCATORS = allocation.available()


def _tail(result, seconds: float = 10.0) -> float:
    frame = result.timeseries
    t = frame["t"].to_numpy()
    return float(np.abs(frame["y1"].to_numpy()[t >= t[-1] - seconds + 1e-9]).max())


@pytest.mark.parametrize("name", CURRENT_SCENARIOS)
def test_current_scenarios_are_in_a_cross_current_of_0_3_m_per_s(name):
    scenario = load_library(name)
    velocity = scenario.vehicle.current.velocity(0.0, np.zeros(2))
    np.testing.assert_allclose(velocity, [0.0, 0.3], atol=1e-8)
    known = scenario.environment.feedforward == "known"
    assert isinstance(scenario.controller_model, KnownCurrentModel) == known
    assert scenario.controller_dynamics is (scenario.controller_model if known
                                            else scenario.vehicle.dynamics)


@pytest.mark.parametrize("fed_forward", list(TWINS))
def test_twins_differ_only_in_what_the_controller_knows(fed_forward):
    a, b = load_library(fed_forward), load_library(TWINS[fed_forward])
    assert (a.environment.feedforward, b.environment.feedforward) == ("known", "none")
    assert a.guidance_options["path"].length == b.guidance_options["path"].length
    assert a.initial_state == b.initial_state
    assert repr(a.vehicle.current) == repr(b.vehicle.current)


@pytest.mark.parametrize("allocator", ALLOCATORS)
@pytest.mark.parametrize("fed_forward", list(TWINS))
def test_the_feed_forward_removes_the_still_water_models_offset(library_run, fed_forward,
                                                               allocator):
    """Measured against the twin's offset in the same test: at least 1000 times smaller."""
    plain = _tail(library_run(TWINS[fed_forward], allocator))
    corrected = _tail(library_run(fed_forward, allocator))
    assert plain > 0.2
    assert corrected < 1e-3 * plain


@pytest.mark.parametrize("name", ["twin-current-line-still",
                                  "twin-current-line-known"])
def test_on_the_line_the_hull_settles_along_the_water_it_crosses(library_run, name):
    """Independent check of the steady state in a current (either model).

    The boat has no lateral thruster: in a steady straight run (r = 0, nu_dot = 0) the sway
    equation of the relative-velocity model leaves only the fluid damping of the relative sway,
    ``D_22 v_r = 0``, so ``v_r = v - v_c = 0``: the hull points along the velocity relative to
    the water, ``theta = atan2(V_gy - V_cy, V_gx - V_cx)`` with ``V_g`` the velocity over
    ground. With a zero yaw moment from the water (``v_r = 0``), the propellers push equally.
    """
    result = library_run(name, "qp")
    frame = result.timeseries.iloc[-100:]  # the last 5 s
    theta, u, v = frame.theta_m.to_numpy(), frame.u.to_numpy(), frame.v.to_numpy()
    # the run's end is steady to about 1e-6 (the still-water model's offset still settles); the
    # bounds below are far under the current's scale (v_c = 0.29 m/s, a crab angle of 0.29 rad)
    assert np.abs(frame.r).max() < 1e-4
    v_c = 0.3 * np.cos(theta)  # sway of the current (0, 0.3) in the body frame
    assert np.abs(v - v_c).max() < 1e-4
    ground_x = u * np.cos(theta) - v * np.sin(theta)
    ground_y = u * np.sin(theta) + v * np.cos(theta)
    np.testing.assert_allclose(theta, np.arctan2(ground_y - 0.3, ground_x), atol=1e-4)
    assert np.abs(ground_y).max() < 1e-4  # steady: along the line
    thrust = result.thrusts()[-100:]
    np.testing.assert_allclose(thrust[:, 0], thrust[:, 1], atol=1e-4 * np.abs(thrust).max())


def test_waves_move_the_boat_and_the_controller_reads_the_noisy_state(library_run):
    """On the line along x the controller's cross-track error is its measured y."""
    scenario = load_library("twin-waves-noise")
    result = library_run("twin-waves-noise", "qp")
    frame = result.timeseries
    noise = scenario.vehicle.state_noise
    measured_y = frame["y"].to_numpy() + np.array([noise.sample(t)[1] for t in frame["t"]])
    np.testing.assert_allclose(np.abs(frame["y1"]), np.abs(measured_y), atol=1e-12)
    calm = library_run("twin-current-line-known", "qp").timeseries
    late, calm_late = frame["t"] >= 20.0, calm["t"] >= 20.0
    assert np.abs(calm["y"][calm_late]).max() < 1e-6  # the same boat without waves or noise
    assert np.abs(frame["y"][late]).max() > 1e-3  # the waves push it about ...
    assert np.abs(frame["y"][late]).max() < 0.1  # ... and the path is held


@pytest.mark.parametrize("allocator", ALLOCATORS)
@pytest.mark.parametrize("estimated", list(ESTIMATED))
def test_the_estimator_removes_the_still_water_models_offset(library_run, estimated,
                                                             allocator):
    """The current unknown to the controller: its estimate removes the offset (issue 17).

    Below 1e-3 m, and at least 1000 times under the still-water twin's offset, measured in the
    same test.
    """
    plain = _tail(library_run(ESTIMATED[estimated], allocator))
    corrected = _tail(library_run(estimated, allocator))
    assert plain > 0.2
    assert corrected < 1e-3
    assert corrected < 1e-3 * plain


def test_an_estimating_scenario_gets_a_fresh_observer_on_the_controllers_model():
    scenario = load_library("twin-current-line-estimate")
    first = scenario.environment.controller_options()["current_observer"]
    second = scenario.environment.controller_options()["current_observer"]
    assert first is not second  # runs never share an estimate
    np.testing.assert_array_equal(first.estimate, [0.0, 0.0])
