"""Feed-forward of a known current: the steady cross-track error of a line vanishes."""

import math

import numpy as np
import pytest

from varact.errors import ValidationError
from varact.guidance import Circle, FixedHeading, Line, PathFollower
from varact.plant import (
    CallableCurrent,
    ConstantCurrent,
    KnownCurrentModel,
    LapierreAUV,
    RigidBody,
    Vehicle,
    seed_auv,
    twin_propeller,
)
from varact.sim.loop import simulate

CROSS = ConstantCurrent([0.0, 0.3])  # 0.3 m/s across a line along x


def _steady_cross_track(vehicle):
    follower = PathFollower(Line((0, 0), (300, 0)), vehicle.dynamics,
                            orientation=FixedHeading(0.0), law="C")
    result = simulate(vehicle, None, follower, "qp", initial_state=[0, 0, 0, 1, 0, 0],
                      duration=60.0, control_rate=20.0)
    frame = result.timeseries
    assert not frame[[f"saturated_{i}" for i in range(vehicle.n_thrusters)]].to_numpy().any()
    return np.abs(frame["y1"].to_numpy()[-200:]).max()  # the last 10 s


def test_known_current_feed_forward_removes_the_steady_cross_track_error_on_a_line():
    still = seed_auv()
    in_current = still.with_environment(current=CROSS)
    fed_forward = Vehicle(still.thrusters, KnownCurrentModel(still.dynamics, CROSS),
                          current=CROSS)
    plain = _steady_cross_track(in_current)
    corrected = _steady_cross_track(fed_forward)
    assert plain > 1e-2  # the still-water model leaves an offset (measured 1.44e-2 m)
    assert corrected < 1e-6  # measured 2.4e-8 m (zero-order hold at 20 Hz)
    assert _steady_cross_track(still) < 1e-6  # still water, for reference


@pytest.mark.parametrize("dynamics", [LapierreAUV(), LapierreAUV(cross_terms=True),
                                      twin_propeller().dynamics, RigidBody(2.0, 3.0)])
def test_known_current_model_bias_is_the_plant_bias_and_its_jacobian_is_right(dynamics):
    current = ConstantCurrent.from_speed(0.4, 0.7)
    model = KnownCurrentModel(dynamics, current)
    thrusters = seed_auv().thrusters
    plant = Vehicle(thrusters, dynamics, current=current)
    believed = Vehicle(thrusters, model)  # no plant current: the model's bias drives it
    rng = np.random.default_rng(2)
    for _ in range(10):
        state = np.concatenate([rng.uniform(-9, 9, 2), rng.uniform(-3, 3, 1),
                                rng.uniform(-1.5, 1.5, 3)])
        forces = rng.uniform(-100, 100, 3)
        np.testing.assert_allclose(believed.derivative(0.0, state, forces),
                                   plant.derivative(0.0, state, forces), rtol=1e-12, atol=1e-12)
        h = 1e-6
        numeric = np.column_stack([
            (model.bias(state + h * e) - model.bias(state - h * e)) / (2 * h)
            for e in np.eye(6)[3:]])
        scale = max(1.0, np.abs(numeric).max())
        np.testing.assert_allclose(model.bias_jacobian(state), numeric, atol=1e-6 * scale)


@pytest.mark.parametrize("dynamics", [LapierreAUV(cross_terms=True), twin_propeller().dynamics])
def test_known_current_model_heading_derivative_against_finite_differences(dynamics):
    model = KnownCurrentModel(dynamics, ConstantCurrent.from_speed(0.4, 0.7))
    rng = np.random.default_rng(4)
    for _ in range(10):
        state = np.concatenate([rng.uniform(-9, 9, 2), rng.uniform(-3, 3, 1),
                                rng.uniform(-1.5, 1.5, 3)])
        h = 1e-6
        step = np.zeros(6)
        step[2] = h
        numeric = (model.bias(state + step) - model.bias(state - step)) / (2 * h)
        scale = max(1.0, np.abs(numeric).max())
        np.testing.assert_allclose(model.bias_heading_derivative(state), numeric,
                                   atol=1e-6 * scale)


def _steady_cross_track_c_prime(vehicle, path, start):
    follower = PathFollower(path, vehicle.dynamics, law="C'")
    result = simulate(vehicle, None, follower, "hqp", initial_state=start, duration=90.0,
                      control_rate=20.0)
    return np.abs(result.timeseries["y1"].to_numpy()[-200:]).max()  # the last 10 s


@pytest.mark.parametrize(("path", "start", "plain_offset", "bound"), [
    (Line((0, 0), (300, 0)), [0, 0, 0, 1, 0, 0], 0.5, 1e-6),  # measured 0.68 m, 1.0e-8 m
    (Circle((0, 0), 20.0), [0, -20, 0, 1, 0, 0], 0.2, 1e-4),  # measured 0.27 m, 1.0e-5 m
])
def test_known_current_feed_forward_with_law_c_prime(path, start, plain_offset, bound):
    """The twin-propeller vehicle crabs into the current; C' needs the bias's heading rate."""
    still = twin_propeller()
    plain = _steady_cross_track_c_prime(still.with_environment(current=CROSS), path, start)
    fed_forward = Vehicle(still.thrusters, KnownCurrentModel(still.dynamics, CROSS),
                          current=CROSS)
    corrected = _steady_cross_track_c_prime(fed_forward, path, start)
    assert plain > plain_offset
    assert corrected < bound


def test_known_current_model_input_is_checked():
    with pytest.raises(ValidationError, match="current"):
        KnownCurrentModel(LapierreAUV(), CallableCurrent(lambda t, x, y: (0.1 * t, 0.0)))
    with pytest.raises(ValidationError, match="state"):
        KnownCurrentModel(LapierreAUV(), CROSS).bias([1.0, 0.0, 0.0])
    assert math.isclose(KnownCurrentModel(LapierreAUV(), CROSS).M[0, 0], LapierreAUV().m_u)
