"""Law C' (forward and turn): the preferential-direction factor, beta_dd, closed loop."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from varact.errors import LawUnavailableError
from varact.guidance import (
    ApproachAngle,
    LawCPrime,
    Line,
    VirtualTarget,
    preferential_direction_factor,
    seed_test_curve,
    wrap_angle,
)
from varact.plant import Fossen3DOF, LapierreAUV, RigidBody, twin_propeller

# two colinear thrusters along body x, 0.5 m either side: columns [1, 0, -+0.5]
A_TWIN = np.array([[1.0, 1.0], [0.0, 0.0], [0.5, -0.5]])


@settings(max_examples=40, deadline=None)
@given(beta=st.floats(-3.1, 3.1), speed=st.floats(0.1, 3.0), r=st.floats(-1, 1))
def test_factor_is_the_papers_for_lapierre_auv(beta, speed, r):
    auv = LapierreAUV()
    state = np.array([0.0, 0.0, 0.0, speed * math.cos(beta), speed * math.sin(beta), r])
    expected = 1.0 - auv.m_ur / auv.m_v * math.cos(beta) ** 2
    assert preferential_direction_factor(auv, 0.0, state) == pytest.approx(expected, rel=1e-12)


def test_factor_of_a_symmetric_rigid_body_is_sin_squared():
    body = RigidBody(2.0, 3.0)
    for alpha in (0.0, 0.7, -2.0):
        for slip in (0.0, 0.3, 1.2):
            beta = alpha + slip
            state = np.array([0, 0, 0, math.cos(beta), math.sin(beta), 0.4])
            assert preferential_direction_factor(body, alpha, state) == pytest.approx(
                math.sin(slip) ** 2, abs=1e-12)


def test_models_without_preferential_direction_are_rejected():
    target = VirtualTarget(Line((0, 0), (100, 0)))
    with pytest.raises(LawUnavailableError, match="preferential direction"):
        LawCPrime(target, RigidBody())
    heavy_yaw_coupling = LapierreAUV(Y_r=-2000.0)  # m_ur = 4234 > m_v = 3949
    with pytest.raises(LawUnavailableError, match="m_ur/m_v = 1.07"):
        LawCPrime(target, heavy_yaw_coupling)
    with pytest.raises(LawUnavailableError, match="couples"):
        LawCPrime(target, Fossen3DOF(100.0, 50.0, x_g=0.3))
    assert isinstance(LawCPrime(target, LapierreAUV()), LawCPrime)
    assert isinstance(LawCPrime(target, twin_propeller().dynamics), LawCPrime)


def simulate(dynamics, law, A, state0, t_end, times=None):
    """Closed loop with forces solving both C' tasks exactly (2 colinear thrusters)."""
    M_inv = np.asarray(dynamics.M_inv)

    def forces(t, state, s):
        stack = law.tasks(t, state, s)
        S = np.vstack([task.S for task in stack])
        target = np.concatenate([task.target for task in stack])
        G = S @ M_inv @ A
        g = -S @ M_inv @ dynamics.bias(state)
        return np.linalg.solve(G, target - g), stack

    def rhs(t, z):
        state, s = z[:6], z[6]
        f, stack = forces(t, state, s)
        nu_dot = M_inv @ (A @ f - dynamics.bias(state))
        x, y, theta, u, v, r = state
        c, sn = math.cos(theta), math.sin(theta)
        return [u * c - v * sn, u * sn + v * c, r, *nu_dot, stack.errors.s_dot]

    s0 = law.target.start(state0)
    solution = solve_ivp(rhs, (0.0, t_end), [*state0, s0], method="DOP853", rtol=1e-11,
                         atol=1e-11, t_eval=times, dense_output=True)
    assert solution.success
    return solution


def test_auv_closed_loop_course_error_obeys_second_order_law():
    auv = LapierreAUV()
    line = Line((-20.0, 0.0), (400.0, 0.0))
    law = LawCPrime(VirtualTarget(line, k_s=1.0), auv, forward_axis=0.0, speed=1.0, k_u=2.0,
                    k1=2.0, k0=1.0, approach=ApproachAngle(math.pi / 2, 1.0))
    state0 = np.array([-5.0, 10.0, 0.0, 0.5, 0.0, 0.0])  # the seed's X0
    times = np.linspace(0.0, 40.0, 401)
    solution = simulate(auv, law, A_TWIN, state0, 40.0, times)
    first = law.tasks(0.0, state0, solution.y[6, 0])
    e0 = first.info["delta"] - first.errors.psi
    de0 = first.info["delta_dot"] - first.info["psi_dot"]
    expected = (e0 + (de0 + e0) * times) * np.exp(-times)  # k1 = 2, k0 = 1: double root -1
    gaps = []
    for z in solution.y.T:
        stack = law.tasks(0.0, z[:6], z[6])
        gaps.append(wrap_angle(stack.info["delta"] - stack.errors.psi))
    assert np.abs(np.array(gaps) - expected).max() < 1e-3
    final = law.tasks(40.0, solution.y[:6, -1], solution.y[6, -1])
    assert abs(final.errors.y1) < 1e-2 and abs(final.errors.s1) < 1e-2
    u_rho = solution.y[3]
    assert np.abs(u_rho[-50:] - 1.0).max() < 1e-3


@pytest.mark.parametrize("path", [Line((-20.0, 0.0), (400.0, 0.0)), seed_test_curve()],
                         ids=["line", "lissajous"])
def test_beta_dd_against_finite_differences(path):
    auv = LapierreAUV()
    law = LawCPrime(VirtualTarget(path), auv, speed=1.0)
    start = path.evaluate(5.0)
    state0 = np.array([start.x - 2.0, start.y + 3.0, start.heading + 0.3, 0.8, 0.1, 0.05])
    solution = simulate(auv, law, A_TWIN, state0, 20.0)

    def beta(t):
        z = solution.sol(t)
        return math.atan2(z[4], z[3])

    h = 1e-3
    for t in np.linspace(1.0, 19.0, 10):
        z = solution.sol(t)
        stack = law.tasks(t, z[:6], z[6])
        rate = (beta(t + h) - beta(t - h)) / (2 * h)
        accel = (beta(t + h) - 2 * beta(t) + beta(t - h)) / h**2
        assert stack.info["beta_dot"] == pytest.approx(rate, abs=1e-6)
        assert stack.info["beta_ddot"] == pytest.approx(accel, abs=1e-4)
        delta = [law.tasks(t + k * h, solution.sol(t + k * h)[:6],
                           solution.sol(t + k * h)[6]).info["delta"] for k in (-1, 0, 1)]
        assert stack.info["delta_dot"] == pytest.approx((delta[2] - delta[0]) / (2 * h),
                                                        abs=1e-6)
        assert stack.info["delta_ddot"] == pytest.approx(
            (delta[2] - 2 * delta[1] + delta[0]) / h**2, abs=1e-4)


def test_twin_propeller_closed_loop_converges():
    vehicle = twin_propeller()
    dynamics = vehicle.dynamics
    law = LawCPrime(VirtualTarget(Line((-20.0, 0.0), (400.0, 0.0))), dynamics, speed=1.5)
    state0 = np.array([0.0, 6.0, 0.5, 0.5, 0.0, 0.0])
    solution = simulate(dynamics, law, vehicle.geometry, state0, 40.0)
    final = law.tasks(40.0, solution.y[:6, -1], solution.y[6, -1])
    assert abs(final.errors.y1) < 1e-2
    assert final.law == "C'"
    assert final.names == ("speed", "course")
    assert final["speed"].S == pytest.approx(np.array([[1.0, 0.0, 0.0]]))


def test_low_speed_fallback_is_finite_and_rotated_axis():
    auv = LapierreAUV()
    law = LawCPrime(VirtualTarget(Line((0, 0), (100, 0))), auv, forward_axis=math.pi / 2)
    stack = law.tasks(0.0, np.array([5.0, 3.0, 0.0, 0.0, 0.0, 0.0]), 5.0)
    assert stack.info["low_speed"]
    assert np.isfinite(stack["course"].target).all()
    assert stack["speed"].S == pytest.approx(np.array([[0.0, 1.0, 0.0]]), abs=1e-15)


@pytest.mark.parametrize("kwargs", [dict(k_u=-1.0), dict(k1=0.0), dict(k0=-1.0),
                                    dict(forward_axis=float("nan"))])
def test_bad_gains_raise(kwargs):
    with pytest.raises(ValueError):
        LawCPrime(VirtualTarget(Line((0, 0), (10, 0))), LapierreAUV(), **kwargs)


def _twin_with_bow_thruster(d_bow):
    """The twin propeller plus a sideways bow thruster at x = 0.8 m, efficiency ``d_bow``."""
    from varact.plant import Thruster, Vehicle

    twin = twin_propeller()
    bow = Thruster(0.8, 0.0, math.pi / 2, f_min=-50.0, f_max=50.0, rate_limit=200.0,
                   name="bow")
    vehicle = Vehicle([*twin.thrusters, bow], twin.dynamics, name="twin+bow")
    return vehicle, vehicle.geometry * np.array([1.0, 1.0, d_bow])


@pytest.mark.parametrize("allocator", ["hqp", "qp-hard", "qp"])
def test_weak_off_axis_thruster_pushes_no_lateral_force_under_c_prime(allocator):
    """Issue 10 item 4: C' entered with a weak bow thruster: the no-lateral-force row holds."""
    from varact import allocation
    from varact.allocation import problem_from_tasks
    from varact.guidance import PathFollower

    vehicle, A = _twin_with_bow_thruster(0.04)
    follower = PathFollower(Line((-20.0, 0.0), (400.0, 0.0)), vehicle.dynamics, speed=1.5,
                            unified=False)  # the switched law C' itself
    state = np.array([0.0, 0.3, -0.1, 1.4, 0.02, 0.0])  # near the path: nothing saturates
    stack = follower.tasks(0.0, state, A, vehicle.lower, vehicle.upper)
    assert stack.law == "C'"
    problem = problem_from_tasks(stack, vehicle.dynamics.M, vehicle.dynamics.bias(state), A,
                                 vehicle.lower, vehicle.upper)
    if allocator == "qp-hard":
        result = allocation.get("qp", path="hard").allocate(problem)
    else:
        result = allocation.get(allocator).allocate(problem)
    tau = A @ result.forces
    # forward axis 0: the lateral force is tau[1]; without the row the allocators use the bow
    # thruster's moment arm for the yaw task and push sideways
    tolerance = 1e-6 if allocator != "qp" else 1e-3
    assert abs(tau[1]) <= tolerance * np.abs(tau).max(), result.forces
    # the path rows are still delivered (nothing saturates here; weighted qp trades a little
    # of them against its effort, issue 10 item 2)
    accelerations = vehicle.dynamics.M_inv @ (tau - vehicle.dynamics.bias(state))
    for name in ("speed", "course"):
        assert stack[name].residual(accelerations) == pytest.approx(
            0.0, abs=1e-4 if allocator != "qp" else 5e-3)
    assert "lateral" in stack.names and stack["lateral"].priority == 0
    assert "T3 at 4.8 % of the strongest" in follower.last_reason


def test_no_lateral_row_when_the_thrusters_are_exactly_colinear():
    vehicle = twin_propeller()
    law = LawCPrime(VirtualTarget(Line((0.0, 0.0), (100.0, 0.0))), vehicle.dynamics, speed=1.5)
    state = np.array([0.0, 3.0, 0.6, 1.2, 0.2, 0.1])
    assert law.tasks(0.0, state, 0.0, vehicle.geometry).names == ("speed", "course")


def _twin_in_units(length):
    """The twin propeller with lengths in units of ``1 / length`` m (100: centimetres)."""
    from varact.plant import Thruster

    mass, inertia = 80.0, 80.0 * 0.5 ** 2 * length ** 2
    added = np.diag([8.0, 120.0, 1.7 * inertia])
    total = np.diag([mass, mass, inertia]) + added
    dynamics = Fossen3DOF(mass, inertia, added_mass=added,
                          linear_damping=np.diag([77.5, total[1, 1], total[2, 2]]),
                          quadratic_damping=np.diag([0.0, 0.0, 10.0 * length ** 2]))
    force = length  # 1 N = length kg (unit)/s^2
    thrusters = [Thruster(0.0, y * length, 0.0, f_min=-67.0 * force, f_max=120.0 * force)
                 for y in (-0.395, 0.395)]
    A = np.column_stack([t.column for t in thrusters])
    lower = np.array([t.f_min for t in thrusters])
    upper = np.array([t.f_max for t in thrusters])
    return dynamics, A, lower, upper


@pytest.mark.parametrize("allocator", ["hqp", "qp"])
def test_c_prime_trade_off_under_saturation_does_not_depend_on_units(allocator):
    """Issue 10 item 4: the same saturated C' problem in metres and in centimetres."""
    from varact import allocation
    from varact.allocation import problem_from_tasks

    forces = {}
    for length in (1.0, 100.0):
        dynamics, A, lower, upper = _twin_in_units(length)
        d = np.array([0.15, 0.15])  # cannot hold 1.5 m/s and turn hard at the same time
        from varact.guidance import PathFollower

        follower = PathFollower(Line((-20.0 * length, 0.0), (400.0 * length, 0.0)), dynamics,
                                speed=1.5 * length, approach=ApproachAngle(k_delta=1.0 / length),
                                law="C'", law_c_prime_options={"min_speed": 0.05 * length})
        state = np.array([0.0, 4.0 * length, 0.9, 0.6 * length, 0.1 * length, 0.0])
        stack = follower.tasks(0.0, state, A * d)
        problem = problem_from_tasks(stack, dynamics.M, dynamics.bias(state), A * d, lower,
                                     upper, efficiency=d)
        result = allocation.get(allocator).allocate(problem)
        forces[length] = result.forces / length
    # saturated: some thruster at a bound, so speed and course really trade
    at_bound = np.isclose(forces[1.0], 120.0) | np.isclose(forces[1.0], -67.0)
    assert at_bound.any(), forces[1.0]
    assert forces[100.0] == pytest.approx(forces[1.0], rel=1e-4, abs=1e-3)


def test_twin_with_weak_bow_thruster_follows_the_line_under_c_prime():
    """Closed loop: C' with the hard lateral row converges as the plain twin propeller does."""
    from varact.guidance import PathFollower
    from varact.sim import simulate

    vehicle, _ = _twin_with_bow_thruster(1.0)
    follower = PathFollower(Line((-20.0, 0.0), (400.0, 0.0)), vehicle.dynamics,
                            unified=False)  # the switched law C' itself
    result = simulate(vehicle, follower, allocator="hqp",
                      efficiency=[1.0, 1.0, 0.04], initial_state=(0.0, 4.0, 0.5, 1.0, 0.0, 0.0),
                      duration=40.0)
    frame = result.timeseries
    assert set(frame["law"]) == {"C'"}
    lateral = np.abs(frame["thrust_2"].to_numpy() * 0.04)  # the bow's force, N
    assert lateral.max() < 1e-6
    assert abs(frame["y1"].iloc[-1]) < 2e-2 and np.isfinite(frame["y1"]).all()
