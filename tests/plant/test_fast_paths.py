"""The plant's fast paths against the plain arithmetic they replace, on random inputs.

The closed loop integrates the plant on Python floats (``PlanarDerivative``, the float RK
steps, ``PlantStepper``), caches piecewise-constant efficiencies between events
(``VehicleEfficiency.shared_value``) and applies the actuator model thruster by thruster
(``ActuatorModel.thrust``). Each is compared here with the straightforward NumPy form: bit for
bit where the operations are the same, else to the round-off of the 3 x 3 products (which the
fast path sums left to right and NumPy's matrix product may sum otherwise).
"""

from __future__ import annotations

import math
import pickle
import zlib

import numpy as np
import pytest

from varact.plant import (
    ActuatorModel,
    CallableCurrent,
    CallableEfficiency,
    ConstantCurrent,
    ConstantEfficiency,
    Dynamics,
    Fossen3DOF,
    LapierreAUV,
    RampEfficiency,
    RigidBody,
    SequenceEfficiency,
    SinusoidalDisturbance,
    SpeedDependentEfficiency,
    StepEfficiency,
    Thruster,
    Vehicle,
    VehicleEfficiency,
    body_current,
    supply_vessel,
)
from varact.plant.integrators import (
    integrate,
    rk2_step,
    rk2_step_floats,
    rk4_step,
    rk4_step_floats,
)
from varact.plant.stepper import PlantStepper

FOSSEN = Fossen3DOF(50.0, 12.0, added_mass=[[5, 0, 0], [0, 40, 3], [0, 3, 9]],
                    linear_damping=[[20, 1, 0], [0.5, 30, 2], [0, 1, 8]],
                    quadratic_damping=[[4.0, 0, 0.3], [0, 9.0, 0], [0.2, 0, 2.0]], x_g=0.3)


class PlainModel(Dynamics):
    """A user's model with array methods only (the plant calls them as they are)."""

    def __init__(self):
        self._set_inertia(np.array([[3.0, 0.2, 0.0], [0.2, 5.0, 0.4], [0.0, 0.4, 2.0]]))
        self.added_mass_matrix = np.diag([0.5, 1.5, 0.3])

    def bias(self, state):
        u, v, r = np.asarray(state, dtype=float)[-3:]
        return np.array([2.0 * u * abs(u) - 3.0 * v * r, 4.0 * v + 3.0 * u * r, 0.7 * r * abs(r)])

    def bias_jacobian(self, state):  # pragma: no cover - not used here
        raise NotImplementedError

    def rigid_body_bias(self, nu):
        u, v, r = nu
        return np.array([-3.0 * v * r, 3.0 * u * r, 0.0])

    def fluid_bias(self, nu_r):
        u, v, r = nu_r
        return np.array([2.0 * u * abs(u), 4.0 * v, 0.7 * r * abs(r)])


class QuadraticSwayAUV(LapierreAUV):
    """A subclass that changes ``bias`` only: its parent's float twin must not be used."""

    def bias(self, state):
        return super().bias(state) + np.array([0.0, 50.0, 0.0]) * np.asarray(state)[-2] ** 2


MODELS = {
    "rigid": RigidBody(2.0, 3.0),
    "lapierre": LapierreAUV(),
    "lapierre-cross": LapierreAUV(cross_terms=True),
    "fossen": FOSSEN,
    "fossen-no-coriolis": Fossen3DOF(50.0, 12.0, added_mass=np.diag([5.0, 40.0, 9.0]),
                                     linear_damping=np.diag([20.0, 30.0, 8.0]),
                                     coriolis=False),
    "supply": supply_vessel().dynamics,
    "plain": PlainModel(),
    "subclass": QuadraticSwayAUV(),
}


def _swirl(t, x, y):
    return (0.3 * math.cos(0.1 * t) - 0.02 * y, 0.2 + 0.01 * x * math.sin(0.2 * t))


CURRENTS = {
    "none": None,
    "constant": ConstantCurrent.from_speed(0.6, 2.2),
    "swirl-differences": CallableCurrent(_swirl),
    "swirl-analytic": CallableCurrent(
        _swirl,
        time_derivative=lambda t, x, y: (-0.03 * math.sin(0.1 * t),
                                         0.002 * x * math.cos(0.2 * t)),
        gradient=lambda t, x, y: [[0.0, -0.02], [0.01 * math.sin(0.2 * t), 0.0]]),
}

DISTURBANCES = {
    "none": None,
    "body": SinusoidalDisturbance([[3.0, -2.0, 0.5], [1.0, 0.5, -0.2]], [0.1, 0.37],
                                  [[0.0, 1.0, 2.0], [0.5, 0.2, 0.1]]),
    "inertial": SinusoidalDisturbance.band_limited([2.0, 1.0, 0.3], 0.5, seed=4, components=8,
                                                   frame="inertial"),
}


def _vehicle(dynamics, current=None, disturbance=None, efficiency=None):
    thrusters = [Thruster.from_polar(1.0, b, -math.pi / 2, f_min=-50.0, f_max=50.0)
                 for b in (0.0, 2 * math.pi / 3, -2.5, 1.0)]
    return Vehicle(thrusters, dynamics, efficiency, current=current, disturbance=disturbance)


def plain_derivative(vehicle, t, state, forces):
    """The plant written out with arrays (the form the float path replaces)."""
    x, y, theta, u, v, r = state
    d = vehicle.efficiency(t, state)
    thrust = d * forces
    tau = vehicle.geometry @ thrust
    # the size of tau before its terms cancel (the round-off of a sum scales with its terms)
    magnitude = np.abs(vehicle.geometry) @ np.abs(thrust)
    if vehicle.disturbance is not None:
        wave = vehicle.disturbance.force(t, state)
        tau = tau + wave
        magnitude = magnitude + np.abs(wave)
    dynamics = vehicle.dynamics
    # the float bias twins sum their terms in their own order (equal to 1e-14 of the largest
    # component, test_float_bias_terms_equal_the_array_bias): every component may carry the
    # round-off of the largest
    if vehicle.current is None:
        bias = dynamics.bias(state)
        scale = magnitude + np.abs(bias).max()
    else:
        nu_c, nu_c_dot = body_current(vehicle.current, t, state)
        nu = state[3:]
        rigid, fluid = dynamics.rigid_body_bias(nu), dynamics.fluid_bias(nu - nu_c)
        added = dynamics.added_mass_matrix @ nu_c_dot
        bias = rigid + fluid - added
        scale = (magnitude + np.abs(rigid).max() + np.abs(fluid).max()
                 + np.abs(dynamics.added_mass_matrix) @ np.abs(nu_c_dot))
    nu_dot = dynamics.M_inv @ (tau - bias)
    c, s = math.cos(theta), math.sin(theta)
    expected = np.array([c * u - s * v, s * u + c * v, r, *nu_dot])
    return expected, np.abs(dynamics.M_inv) @ scale


def _random_states(rng, count):
    for _ in range(count):
        yield np.concatenate([rng.uniform(-30, 30, 2), rng.uniform(-4, 4, 1),
                              rng.uniform(-2, 2, 2), rng.uniform(-0.8, 0.8, 1)])


@pytest.mark.parametrize("disturbance", sorted(DISTURBANCES))
@pytest.mark.parametrize("current", sorted(CURRENTS))
@pytest.mark.parametrize("model", sorted(MODELS))
def test_the_float_derivative_is_the_array_arithmetic(model, current, disturbance):
    dynamics = MODELS[model]
    if CURRENTS[current] is not None and not dynamics.supports_current:  # pragma: no cover
        pytest.skip("the model cannot run in a current")
    efficiency = {1: RampEfficiency(3.0, 8.0, 1.0, 0.2), 3: StepEfficiency(5.0, 0.0)}
    vehicle = _vehicle(dynamics, CURRENTS[current], DISTURBANCES[disturbance], efficiency)
    # a seed of the case's name that every process draws alike (hash() of a str is salted)
    rng = np.random.default_rng(zlib.crc32(f"{model}/{current}/{disturbance}".encode()))
    for state in _random_states(rng, 25):
        t = float(rng.uniform(0.0, 10.0))
        forces = rng.uniform(-50.0, 50.0, vehicle.n_thrusters)
        expected, scale = plain_derivative(vehicle, t, state, forces)
        got = vehicle.derivative(t, state, forces)
        assert np.array_equal(got[:3], expected[:3])  # kinematics: the same operations
        assert np.all(np.abs(got[3:] - expected[3:]) <= 1e-13 * scale + 1e-300)
        if model in ("plain", "subclass") and current == "none" and disturbance == "none":
            assert np.array_equal(got, expected)  # array methods called as before


def test_the_float_derivative_is_bit_for_bit_with_diagonal_inertia():
    # diagonal M^-1: each acceleration is one product, whatever the summation order
    for dynamics in (RigidBody(2.0, 3.0), LapierreAUV(), LapierreAUV(cross_terms=True)):
        vehicle = _vehicle(dynamics)
        rng = np.random.default_rng(1)
        for state in _random_states(rng, 50):
            forces = rng.uniform(-50.0, 50.0, vehicle.n_thrusters)
            expected, _ = plain_derivative(vehicle, 1.0, state, forces)
            assert np.array_equal(vehicle.derivative(1.0, state, forces), expected)


@pytest.mark.parametrize("name", sorted(set(MODELS) - {"plain", "subclass"}))
def test_float_bias_terms_equal_the_array_bias(name):
    model = MODELS[name]
    rng = np.random.default_rng(5)
    for nu in rng.uniform(-2.0, 2.0, (30, 3)):
        u, v, r = nu.tolist()
        for floats, array in ((model.bias_terms, model.bias),
                              (model.rigid_body_bias_terms, model.rigid_body_bias),
                              (model.fluid_bias_terms, model.fluid_bias)):
            want = array(nu)
            np.testing.assert_allclose(floats(u, v, r), want, rtol=1e-14,
                                       atol=1e-14 * np.abs(want).max())


@pytest.mark.parametrize("name", ["fossen", "fossen-no-coriolis", "supply"])
def test_float_bias_jacobian_rows_are_the_array_jacobian_bit_for_bit(name):
    # the guidance's per-step path (laws C' and vectoring) reads these rows: the same
    # element-wise operations and the same two NumPy momenta give the same bits, zeros and
    # signed zeros included
    model = MODELS[name]
    copied = pickle.loads(pickle.dumps(model))  # its momentum rows become arrays of their own
    rng = np.random.default_rng(6)
    states = list(_random_states(rng, 300))
    states += [np.array([1.0, 2.0, 0.3, 0.0, -0.0, 0.0]),
               np.array([0.0, 0.0, 0.0, -0.0, 0.0, -0.0])]
    for k, state in enumerate(states):
        if k % 3 == 0:  # magnitudes far from 1
            state = state * np.exp(rng.uniform(-8.0, 8.0, 6))
        want = model.bias_jacobian(state)
        got = np.array(model.bias_jacobian_rows(state))
        assert got.tobytes() == want.tobytes()
        assert np.array(model.bias_jacobian_rows(state[3:])).tobytes() == want.tobytes()
        assert np.array(copied.bias_jacobian_rows(state)).tobytes() == want.tobytes()


def test_a_model_that_overrides_the_jacobian_alone_is_called_through_it():
    from varact.guidance._state import has_bias_jacobian_rows

    class StifferSway(Fossen3DOF):
        def bias_jacobian(self, state):
            return 2.0 * super().bias_jacobian(state)

    assert has_bias_jacobian_rows(FOSSEN)
    assert not has_bias_jacobian_rows(StifferSway(50.0, 12.0))


def test_the_float_rk_steps_are_the_array_steps_bit_for_bit():
    def rates(t, x):
        return np.array([x[1], -math.sin(x[0]) + 0.3 * math.cos(t), x[3] * x[2], -x[2],
                         t * x[5], -x[4] - x[0]])

    def float_rates(t, x):
        return tuple(rates(t, np.array(x)).tolist())

    rng = np.random.default_rng(2)
    for x in rng.normal(size=(30, 6)):
        t, h = float(rng.uniform(0, 5)), float(rng.uniform(1e-3, 0.2))
        assert np.array_equal(rk4_step_floats(float_rates, t, tuple(x.tolist()), h),
                              rk4_step(rates, t, x, h))
        assert np.array_equal(rk2_step_floats(float_rates, t, tuple(x.tolist()), h),
                              rk2_step(rates, t, x, h))


@pytest.mark.parametrize("method,substeps", [("rk4", 1), ("rk2", 1), ("rk4", 3), ("rk2", 4)])
@pytest.mark.parametrize("current", ["none", "constant", "swirl-analytic"])
def test_the_stepper_integrates_the_plain_derivative(method, substeps, current):
    # events inside and at the edges of control periods, a ramp, a speed-dependent thruster
    efficiency = {0: StepEfficiency(0.035, 0.0), 1: RampEfficiency(0.012, 0.047, 1.0, 0.3),
                  2: SpeedDependentEfficiency(3.0, 0.2, "ground"),
                  3: SequenceEfficiency([StepEfficiency(0.02, 0.5), StepEfficiency(0.05, 1.0)])}
    vehicle = _vehicle(FOSSEN, CURRENTS[current], DISTURBANCES["inertial"], efficiency)
    stepper = PlantStepper(vehicle, method, substeps)
    rng = np.random.default_rng(8)
    state = np.array([1.0, -2.0, 0.3, 0.8, -0.2, 0.1])
    plain_state = state.copy()
    dt = 0.01
    for k in range(8):
        t = k * dt
        thrust = rng.uniform(-50.0, 50.0, vehicle.n_thrusters)
        # the same derivative through integrate: bit for bit
        want = integrate(lambda time, x, f=thrust: vehicle.derivative(time, x, f), t, state,
                         dt, method=method, substeps=substeps)
        got = stepper.step(t, state, thrust, dt)
        assert np.array_equal(got, want)
        # the plain array derivative: to round-off
        plain_state = integrate(
            lambda time, x, f=thrust: plain_derivative(vehicle, time, x, f)[0], t, plain_state,
            dt, method=method, substeps=substeps)
        np.testing.assert_allclose(got, plain_state, rtol=1e-12, atol=1e-12)
        state = got


def test_the_adaptive_stepper_is_integrate():
    vehicle = _vehicle(FOSSEN, CURRENTS["constant"])
    state, thrust = np.array([0.0, 0.0, 0.2, 0.5, 0.1, 0.0]), np.full(4, 10.0)
    got = PlantStepper(vehicle, "adaptive").step(0.0, state, thrust, 0.05)
    want = integrate(lambda time, x: vehicle.derivative(time, x, thrust), 0.0, state, 0.05,
                     method="adaptive")
    assert np.array_equal(got, want)


SCHEDULES = {
    "constant": ConstantEfficiency(0.7),
    "step": StepEfficiency(2.0, 0.0),
    "step-back": StepEfficiency(3.5, 1.0, before=0.25),
    "ramp": RampEfficiency(1.0, 4.0, 0.9, 0.1),
    "sequence": SequenceEfficiency([ConstantEfficiency(0.8), StepEfficiency(1.5, 0.0),
                                    RampEfficiency(2.5, 3.0, 0.0, 1.0),
                                    StepEfficiency(4.0, 0.4)]),
    "sequence-step-first": SequenceEfficiency([StepEfficiency(1.0, 0.3),
                                               StepEfficiency(2.0, 0.6)]),
    "speed": SpeedDependentEfficiency(2.0, 0.1),
    "callable": CallableEfficiency(lambda t, state: 0.5 + 0.4 * math.sin(t)),
}


def _event_times():
    return [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]


@pytest.mark.parametrize("name", sorted(SCHEDULES))
def test_a_steady_interval_holds_one_value(name):
    schedule = SCHEDULES[name]
    rng = np.random.default_rng(3)
    times = list(rng.uniform(-1.0, 6.0, 60)) + _event_times()
    times += [math.nextafter(t, -math.inf) for t in _event_times()]
    for t in times:
        interval = schedule.steady_interval(t)
        if interval is None:
            continue
        start, end = interval
        assert start <= t < end
        value = schedule(t, np.zeros(6))
        inside = [start, math.nextafter(end, -math.inf)] + \
            list(rng.uniform(max(start, -10.0), min(end, 10.0), 10))
        for other in inside:
            if math.isfinite(other):
                assert schedule(other, np.zeros(6)) == value


def test_the_shared_value_is_the_evaluation_in_any_order():
    schedules = [SCHEDULES[name] for name in ("step", "ramp", "sequence", "step-back")]
    efficiency = VehicleEfficiency(len(schedules), schedules)
    rng = np.random.default_rng(4)
    times = list(rng.uniform(-1.0, 6.0, 200)) + _event_times() * 2
    times += [math.nextafter(t, s) for t in _event_times() for s in (-math.inf, math.inf)]
    rng.shuffle(times)
    for t in times:
        want = np.array([schedule(t, None) for schedule in schedules])
        got = efficiency.shared_value(t)
        assert np.array_equal(got, want) and not got.flags.writeable
        assert np.array_equal(efficiency(t), want) and efficiency(t).flags.writeable
        cached = efficiency.steady_value(t)
        assert cached is None or cached is got


def test_the_shared_value_reads_the_state_when_a_schedule_does():
    efficiency = VehicleEfficiency(3, [SCHEDULES["step"], SCHEDULES["speed"],
                                       SCHEDULES["callable"]])
    rng = np.random.default_rng(6)
    for state in _random_states(rng, 20):
        t = float(rng.uniform(0.0, 4.0))
        want = [SCHEDULES["step"](t), SCHEDULES["speed"](t, state), SCHEDULES["callable"](t)]
        assert efficiency.shared_value(t, state).tolist() == want
        assert efficiency.steady_value(t) is None


def test_the_actuator_thrust_is_apply_checked_bit_for_bit():
    rng = np.random.default_rng(9)
    thrusters = [Thruster.from_polar(1.0, 0.0, 1.0, f_min=-2.0, f_max=3.0, dead_zone=0.4,
                                     rate_limit=15.0),
                 Thruster.from_polar(1.0, 1.0, 1.0, f_min=-0.1, f_max=5.0, dead_zone=0.0),
                 Thruster.from_polar(1.0, 2.0, 1.0, f_min=-1.0, f_max=1.0, dead_zone=0.25,
                                     rate_limit=40.0),
                 Thruster.from_polar(1.0, 3.0, 1.0, f_min=-4.0, f_max=4.0, rate_limit=8.0)]
    model = ActuatorModel(thrusters)
    edges = np.array([-2.0, -0.4, 0.4, 3.0, 0.0, -0.1, 5.0, -1.0, -0.25, 0.25, 1.0, -4.0, 4.0])
    for dt in (0.01, 0.05):
        for _ in range(300):
            command = rng.uniform(-6.0, 6.0, 4)
            if rng.random() < 0.3:  # values exactly at limits and dead-zone edges
                command = rng.choice(edges, 4)
            previous = rng.uniform(-3.0, 3.0, 4) if rng.random() < 0.8 else \
                model.thrust(command, np.zeros(4), dt)
            want = model.apply_checked(command, previous, dt, np.ones(4)).thrust
            assert np.array_equal(model.thrust(command, previous, dt), want)
    plain = ActuatorModel([Thruster.from_polar(1.0, b, 1.0, f_min=-1.0, f_max=1.0)
                           for b in (0.0, 2.0)])  # no dead zones, no rate limits
    for command in rng.uniform(-2.0, 2.0, (50, 2)):
        want = plain.apply_checked(command, np.zeros(2), 0.01, np.ones(2)).thrust
        assert np.array_equal(plain.thrust(command, np.zeros(2), 0.01), want)


def test_a_pickled_vehicle_drops_its_caches_and_steps_the_same():
    import pickle

    vehicle = _vehicle(FOSSEN, CURRENTS["constant"], efficiency={0: StepEfficiency(0.5, 0.0)})
    state, thrust = np.array([0.0, 1.0, 0.2, 0.5, 0.1, 0.0]), np.full(4, 10.0)
    first = PlantStepper(vehicle, "rk4").step(0.0, state, thrust, 0.01)
    vehicle.actuator.thrust(thrust, np.zeros(4), 0.01)
    restored = pickle.loads(pickle.dumps(vehicle))
    assert restored._planar is None and restored.efficiency._steady[2] is None
    assert restored.actuator._constants == (0.0, ())
    assert np.array_equal(PlantStepper(restored, "rk4").step(0.0, state, thrust, 0.01), first)
    assert np.array_equal(restored.actuator.thrust(thrust, np.zeros(4), 0.01),
                          vehicle.actuator.thrust(thrust, np.zeros(4), 0.01))


class FlickeringStep(StepEfficiency):
    """A step whose value also changes before it (its own ``__call__``, inherited intervals)."""

    def __call__(self, t, state=None):
        return 0.5 if 0.3 <= t < 0.6 else super().__call__(t, state)


def test_a_subclass_changing_the_value_is_not_cached_on_its_parents_intervals():
    schedule = FlickeringStep(1.0, 0.0)
    efficiency = VehicleEfficiency(2, [schedule, StepEfficiency(2.0, 0.5)])
    for t in (0.0, 0.1, 0.35, 0.5, 0.7, 1.0, 1.5):
        assert efficiency.shared_value(t).tolist() == [schedule(t), 1.0 if t < 2.0 else 0.5]
