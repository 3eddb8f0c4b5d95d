"""The closed loop in an environment: the controller sees the measured state, and its model.

``simulate`` hands the controller ``vehicle.measured_state(t, state)`` (state noise) while the
plant integrates the true state, and the controller's dynamics model (``controller_model``)
may differ from the plant's (a still-water model in a current, or a known-current model).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from varact.control import Controller
from varact.errors import ValidationError
from varact.guidance import FixedHeading, Line, PathFollower
from varact.plant import ConstantCurrent, KnownCurrentModel, StateNoise, Vehicle, seed_auv
from varact.sim.loop import simulate

CROSS = ConstantCurrent([0.0, 0.3])  # 0.3 m/s across a line along x
RATE = 20.0
LINE = Line((0, 0), (300, 0))


def _follower(dynamics):
    return PathFollower(LINE, dynamics, orientation=FixedHeading(0.0), law="C")


def _run(vehicle, duration=60.0, **options):
    model = options.get("controller_model") or vehicle.dynamics
    return simulate(vehicle, None, _follower(model), "qp", initial_state=[0, 0, 0, 1, 0, 0],
                    duration=duration, control_rate=RATE, **options)


def _steady(result) -> float:
    return float(np.abs(result.timeseries["y1"].to_numpy()[-200:]).max())  # the last 10 s


def test_state_noise_reaches_the_controller_but_not_the_integrator():
    noise = StateNoise([0.02, 0.05, 0.01, 0.01, 0.01, 0.005], seed=7)
    vehicle = seed_auv().with_environment(state_noise=noise)
    result = _run(vehicle, duration=5.0)
    frame = result.timeseries
    states = frame[["x", "y", "theta_m", "u", "v", "r"]].to_numpy()
    thrust = result.thrusts()
    t = frame["t"].to_numpy()
    dt = 1.0 / RATE
    # the plant: each recorded state is one RK4 step of the previous true state (no noise)
    for k in range(len(t) - 1):
        np.testing.assert_allclose(vehicle.step(t[k], states[k], thrust[k], dt), states[k + 1],
                                   rtol=1e-13, atol=1e-13)
    # the controller: a fresh controller fed the measured states gives the same commands
    replay = Controller(vehicle, _follower(vehicle.dynamics), "qp", control_rate=RATE)
    replay.reset(noise.apply(0.0, states[0]))
    commands = np.array([replay.step(t[k], noise.apply(t[k], states[k]), np.ones(3)).forces
                         for k in range(len(t))])
    np.testing.assert_array_equal(commands, result.commands())
    # on a line along x the cross-track error is the measured y: the true y plus the noise
    noise_y = np.array([noise.sample(time)[1] for time in t])
    np.testing.assert_allclose(np.abs(frame["y1"].to_numpy()), np.abs(states[:, 1] + noise_y),
                               atol=1e-12)
    assert np.abs(noise_y).max() > 0.05  # the noise is there to be seen (std 0.05 m)


def test_zero_state_noise_and_the_plants_own_model_change_nothing_bit_for_bit():
    still = seed_auv()
    reference = _run(still, duration=10.0).timeseries
    zero_noise = still.with_environment(state_noise=StateNoise(np.zeros(6), seed=1))
    for result in (_run(zero_noise, duration=10.0),
                   _run(still, duration=10.0, controller_model=still.dynamics,
                        controller_options={})):
        pd.testing.assert_frame_equal(result.timeseries.drop(columns="alloc_time"),
                                      reference.drop(columns="alloc_time"), check_exact=True)


def test_a_controller_model_with_the_known_current_removes_the_still_water_offset():
    still = seed_auv()
    plant = still.with_environment(current=CROSS)
    known = KnownCurrentModel(still.dynamics, CROSS)
    plain = _steady(_run(plant))  # the controller believes still water
    fed_forward = _run(plant, controller_model=known)
    assert plain > 1e-2  # the still-water model's offset (measured 1.44e-2 m)
    assert _steady(fed_forward) < 1e-6 < 1e-4 * plain  # measured 2.4e-8 m
    # the same as the documented construction of one vehicle carrying both (plant and model)
    carried = _run(Vehicle(still.thrusters, known, current=CROSS))
    np.testing.assert_allclose(fed_forward.timeseries["y1"], carried.timeseries["y1"],
                               rtol=0, atol=1e-12)


def test_the_controller_model_is_what_the_controller_uses_even_when_it_is_wrong():
    """Still water, but the controller believes in a cross current: the offset appears."""
    still = seed_auv()
    believed = KnownCurrentModel(still.dynamics, CROSS)
    assert _steady(_run(still)) < 1e-6
    assert _steady(_run(still, controller_model=believed)) > 1e-2


def test_controller_model_and_options_are_checked():
    vehicle = seed_auv()
    with pytest.raises(ValidationError, match="^controller_model"):
        _run(vehicle, duration=1.0, controller_model="still water")
    with pytest.raises(ValidationError, match="^controller_options.*records"):
        _run(vehicle, duration=1.0, controller_options={"no_such_keyword": 1})
    with pytest.raises(ValidationError, match="^controller_options"):
        _run(vehicle, duration=1.0, controller_options=[("records", True)])
