import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from varact.plant import (
    Fossen3DOF,
    LapierreAUV,
    RigidBody,
    Vehicle,
    crab3,
    seed_auv,
    supply_vessel,
    twin_propeller,
)

MODELS = {
    "rigid": RigidBody(2.0, 3.0),
    "lapierre": LapierreAUV(),
    "lapierre-cross": LapierreAUV(cross_terms=True),
    "otter": twin_propeller().dynamics,
    "supply": supply_vessel().dynamics,
    "fossen-xg": Fossen3DOF(50.0, 12.0, added_mass=[[5, 0, 0], [0, 40, 3], [0, 3, 9]],
                            linear_damping=[[20, 0, 0], [0, 30, 2], [0, 1, 8]],
                            quadratic_damping=np.diag([4.0, 9.0, 2.0]), x_g=0.3),
}

velocities = st.tuples(*[st.floats(-3.0, 3.0)] * 3).filter(
    lambda nu: min(abs(nu[0]), abs(nu[1]), abs(nu[2])) > 1e-3)  # |x| is not smooth at 0


@pytest.mark.parametrize("name", sorted(MODELS))
@settings(max_examples=25, deadline=None)
@given(nu=velocities)
def test_bias_jacobian_matches_finite_differences(name, nu):
    model = MODELS[name]
    nu = np.array(nu)
    h = 1e-6
    numeric = np.column_stack([
        (model.bias(nu + h * e) - model.bias(nu - h * e)) / (2 * h) for e in np.eye(3)
    ])
    scale = max(1.0, np.abs(numeric).max())
    np.testing.assert_allclose(model.bias_jacobian(nu), numeric, atol=1e-6 * scale)


def _inertial_velocity(state):
    c, s = math.cos(state[2]), math.sin(state[2])
    return np.array([c * state[3] - s * state[4], s * state[3] + c * state[4]])


def _integrate(vehicle, state, forces, dt, steps, method="rk4"):
    for k in range(steps):
        state = vehicle.step(k * dt, state, forces, dt, method=method)
    return state


def test_free_rigid_body_conserves_inertial_velocity_yaw_rate_and_energy():
    vehicle = crab3(mass=2.0, inertia=0.5)
    state0 = np.array([1.0, -2.0, 0.3, 0.8, -0.4, 0.7])
    state = _integrate(vehicle, state0, np.zeros(3), 0.01, 10_000)  # 100 s
    np.testing.assert_allclose(_inertial_velocity(state), _inertial_velocity(state0),
                               atol=1e-9)
    assert state[5] == pytest.approx(state0[5], abs=1e-12)
    # the body-frame velocity rotated by -r t (it is not conserved itself)
    assert abs(state[3] - state0[3]) > 0.1
    energy = lambda s: 0.5 * 2.0 * (s[3] ** 2 + s[4] ** 2) + 0.5 * 0.5 * s[5] ** 2  # noqa: E731
    assert energy(state) == pytest.approx(energy(state0), rel=1e-10)
    # straight-line motion of the centre of mass
    expected_position = state0[:2] + 100.0 * _inertial_velocity(state0)
    np.testing.assert_allclose(state[:2], expected_position, atol=1e-8)


@pytest.mark.parametrize(("method", "order"), [("rk4", 4), ("rk2", 2)])
def test_integration_order(method, order):
    vehicle = seed_auv()
    state0 = np.array([0.0, 0.0, 0.0, 1.0, 0.2, 0.1])
    forces = np.array([30.0, -20.0, 10.0])
    reference = vehicle.step(0.0, state0, forces, 4.0, method="adaptive")
    errors = []
    for steps in (10, 20, 40):
        dt = 4.0 / steps
        state = _integrate(vehicle, state0, forces, dt, steps, method=method)
        errors.append(np.abs(state - reference).max())
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    for ratio in ratios:
        assert ratio == pytest.approx(2**order, rel=0.25), (errors, ratios)


def test_substeps_equal_explicit_steps():
    vehicle = seed_auv()
    state0 = np.array([0.0, 0.0, 0.0, 1.0, 0.2, 0.1])
    forces = np.array([30.0, -20.0, 10.0])
    one = vehicle.step(0.0, state0, forces, 0.4, substeps=4)
    four = _integrate(vehicle, state0, forces, 0.1, 4)
    np.testing.assert_allclose(one, four, atol=1e-14)


@pytest.mark.parametrize("u0", [1.5, -1.5])
def test_auv_decelerates_without_thrust_ahead_and_astern(u0):
    vehicle = seed_auv()
    state = np.array([0.0, 0.0, 0.0, u0, 0.0, 0.0])
    speeds = [abs(u0)]
    for k in range(50):
        state = vehicle.step(0.1 * k, state, np.zeros(3), 0.1)
        speeds.append(abs(state[3]))
        assert np.sign(state[3]) == np.sign(u0)  # drag never reverses the motion
    assert all(b < a for a, b in zip(speeds, speeds[1:], strict=False))
    # closed form of m u_dot = X_uu u|u|: u(t) = u0 / (1 + |u0| (-X_uu) t / m_u)
    model = vehicle.dynamics
    expected = u0 / (1 + abs(u0) * (-model.X_uu) * 5.0 / model.m_u)
    assert state[3] == pytest.approx(expected, rel=1e-8)


@pytest.mark.parametrize("surge_force", [10.0, 100.0, 350.0])
def test_auv_steady_speed_matches_closed_form(surge_force):
    model = LapierreAUV()
    # a single thruster pushing along x through the origin
    from varact.plant import Thruster

    vehicle = Vehicle([Thruster(0, 0, 0, f_min=-1e4, f_max=1e4)], model)
    state = np.zeros(6)
    for k in range(4000):  # 1200 s: the slowest time constant is about 130 s
        state = vehicle.step(0.3 * k, state, [surge_force], 0.3)
    assert state[3] == pytest.approx(math.sqrt(surge_force / -model.X_uu), rel=1e-6)
    assert abs(state[4]) < 1e-12 and abs(state[5]) < 1e-12


def _fossen_like_lapierre(auv: LapierreAUV, coriolis: bool) -> Fossen3DOF:
    # X_vv v^2 = X_vv v|v| for v >= 0
    quadratic = np.array([[-auv.X_uu, -auv.X_vv, 0], [0, -auv.Y_vv, 0], [0, -auv.N_vv, 0]])
    return Fossen3DOF(auv.mass, auv.inertia,
                      added_mass=-np.diag([auv.X_udot, auv.Y_vdot, auv.N_rdot]),
                      quadratic_damping=quadratic, coriolis=coriolis)


@settings(max_examples=40, deadline=None)
@given(speed=st.floats(-3, 3), sway=st.floats(0, 2), yaw=st.floats(-1, 1),
       tau=st.tuples(*[st.floats(-500, 500)] * 3))
def test_fossen_reproduces_lapierre_where_models_coincide(speed, sway, yaw, tau):
    auv = LapierreAUV()
    fossen = _fossen_like_lapierre(auv, coriolis=False)
    # pure surge, pure positive sway and pure yaw: the terms of both models are the same
    for nu in ([speed, 0, 0], [0, sway, 0], [0, 0, yaw]):
        np.testing.assert_allclose(fossen.accelerations(nu, tau), auv.accelerations(nu, tau),
                                   rtol=1e-12, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(nu=st.tuples(st.floats(-3, 3), st.floats(-2, 2), st.floats(-1, 1)),
       tau=st.tuples(*[st.floats(-500, 500)] * 3))
def test_fossen_coriolis_equals_lapierre_cross_terms(nu, tau):
    # With Y_r = X_udot the paper's m_ur equals m_u, and without the speed-product damping
    # terms the AUV with its cross terms is exactly Fossen's model with Coriolis.
    auv = LapierreAUV(Y_r=-142.0, Y_v=0.0, N_v=0.0, N_r=0.0, X_vv=0.0, cross_terms=True)
    fossen = _fossen_like_lapierre(auv, coriolis=True)
    nu = np.array(nu)
    # N_vv v|v| sits in column v of the quadratic matrix: same for every sign of v
    np.testing.assert_allclose(fossen.accelerations(nu, tau), auv.accelerations(nu, tau),
                               rtol=1e-10, atol=1e-12)


def test_supply_vessel_inertia_is_published_bis_matrix():
    M = supply_vessel().dynamics.M
    m, length = 6.0e6, 76.2
    assert M[0, 0] / m == pytest.approx(1.1274)
    assert M[1, 1] / m == pytest.approx(1.8902)
    assert M[1, 2] / (m * length) == pytest.approx(-0.0744)
    assert M[2, 2] / (m * length**2) == pytest.approx(0.1278)


def test_preferential_direction_flags():
    assert LapierreAUV().has_preferential_direction
    assert LapierreAUV().m_ur / LapierreAUV().m_v == pytest.approx(0.4556, abs=1e-4)
    assert not RigidBody().has_preferential_direction
    assert twin_propeller().dynamics.has_preferential_direction


def test_adaptive_matches_rk4_on_smooth_trajectory():
    vehicle = twin_propeller()
    state0 = np.array([0, 0, 0, 1.0, 0.1, 0.2])
    forces = np.array([60.0, 40.0])
    adaptive = vehicle.step(0.0, state0, forces, 2.0, method="adaptive")
    rk4 = _integrate(vehicle, state0, forces, 0.01, 200)
    np.testing.assert_allclose(adaptive, rk4, atol=1e-8)
