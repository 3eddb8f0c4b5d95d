"""PathFollower: the selector and both laws in one closed loop (exact allocation)."""

import math

import numpy as np
import pytest

from varact.guidance import Circle, FixedHeading, Line, PathFollower, wrap_angle
from varact.plant import RigidBody, Thruster, crab3, twin_propeller

from .exact_allocation import exact_priority_forces

allocate = exact_priority_forces


def run(follower, vehicle, state, t_end, efficiency=None, dt=0.01):
    follower.reset(state)
    stacks = []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        d = np.ones(vehicle.n_thrusters) if efficiency is None else efficiency(t)
        A = vehicle.geometry * d
        stack = follower.tasks(t, state, A, vehicle.lower, vehicle.upper)
        stacks.append(stack)
        forces = allocate(stack, vehicle.dynamics, A, state) if len(stack) else np.zeros(
            vehicle.n_thrusters)
        state = _rk4(vehicle.dynamics, A, state, forces, dt)
        follower.advance(state, dt)
    return state, stacks


def _rk4(dynamics, A, state, forces, dt):
    tau = A @ forces

    def f(z):
        x, y, theta, u, v, r = z
        c, s = math.cos(theta), math.sin(theta)
        return np.array([u * c - v * s, u * s + v * c, r,
                         *dynamics.accelerations(z, tau)])

    k1 = f(state)
    k2 = f(state + 0.5 * dt * k1)
    k3 = f(state + 0.5 * dt * k2)
    k4 = f(state + dt * k3)
    return state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_crab3_loses_a_thruster_and_keeps_following_the_circle():
    vehicle = crab3(f_max=50.0)
    follower = PathFollower(Circle((0, 0), 10.0), vehicle.dynamics, speed=1.0,
                            orientation=FixedHeading(0.5))

    def efficiency(t):
        return np.array([0.0 if t >= 20.0 else 1.0, 1.0, 1.0])

    state, stacks = run(follower, vehicle, np.array([12.0, -2.0, 0.0, 0.3, 0.0, 0.0]), 40.0,
                        efficiency)
    assert [(e.previous, e.new) for e in follower.events] == [
        (None, "C+orientation"), ("C+orientation", "C")]
    assert follower.events[1].time == pytest.approx(20.0)
    before = stacks[1999]
    assert before.names == ("speed", "course", "orientation")
    assert abs(before.errors.y1) < 1e-3 and abs(wrap_angle(before.info["theta_d"] - 0.5)) < 1e-2
    after = stacks[-1]
    assert after.names == ("speed", "course") and after.law == "C"
    assert abs(after.errors.y1) < 1e-3 and abs(after.errors.nu - 1.0) < 1e-3


def test_twin_propeller_uses_c_prime_and_converges():
    vehicle = twin_propeller()
    follower = PathFollower(Line((-20, 0), (400, 0)), vehicle.dynamics, speed=1.5)
    state, stacks = run(follower, vehicle, np.array([0.0, 6.0, 0.5, 0.5, 0.0, 0.0]), 40.0)
    assert [e.new for e in follower.events] == ["C'"]
    assert stacks[-1].law == "C'" and abs(stacks[-1].errors.y1) < 2e-2


def test_c_prime_unavailable_for_frictionless_body_uses_vectoring_then_safe_stop():
    thrusters = [Thruster.from_polar(1.0, b, -math.pi / 2, f_min=-2.0, f_max=2.0)
                 for b in (math.pi / 2, -math.pi / 2)]
    A = np.column_stack([t.column for t in thrusters])
    follower = PathFollower(Line((0, 0), (100, 0)), RigidBody(), speed=1.0)
    state = np.array([1.0, 2.0, 0.3, 1.0, 0.0, 0.0])
    stack = follower.tasks(0.0, state, A)
    assert stack.law == "vectoring" and stack.names == ("thrust", "heading")
    assert "preferential direction" in follower.last_reason
    assert "law vectoring" in follower.last_reason
    assert follower.events[-1].new == "vectoring"
    single = follower.tasks(0.1, state, A * [1.0, 0.0])
    assert single.law == "none" and "cannot be followed" in single.info["reason"]
    assert "T2 lost" in single.info["reason"]
    # the safe stop: slow down and hold the heading it had, never an empty stack
    assert single.names == ("slow-down", "hold-heading")
    assert single["slow-down"].target == pytest.approx([-0.5 * 1.0, 0.0])
    assert single.info["theta_d"] == pytest.approx(0.3)
    assert follower.tasks(0.2, state, A * 0.0).names == ()


def test_crab3_uniformly_weakened_keeps_law_c_and_the_circle():
    """Issue 10 item 1: every d_i = 0.3 (0.6 N each where 0.1 N is needed) keeps law C.

    On the original selector this run switched to C', then to "none", and ended 6.3 m off.
    """
    from varact.sim import simulate

    vehicle = crab3()
    result = simulate(vehicle, Circle((0, 0), 10.0), efficiency=[0.3, 0.3, 0.3],
                      initial_state=(10.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0), duration=30.0)
    laws = set(result.timeseries["law"])
    assert laws <= {"C", "C+orientation"}, laws
    y1 = np.abs(result.timeseries["y1"].to_numpy())
    assert np.isfinite(y1).all() and y1[-500:].max() < 1e-3
    assert result.timeseries["s"].iloc[-1] > 20.0  # the target went round


def test_vectored_rov_pair_only_started_off_the_line_converges():
    """Issue 12 reproducer: an antiparallel pair, no preferential direction, 2 m off a line.

    Built inline (the ``vectored_rov`` preset's numbers) so that it runs on the original code,
    where the follower entered "none" and the vehicle stayed 2 m off.
    """
    from varact.plant import Fossen3DOF, Vehicle
    from varact.sim import simulate

    corners = ((0.2, 0.1, 0.25 * math.pi), (0.2, -0.1, -0.25 * math.pi),
               (-0.2, 0.1, 0.75 * math.pi), (-0.2, -0.1, -0.75 * math.pi))
    thrusters = [Thruster(x, y, a, f_min=-40.0, f_max=40.0, rate_limit=200.0)
                 for x, y, a in corners]
    dynamics = Fossen3DOF(12.0, 0.3, added_mass=np.diag([6.0, 6.0, 0.2]),
                          linear_damping=np.diag([10.0, 10.0, 1.0]))
    vehicle = Vehicle(thrusters, dynamics, name="rov")
    result = simulate(vehicle, Line((0.0, 0.0), (400.0, 0.0)), efficiency=[1.0, 0.0, 0.0, 1.0],
                      initial_state=(0.0, 2.0, 0.0, 0.0, 0.0, 0.0), duration=30.0)
    y1 = result.timeseries["y1"].to_numpy()
    assert np.isfinite(y1).all() and abs(y1[-1]) < 1e-2
    assert result.timeseries["s"].iloc[-1] > 20.0
