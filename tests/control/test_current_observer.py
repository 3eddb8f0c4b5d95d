"""The unknown-current observer: its sensitivity, its convergence, and the closed loop with it.

Derivation and convergence argument: docs/currents.md, "Unknown current: the estimator".
"""

import math
import pickle

import numpy as np
import pytest

from varact.control import Controller, CurrentObserver
from varact.errors import ValidationError
from varact.guidance import Circle, FixedHeading, Line, PathFollower
from varact.plant import (
    ConstantCurrent,
    KnownCurrentModel,
    LapierreAUV,
    RigidBody,
    StateNoise,
    StepEfficiency,
    seed_auv,
    twin_propeller,
    vectored_rov,
)
from varact.sim.loop import simulate

CROSS = ConstantCurrent([0.0, 0.3])  # 0.3 m/s across a line along x
LINE = Line((0, 0), (300, 0))
CIRCLE = Circle((0, 0), 20.0)


def _random_state(rng):
    return np.concatenate([rng.uniform(-9, 9, 2), rng.uniform(-3, 3, 1),
                           rng.uniform(-1.5, 1.5, 3)])


@pytest.mark.parametrize("dynamics", [LapierreAUV(cross_terms=True), twin_propeller().dynamics,
                                      vectored_rov().dynamics])
def test_sensitivity_is_the_derivative_of_the_bias_in_the_current(dynamics):
    observer = CurrentObserver(dynamics)
    rng = np.random.default_rng(7)
    for _ in range(10):
        state = _random_state(rng)
        current = rng.uniform(-0.6, 0.6, 2)
        h = 1e-6
        numeric = np.column_stack([
            (KnownCurrentModel(dynamics, ConstantCurrent(current + h * e)).bias(state)
             - KnownCurrentModel(dynamics, ConstantCurrent(current - h * e)).bias(state))
            / (2 * h) for e in np.eye(2)])
        scale = max(1.0, np.abs(numeric).max())
        np.testing.assert_allclose(observer.sensitivity(state, current), numeric,
                                   atol=1e-6 * scale)


@pytest.mark.parametrize("substeps", [1, 3])
def test_prediction_is_the_plant_step_in_the_estimated_current(substeps):
    """The predictor is the loop's RK4 step of a plant in the estimated current."""
    vehicle = twin_propeller()
    observer = CurrentObserver(vehicle.dynamics, substeps=substeps)
    observer.current.set(np.array([0.2, -0.1]))
    plant = vehicle.with_environment(current=ConstantCurrent([0.2, -0.1]))
    rng = np.random.default_rng(5)
    for _ in range(5):
        state = _random_state(rng)
        forces = rng.uniform(-50, 50, vehicle.n_thrusters)
        expected = plant.step(0.0, state, forces, 0.05, substeps=substeps)
        predicted = observer.predict(state, vehicle.geometry @ forces, 0.05)
        np.testing.assert_allclose(predicted, expected, rtol=1e-13, atol=1e-13)


def _array_only(dynamics, scale: float = 1.0):
    """The same model with ``fluid_bias`` overridden alone (times ``scale``): no float twin."""
    class Overridden(type(dynamics)):
        def fluid_bias(self, nu_r):
            return scale * super().fluid_bias(nu_r)

    copy = Overridden.__new__(Overridden)
    copy.__dict__.update(dynamics.__dict__)
    return copy


@pytest.mark.parametrize("dynamics", [LapierreAUV(), LapierreAUV(cross_terms=True),
                                      twin_propeller().dynamics, vectored_rov().dynamics])
def test_prediction_on_floats_equals_the_array_prediction(dynamics):
    """The float predictor (the model's ``*_bias_terms``) is the array one's arithmetic; a
    subclass overriding an array bias alone is evaluated through it."""
    rng = np.random.default_rng(11)
    floats, arrays = CurrentObserver(dynamics), CurrentObserver(_array_only(dynamics))
    changed = CurrentObserver(_array_only(dynamics, scale=2.0))
    for _ in range(20):
        current = rng.uniform(-0.5, 0.5, 2)
        for observer in (floats, arrays, changed):
            observer.current.set(current)
        state, tau = _random_state(rng), rng.uniform(-40, 40, 3)
        expected = arrays.predict(state, tau, 0.05)
        np.testing.assert_allclose(floats.predict(state, tau, 0.05), expected,
                                   rtol=1e-13, atol=1e-13)
        assert np.abs(changed.predict(state, tau, 0.05) - expected).max() > 1e-9


def _open_loop(dynamics, current, steps, h=0.05, time_constant=1.0, seed=3):
    """The observer on a plant trajectory driven by random forces (no controller)."""
    plant = KnownCurrentModel(dynamics, ConstantCurrent(current))
    truth = CurrentObserver(dynamics)  # only its predictor, with the true current
    truth.current.set(current)
    observer = CurrentObserver(dynamics, time_constant=time_constant)
    rng = np.random.default_rng(seed)
    state = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    A = np.eye(3)
    errors = []
    tau = None  # no command before the first step
    for k in range(steps):
        observer.update(k * h, state, tau, A)
        errors.append(np.linalg.norm(observer.estimate - current))
        # forces holding about 1 m/s ahead, with random kicks in every direction
        tau = plant.bias(np.array([0, 0, state[2], 1.0, 0.0, 0.0])) \
            + np.array([50.0 * (1.0 - state[3]), 0.0, 0.0]) + rng.normal(0, [20, 20, 30])
        state = truth.predict(state, tau, h)
    return np.array(errors)


@pytest.mark.parametrize("dynamics", [LapierreAUV(cross_terms=True), twin_propeller().dynamics,
                                      vectored_rov().dynamics])
def test_estimate_error_decays_as_exp_minus_t_over_the_time_constant(dynamics):
    """Whatever the forces, the error shrinks by 1 - mu per step, to first order in h.

    The sensitivity is the first-order one, ``-h M^-1 d n_c / d V_c``; the neglected O(h^2)
    coupling through the yaw rate slows the rate by up to 13 % (measured 8 % for the seed AUV).
    """
    h, time_constant = 0.05, 1.0
    mu = -math.expm1(-h / time_constant)
    errors = _open_loop(dynamics, np.array([0.2, -0.25]), 300, h, time_constant)
    assert errors[0] == pytest.approx(math.hypot(0.2, 0.25))
    assert errors[-1] < 1e-5 * errors[0]  # 15 time constants
    contraction = 1.0 - errors[101:141] / errors[100:140]  # past the transient, above round-off
    np.testing.assert_allclose(contraction, mu, rtol=0.15)


def test_frictionless_rigid_body_feels_no_current_and_the_estimate_stays():
    dynamics = RigidBody(2.0, 3.0)
    observer = CurrentObserver(dynamics, initial_current=[0.1, -0.2])
    state = np.array([1.0, 2.0, 0.3, 1.0, 0.2, 0.1])
    assert not observer.sensitivity(state).any()
    for k in range(5):
        observer.update(0.1 * k, state + 0.01 * k, np.ones(3), np.eye(3))
    np.testing.assert_array_equal(observer.estimate, [0.1, -0.2])
    assert observer.updates == 4


def _run(vehicle, path, law, allocator, observer, duration, start, efficiency=None,
         current=CROSS, orientation=None):
    dynamics = vehicle.dynamics if observer is None else observer.model
    options = {} if orientation is None else {"orientation": orientation}
    follower = PathFollower(path, dynamics, law=law, **options)
    plant = vehicle if current is None else vehicle.with_environment(current=current)
    return simulate(plant, None, follower, allocator, efficiency=efficiency,
                    initial_state=start, duration=duration, control_rate=20.0,
                    current_observer=observer)


def _steady_y1(result):
    return float(np.abs(result.timeseries["y1"].to_numpy()[-200:]).max())  # the last 10 s


CASES = {  # vehicle, path, law, allocator, duration [s], start, orientation
    "seed-line": (seed_auv, LINE, "C", "qp", 60.0, [0, 0, 0, 1, 0, 0], FixedHeading(0.0)),
    "seed-circle": (seed_auv, CIRCLE, "C", "qp", 60.0, [0, -20, 0, 1, 0, 0],
                    FixedHeading(0.0)),
    "twin-line": (twin_propeller, LINE, "C'", "hqp", 60.0, [0, 0, 0, 1, 0, 0], None),
    "twin-circle": (twin_propeller, CIRCLE, "C'", "hqp", 90.0, [0, -20, 0, 1, 0, 0], None),
}


@pytest.mark.parametrize("case", [pytest.param(case, marks=pytest.mark.slow)
                                  if case == "twin-circle" else case for case in CASES])
def test_estimator_removes_the_steady_cross_track_error_of_an_unknown_current(case):
    """Measured (max |y1| over the last 10 s, plain -> estimator): seed line 1.44e-2 ->
    7.8e-11 m, seed circle 5.9e-3 -> 2.7e-5 m, twin line (60 s) 0.677 -> 1.1e-8 m, twin
    circle (90 s: the plain law settles slowly) 0.269 -> 9.9e-6 m."""
    make, path, law, allocator, duration, start, orientation = CASES[case]
    vehicle = make()
    plain = _steady_y1(_run(vehicle, path, law, allocator, None, duration, start,
                            orientation=orientation))
    observer = CurrentObserver(vehicle.dynamics)
    estimated = _steady_y1(_run(vehicle, path, law, allocator, observer, duration, start,
                                orientation=orientation))
    np.testing.assert_allclose(observer.estimate, [0.0, 0.3], atol=1e-8)
    assert estimated < 1e-3
    assert plain > 10 * estimated
    assert plain > 5e-3  # the plain law's offset is real, not round-off


@pytest.mark.parametrize("case", ["seed-loss-line", "rov-loses-a-pair-circle"])
def test_estimator_under_current_through_a_thruster_loss(case):
    """Losing thrusters at 20 s under the unknown current: the estimate stays right, the
    law after the loss (C for the seed AUV, vectoring for the ROV) converges. Measured plain ->
    estimator: seed 9.7e-3 -> 4.7e-7 m, ROV 0.271 -> 8.4e-5 m."""
    if case == "seed-loss-line":
        vehicle, path, law, allocator = seed_auv(), LINE, "auto", "qp"
        efficiency, start, duration = {2: StepEfficiency(20.0, 0.0)}, [0, 0, 0, 1, 0, 0], 60.0
        wanted_law = "C"
    else:
        vehicle, path, law, allocator = vectored_rov(), CIRCLE, "auto", "hqp"
        efficiency = {1: StepEfficiency(20.0, 0.0), 2: StepEfficiency(20.0, 0.0)}
        start, duration, wanted_law = [0, -20, 0, 0.5, 0, 0], 80.0, "vectoring"
    plain = _steady_y1(_run(vehicle, path, law, allocator, None, duration, start, efficiency))
    observer = CurrentObserver(vehicle.dynamics)
    result = _run(vehicle, path, law, allocator, observer, duration, start, efficiency)
    assert result.timeseries["law"].iloc[-1] == wanted_law
    np.testing.assert_allclose(observer.estimate, [0.0, 0.3], atol=1e-8)
    estimated = _steady_y1(result)
    assert estimated < 1e-3
    assert plain > 10 * estimated


@pytest.mark.parametrize("case", ["seed-line", "twin-circle"])
def test_without_current_the_estimate_stays_zero_and_the_run_is_unchanged(case):
    make, path, law, allocator, _, start, orientation = CASES[case]
    vehicle = make()
    plain = _run(vehicle, path, law, allocator, None, 20.0, start, current=None,
                 orientation=orientation).timeseries
    observer = CurrentObserver(vehicle.dynamics)
    observed = _run(vehicle, path, law, allocator, observer, 20.0, start, current=None,
                    orientation=orientation).timeseries
    assert observer.updates == 399
    assert np.abs(observer.estimate).max() < 1e-12
    for column in ("x", "y", "theta_m", "u", "v", "r", "y1"):
        np.testing.assert_allclose(observed[column], plain[column], rtol=0, atol=1e-9)


def test_estimate_under_velocity_noise_stays_near_the_current():
    """The twin propeller with measured velocities noisy (5 mm/s, 2 mrad/s): measured mean
    (2.7e-4, 0.3003) m/s, scatter (2.7e-3, 1.1e-3) m/s, max |y1| 3.0e-3 m over the last 20 s
    (the plain law's offset is 0.677 m). Docs: the seed AUV's estimate is biased under noise."""
    vehicle = twin_propeller()
    observer = CurrentObserver(vehicle.dynamics)
    controller = Controller(vehicle, LINE, "hqp", law="C'", control_rate=20.0,
                            current_observer=observer)
    plant = vehicle.with_environment(current=CROSS,
                                     state_noise=StateNoise([0, 0, 0, 5e-3, 5e-3, 2e-3], seed=1))
    state = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    controller.reset(state)
    estimates, errors = [], []
    for k in range(1200):
        out = controller.step(0.05 * k, plant.measured_state(0.05 * k, state))
        state = plant.step(0.05 * k, state, out.forces, 0.05)
        estimates.append(observer.estimate)
        errors.append(abs(out.errors.y1))
    last = np.array(estimates[-400:])
    assert np.abs(last.mean(axis=0) - [0.0, 0.3]).max() < 3e-3
    assert last.std(axis=0).max() < 6e-3
    assert max(errors[-400:]) < 1e-2


def test_controller_hook_uses_the_model_resets_and_pickles():
    vehicle = seed_auv()
    observer = CurrentObserver(vehicle.dynamics, initial_current=[0.05, 0.0])
    controller = Controller(vehicle, LINE, "qp", law="C", control_rate=20.0,
                            current_observer=observer)
    assert controller.dynamics is observer.model
    assert controller.follower.dynamics is observer.model
    plant = vehicle.with_environment(current=CROSS)
    state = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    controller.reset(state)
    for k in range(40):
        out = controller.step(0.05 * k, state)
        state = plant.step(0.05 * k, state, out.forces, 0.05)
    assert observer.updates == 39
    moved = observer.estimate
    assert abs(moved[1]) > 0.1  # well on its way to 0.3 after 2 s (time constant 2 s)
    copy = pickle.loads(pickle.dumps(controller))
    assert copy.follower.dynamics is copy.current_observer.model is copy.dynamics
    np.testing.assert_array_equal(copy.current_observer.estimate, moved)
    controller.reset(state)
    np.testing.assert_array_equal(observer.estimate, [0.05, 0.0])
    assert observer.updates == 0


def test_an_observer_without_a_model_is_bound_to_the_controller_vehicle():
    """What a scenario file does: the observer from options only, the path by name."""
    vehicle = twin_propeller()
    observer = CurrentObserver(time_constant=1.0)
    assert observer.model is None
    with pytest.raises(ValidationError, match="current_observer"):
        observer.update(0.0, np.zeros(6), None, None)
    result = simulate(vehicle.with_environment(current=CROSS), LINE, "C'", "hqp",
                      initial_state=[0, 0, 0, 1, 0, 0], duration=60.0, control_rate=20.0,
                      current_observer=observer)
    assert observer.dynamics is vehicle.dynamics
    np.testing.assert_allclose(observer.estimate, [0.0, 0.3], atol=1e-8)
    assert _steady_y1(result) < 1e-6
    other = twin_propeller().dynamics
    assert observer.bind(other) is observer.model and observer.dynamics is vehicle.dynamics


def test_bad_observer_input_is_refused():
    with pytest.raises(ValidationError, match="dynamics"):
        CurrentObserver(object())
    with pytest.raises(ValidationError, match="time_constant"):
        CurrentObserver(LapierreAUV(), time_constant=0.0)
    with pytest.raises(ValidationError, match="substeps"):
        CurrentObserver(LapierreAUV(), substeps=0)
    with pytest.raises(ValidationError, match="initial_current"):
        CurrentObserver(LapierreAUV(), initial_current=[0.1, math.nan])
    vehicle = seed_auv()
    with pytest.raises(ValidationError, match="current observer"):
        Controller(vehicle, LINE, current_observer=CurrentObserver()).to_iosystem()
    follower = PathFollower(LINE, vehicle.dynamics)  # not built on the observer's model
    with pytest.raises(ValidationError, match="current_observer.model"):
        Controller(vehicle, follower, current_observer=CurrentObserver(vehicle.dynamics))
