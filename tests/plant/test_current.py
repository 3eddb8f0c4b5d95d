"""Currents in the plant: Fossen's relative-velocity model, against physics and still water."""

import math

import numpy as np
import pytest

from varact.errors import ValidationError
from varact.plant import (
    CallableCurrent,
    ConstantCurrent,
    Dynamics,
    Fossen3DOF,
    LapierreAUV,
    RigidBody,
    Thruster,
    Vehicle,
    body_current,
    crab3,
    seed_auv,
    supply_vessel,
    twin_propeller,
)

FOSSEN_XG = Fossen3DOF(50.0, 12.0, added_mass=[[5, 0, 0], [0, 40, 3], [0, 3, 9]],
                       linear_damping=[[20, 0, 0], [0, 30, 2], [0, 1, 8]],
                       quadratic_damping=np.diag([4.0, 9.0, 2.0]), x_g=0.3)
FOSSEN_0 = Fossen3DOF(50.0, 12.0, added_mass=[[5, 0, 0], [0, 40, 3], [0, 3, 9]],
                      linear_damping=[[20, 0, 0], [0, 30, 2], [0, 1, 8]],
                      quadratic_damping=np.diag([4.0, 9.0, 2.0]))
MODELS = {
    "rigid": RigidBody(2.0, 3.0),
    "lapierre": LapierreAUV(),
    "lapierre-cross": LapierreAUV(cross_terms=True),
    "otter": twin_propeller().dynamics,
    "supply": supply_vessel().dynamics,
    "supply-linear": Fossen3DOF.supply_vessel(coriolis=False),
    "fossen-xg": FOSSEN_XG,
    "fossen": FOSSEN_0,
}
PRESETS = {"crab3": crab3, "seed_auv": seed_auv, "twin_propeller": twin_propeller,
           "supply_vessel": supply_vessel}


def _vehicle(dynamics, current=None):
    thrusters = [Thruster.from_polar(1.0, b, -math.pi / 2, f_min=-1e6, f_max=1e6)
                 for b in (0.0, 2 * math.pi / 3, -2.5)]
    return Vehicle(thrusters, dynamics, current=current)


def _states(rng, count):
    return [np.concatenate([rng.uniform(-50, 50, 2), rng.uniform(-math.pi, math.pi, 1),
                            rng.uniform(-2, 2, 2), rng.uniform(-0.5, 0.5, 1)])
            for _ in range(count)]


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_without_current_the_derivative_is_the_still_water_arithmetic(name):
    vehicle = PRESETS[name]()
    assert vehicle.current is None and vehicle.disturbance is None
    M_inv = vehicle.dynamics.M_inv
    # the plant sums its small products left to right, NumPy's matrix product may not: the
    # same value bit for bit where M^-1 is diagonal, else to the round-off of the sums
    diagonal = np.array_equal(M_inv, np.diag(np.diag(M_inv)))
    rng = np.random.default_rng(7)
    for state in _states(rng, 20):
        forces = rng.uniform(-1.0, 1.0, vehicle.n_thrusters) * vehicle.upper
        t = float(rng.uniform(0, 100))
        # the still-water plant, written out: R(theta) nu and M^-1 (A' diag(d) f - n(nu))
        tau = vehicle.geometry @ (vehicle.efficiency(t, state) * forces)
        bias = vehicle.dynamics.bias(state)
        nu_dot = M_inv @ (tau - bias)
        c, s = math.cos(state[2]), math.sin(state[2])
        expected = np.array([c * state[3] - s * state[4], s * state[3] + c * state[4],
                             state[5], *nu_dot])
        got = vehicle.derivative(t, state, forces)
        if diagonal:
            assert np.array_equal(got, expected)
        scale = np.abs(M_inv) @ (np.abs(tau) + np.abs(bias))
        assert np.array_equal(got[:3], expected[:3])
        assert np.all(np.abs(got[3:] - expected[3:]) <= 1e-13 * scale)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_fluid_and_rigid_parts_add_up_to_the_still_water_bias(name):
    model = MODELS[name]
    rng = np.random.default_rng(3)
    for state in _states(rng, 20):
        nu = state[3:]
        total = model.rigid_body_bias(nu) + model.fluid_bias(nu)
        np.testing.assert_allclose(total, model.bias(nu), rtol=1e-13,
                                   atol=1e-13 * np.abs(model.bias(nu)).max())
        # a zero current is still water, up to rounding of the split
        zero = _vehicle(model, ConstantCurrent([0.0, 0.0]))
        still = _vehicle(model)
        forces = rng.uniform(-100, 100, 3)
        np.testing.assert_allclose(zero.derivative(0.0, state, forces),
                                   still.derivative(0.0, state, forces), rtol=1e-12,
                                   atol=1e-12)


def test_a_frictionless_body_does_not_feel_the_current_at_all():
    still = crab3()
    drifting = still.with_environment(current=ConstantCurrent.from_speed(0.7, 1.1))
    rng = np.random.default_rng(11)
    for state in _states(rng, 20):
        forces = rng.uniform(-2, 2, 3)
        assert np.array_equal(drifting.derivative(1.0, state, forces),
                              still.derivative(1.0, state, forces))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_galilean_a_vehicle_drifting_with_the_current_feels_no_fluid_force(name):
    model = MODELS[name]
    current = ConstantCurrent.from_speed(0.3, 2.0)
    vehicle = _vehicle(model, current)
    for theta in (0.0, 0.4, -2.9):
        state = np.array([3.0, -4.0, theta, 0.0, 0.0, 0.0])
        state[3:] = body_current(current, 0.0, state)[0]  # nu = nu_c: zero relative velocity
        assert np.array_equal(model.fluid_bias(state[3:] - body_current(current, 0, state)[0]),
                              np.zeros(3))
        derivative = vehicle.derivative(0.0, state, np.zeros(3))
        # no damping and no acceleration (C_RB(nu) nu = (0, 0, m (u v - v u)) rounds to 1e-17)
        np.testing.assert_allclose(derivative[3:], np.zeros(3), rtol=0, atol=1e-15)
        np.testing.assert_allclose(derivative[:2], [0.3 * math.cos(2.0), 0.3 * math.sin(2.0)],
                                   rtol=1e-15, atol=1e-16)
        state = vehicle.step(0.0, state, np.zeros(3), 100.0, substeps=1000)
        np.testing.assert_allclose(state[:2], [3.0 + 30 * math.cos(2.0), -4.0 + 30 * math.sin(2.0)],
                                   atol=1e-12)


@pytest.mark.parametrize("name", ["fossen", "otter", "supply", "lapierre-cross", "rigid"])
def test_fossen_property_the_relative_form_holds_for_a_uniform_current(name):
    """With C_RB independent of the linear velocity (x_g = 0) and a constant current,
    ``M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r = tau`` exactly (Fossen 2011, Property 8.1)."""
    model = MODELS[name]
    current = ConstantCurrent([0.4, -0.25])
    vehicle = _vehicle(model, current)
    rng = np.random.default_rng(5)
    for state in _states(rng, 20):
        forces = rng.uniform(-200, 200, 3)
        nu_dot = vehicle.derivative(0.0, state, forces)[3:]
        nu_c, nu_c_dot = body_current(current, 0.0, state)
        tau = vehicle.geometry @ forces
        inertial = model.M @ (nu_dot - nu_c_dot)
        bias = model.bias(state[3:] - nu_c)
        scale = max(1.0, *np.abs(tau), *np.abs(inertial), *np.abs(bias))
        assert np.abs(inertial + bias - tau).max() < 1e-13 * scale


@pytest.mark.parametrize("name", ["fossen", "otter", "lapierre-cross"])
def test_galilean_motion_in_a_uniform_current_is_still_water_motion_carried_along(name):
    """Seen from the water, a run in a uniform current is the still-water run."""
    model = MODELS[name]
    velocity = np.array([0.5, 0.2])
    still, moving = _vehicle(model), _vehicle(model, ConstantCurrent(velocity))
    state_still = np.array([0.0, 0.0, 0.3, 1.0, 0.1, 0.05])
    state_moving = state_still.copy()
    state_moving[3:] += body_current(moving.current, 0.0, state_moving)[0]
    forces = np.array([30.0, -20.0, 10.0])
    dt, steps = 0.01, 1000
    for k in range(steps):
        state_still = still.step(k * dt, state_still, forces, dt)
        state_moving = moving.step(k * dt, state_moving, forces, dt)
    t = dt * steps
    np.testing.assert_allclose(state_moving[:2], state_still[:2] + velocity * t, atol=1e-8)
    assert state_moving[2] == pytest.approx(state_still[2], abs=1e-9)
    nu_c = body_current(moving.current, t, state_moving)[0]
    np.testing.assert_allclose(state_moving[3:] - nu_c, state_still[3:], atol=1e-9)


@pytest.mark.parametrize("head", [0.5, -0.5])
def test_surge_drag_acts_on_the_speed_through_the_water_closed_form(head):
    """At rest in a current along x: m_u u_r_dot = X_uu u_r |u_r|, u = V + u_r."""
    model = LapierreAUV()
    vehicle = _vehicle(model, ConstantCurrent([head, 0.0]))
    state = np.zeros(6)
    for k in range(100):
        state = vehicle.step(0.05 * k, state, np.zeros(3), 0.05, substeps=2)
    u_r0 = -head
    expected = head + u_r0 / (1 + abs(u_r0) * (-model.X_uu) * 5.0 / model.m_u)
    assert state[3] == pytest.approx(expected, rel=1e-9)
    assert state[4] == 0.0 and state[5] == 0.0


def test_steady_speed_over_ground_is_the_current_plus_the_still_water_speed():
    model = LapierreAUV()
    thruster = Thruster(0.0, 0.0, 0.0, f_min=-500, f_max=500)
    vehicle = Vehicle([thruster], model, current=[-0.3, 0.0])
    state = np.zeros(6)
    for k in range(800):
        state = vehicle.step(k, state, np.array([100.0]), 1.0)
    assert state[3] == pytest.approx(-0.3 + math.sqrt(100.0 / -model.X_uu), rel=1e-9)


@pytest.mark.parametrize("name", ["lapierre-cross", "fossen-xg", "supply"])
def test_relative_velocity_damping_against_finite_differences(name):
    """d(bias in current)/d nu_c = -(d fluid_bias / d nu) at nu_r, for a steady current."""
    model = MODELS[name]
    rng = np.random.default_rng(9)
    for state in _states(rng, 10):
        nu_c = np.array([*rng.uniform(-0.5, 0.5, 2), 0.0])
        zero = np.zeros(3)
        h = 1e-6
        numeric = np.column_stack([
            (model.bias_in_current(state, nu_c + h * e, zero)
             - model.bias_in_current(state, nu_c - h * e, zero)) / (2 * h) for e in np.eye(3)])
        nu_r = state[3:] - nu_c
        jacobian = model.bias_jacobian(nu_r) - _rigid_jacobian(model, nu_r)
        scale = max(1.0, np.abs(jacobian).max())
        np.testing.assert_allclose(numeric, -jacobian, atol=1e-6 * scale)


def _rigid_jacobian(model, nu):
    h = 1e-6
    return np.column_stack([(model.rigid_body_bias(nu + h * e) - model.rigid_body_bias(nu - h * e))
                            / (2 * h) for e in np.eye(3)])


def test_added_mass_reacts_to_a_time_varying_current():
    """Fossen: M_A nu_r_dot acts, so a current accelerating at a along x pulls M_A a."""
    model = LapierreAUV()
    a = 0.02
    current = CallableCurrent(lambda t, x, y: (0.1 + a * t, 0.0))
    vehicle = _vehicle(model, current)
    state = np.array([0.0, 0.0, 0.0, 0.1, 0.0, 0.0])  # moving with the water at t = 0
    nu_dot = vehicle.derivative(0.0, state, np.zeros(3))[3:]
    np.testing.assert_allclose(nu_dot, [-model.X_udot * a / model.m_u, 0.0, 0.0], rtol=1e-6)


def test_body_current_rate_is_the_time_derivative_along_the_motion():
    def field(t, x, y):
        return (0.3 * math.sin(0.2 * t) + 0.01 * y, 0.2 + 0.02 * x * math.cos(0.1 * t))

    def time_derivative(t, x, y):
        return (0.06 * math.cos(0.2 * t), -0.002 * x * math.sin(0.1 * t))

    def gradient(t, x, y):
        return [[0.0, 0.01], [0.02 * math.cos(0.1 * t), 0.0]]

    analytic = CallableCurrent(field, time_derivative, gradient)
    numeric = CallableCurrent(field)
    state = np.array([4.0, -3.0, 0.7, 1.2, -0.3, 0.25])
    c, s = math.cos(state[2]), math.sin(state[2])
    ground = np.array([c * state[3] - s * state[4], s * state[3] + c * state[4]])

    def along(t):  # the motion with constant ground velocity and yaw rate
        moved = state.copy()
        moved[:2] += ground * t
        moved[2] += state[5] * t
        return moved

    rate = body_current(analytic, 2.0, state)[1]
    h = 1e-5
    finite = (body_current(analytic, 2.0 + h, along(h))[0]
              - body_current(analytic, 2.0 - h, along(-h))[0]) / (2 * h)
    np.testing.assert_allclose(rate, finite, atol=1e-9)
    np.testing.assert_allclose(body_current(numeric, 2.0, state)[1], rate, atol=1e-8)


def test_current_input_is_checked():
    class Opaque(Dynamics):
        def __init__(self):
            self._set_inertia(np.eye(3))

        def bias(self, state):
            return np.zeros(3)

        def bias_jacobian(self, state):
            return np.zeros((3, 3))

    thrusters = [Thruster(0.0, 0.0, 0.0, -1.0, 1.0)]
    Vehicle(thrusters, Opaque())  # still water is fine
    with pytest.raises(ValidationError, match="current"):
        Vehicle(thrusters, Opaque(), current=[0.1, 0.0])
    with pytest.raises(ValidationError, match="velocity"):
        Vehicle(thrusters, RigidBody(), current=[0.1, math.nan])
    with pytest.raises(ValidationError, match="speed"):
        ConstantCurrent.from_speed(-1.0, 0.0)
    bad = _vehicle(LapierreAUV(), CallableCurrent(lambda t, x, y: (1.0, 2.0, 3.0)))
    with pytest.raises(ValidationError, match="V_c"):
        bad.derivative(0.0, np.zeros(6), np.zeros(3))
