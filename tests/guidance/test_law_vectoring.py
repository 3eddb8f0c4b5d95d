"""The vectoring law: closed forms on a line and a circle, and the vectored ROV losing a pair.

Derivation and stability argument: docs/laws-vectoring.md.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from varact.guidance import ApproachAngle, Circle, Line, PathFollower, VirtualTarget
from varact.guidance.law_vectoring import LawVectoring
from varact.plant import vectored_rov

from .exact_allocation import exact_priority_forces

PAIR = np.array([1.0, 0.0, 0.0, 1.0])  # front-port and rear-starboard: the antiparallel pair


exact = exact_priority_forces


def closed_loop(law, vehicle, state, t_end, d=PAIR, dt=0.01):
    """RK4 with the forces held over each step; returns times, states, arc lengths, stacks."""
    A = vehicle.geometry * d
    s = law.target.start(state)
    times, states, arcs, stacks = [], [], [], []
    for k in range(int(round(t_end / dt))):
        stack = law.tasks(k * dt, state, s, A)
        tau = A @ exact(stack, vehicle.dynamics, A, state)
        times.append(k * dt)
        states.append(state)
        arcs.append(s)
        stacks.append(stack)
        s, _ = law.target.advance(state, s, dt, stack.errors.s_dot)

        def f(z, tau=tau):
            c, sn = math.cos(z[2]), math.sin(z[2])
            return np.array([z[3] * c - z[4] * sn, z[3] * sn + z[4] * c, z[5],
                             *vehicle.dynamics.accelerations(z, tau)])

        k1 = f(state)
        k2 = f(state + 0.5 * dt * k1)
        k3 = f(state + 0.5 * dt * k2)
        k4 = f(state + dt * k3)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(times), np.array(states), np.array(arcs), stacks


def aligned_start(law, x, y, speed):
    """A state moving at the wanted velocity with the force axis along the wanted force."""
    probe = np.array([x, y, 0.0, 0.0, 0.0, 0.0])
    s = law.target.start(probe)
    errors = law.target.errors(probe, s)
    chi = errors.theta_c + law.approach(errors.y1)
    vx, vy = speed * math.cos(chi), speed * math.sin(chi)
    state = np.array([x, y, 0.0, vx, vy, 0.0])  # heading 0: body = inertial velocity
    wanted = law.wanted_force(0.0, state, s)
    theta = math.atan2(wanted["F_y"], wanted["F_x"]) - law.forward_axis
    c, sn = math.cos(theta), math.sin(theta)
    state = np.array([x, y, theta, c * vx + sn * vy, -sn * vx + c * vy, 0.0])
    state[5] = law.tasks(0.0, state, s).info["theta_d_dot"]
    return state


def test_on_a_line_the_cross_track_error_follows_the_kinematic_closed_form():
    """Axis aligned and e_v = 0: p_ddot = a_d, so y1 obeys y1' = U sin(delta(y1)) exactly."""
    vehicle = vectored_rov()
    approach = ApproachAngle(theta_a=math.pi / 2, k_delta=0.5)
    law = LawVectoring(VirtualTarget(Line((-10.0, 0.0), (500.0, 0.0))), vehicle.dynamics,
                       math.pi / 4, speed=1.0, approach=approach)
    state = aligned_start(law, 0.0, 3.0, 1.0)
    times, states, _, stacks = closed_loop(law, vehicle, state, 15.0)
    y1 = np.array([stack.errors.y1 for stack in stacks])
    kinematic = solve_ivp(lambda t, z: [1.0 * math.sin(approach(z[0]))], (0.0, 15.0), [y1[0]],
                          t_eval=times, rtol=1e-10, atol=1e-12)
    assert np.abs(y1 - kinematic.y[0]).max() < 2e-2 * abs(y1[0])
    # the heading loop is driven only by what its feed-forward neglects (the third derivative
    # of the wanted course): a few degrees while the approach angle turns, then nothing
    heading_error = np.abs([stack.info["heading_error"] for stack in stacks])
    assert heading_error.max() < 0.1 and heading_error[times > 12.0].max() < 1e-3
    e_v = np.array([stack.info["e_v"] for stack in stacks])
    assert e_v.max() < 0.05
    # Lyapunov: V = (s1^2 + y1^2) / 2 has V_dot = -k_s s1^2 + nu y1 sin(psi) exactly, so
    # V_dot <= -k_s s1^2 + U y1 sin(delta) + |y1| e_v (docs/laws-vectoring.md): check it with
    # finite differences along the run, and the decrease it implies
    s1 = np.array([stack.errors.s1 for stack in stacks])
    V = 0.5 * (s1 ** 2 + y1 ** 2)
    delta = np.array([stack.info["delta"] for stack in stacks])
    bound = -law.target.k_s * s1 ** 2 + 1.0 * y1 * np.sin(delta) + np.abs(y1) * e_v
    V_dot = np.diff(V) / 0.01
    assert (V_dot <= 0.5 * (bound[1:] + bound[:-1]) + 1e-4).all()
    assert (bound[e_v < 1e-12] <= 1e-12).all()
    assert abs(y1[-1]) < 1e-3 and V[-1] < 1e-4 * V[0]


def test_velocity_error_decays_at_k_v():
    """From a start at rest with the axis aligned: |e_v| ~ |e_v(0)| exp(-k_v t) (cascade)."""
    vehicle = vectored_rov()
    k_v = 1.0
    law = LawVectoring(VirtualTarget(Line((-10.0, 0.0), (500.0, 0.0))), vehicle.dynamics,
                       math.pi / 4, speed=1.0, k_v=k_v)
    state = aligned_start(law, 0.0, 0.0, 1.0)
    state[3:5] *= 0.5  # half the wanted speed, on the path, axis along the wanted force
    law_state = law.tasks(0.0, state, law.target.start(state))
    state[2] += 0.0 * law_state.info["heading_error"]
    times, _, _, stacks = closed_loop(law, vehicle, state, 4.0)
    e_v = np.array([stack.info["e_v"] for stack in stacks])
    predicted = e_v[0] * np.exp(-k_v * times)
    assert np.abs(e_v - predicted).max() < 0.05 * e_v[0]


def test_on_a_circle_the_steady_state_is_exact():
    """Steady circle: the feed-forward is exact, the held command is a body force that turns with
    the body, so the equilibrium y1 = 0 is exact (docs/laws-vectoring.md, the band)."""
    vehicle = vectored_rov()
    radius, speed, dt = 10.0, 1.0, 0.01
    law = LawVectoring(VirtualTarget(Circle((0.0, 0.0), radius)), vehicle.dynamics,
                       math.pi / 4, speed=speed)
    state = np.array([radius + 2.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0])
    times, states, arcs, stacks = closed_loop(law, vehicle, state, 60.0, dt=dt)
    y1 = np.array([stack.errors.y1 for stack in stacks])
    steady = np.abs(y1[times > 40.0])
    assert steady.max() < 1e-8
    assert abs(y1[0]) > 1.0  # it started 2 m off
    assert np.isfinite(states).all()
    assert np.all(np.diff(arcs) > 0) and (arcs[-1] - arcs[0]) > 0.9 * speed * 60.0 - 5.0


@pytest.mark.slow
@pytest.mark.parametrize("path, start", [
    (Line((0.0, 0.0), (400.0, 0.0)), (0.0, 2.0, 0.0, 0.0, 0.0, 0.0)),
    (Circle((0.0, 0.0), 10.0), (12.0, 0.0, 1.5, 0.0, 0.0, 0.0)),
])
def test_vectored_rov_losing_a_pair_keeps_following(path, start):
    """Issue 12: down to the antiparallel pair at t = 10 s, the path is still followed.

    Band (docs/laws-vectoring.md): |y1| = eps |F_d| / ((m k_v + d) U theta_a k_delta) = 0.23 eps
    m on this circle for a relative thrust-task residual eps; the default weighted qp's effort
    trade-off gives eps ~ 1.2e-3 (2.7e-4 m measured). We allow eps up to 1 %: 2 mm after the
    transient.
    """
    from varact.plant.efficiency import StepEfficiency
    from varact.sim import simulate

    vehicle = vectored_rov()
    lost = {1: StepEfficiency(time=10.0, value=0.0), 2: StepEfficiency(time=10.0, value=0.0)}
    result = simulate(vehicle, path, efficiency=lost, initial_state=start, duration=60.0)
    frame = result.timeseries
    assert list(dict.fromkeys(frame["law"])) == ["C+orientation", "vectoring"] or \
        list(dict.fromkeys(frame["law"])) == ["C", "vectoring"]
    switch = next(e for e in result.events if e.kind == "law-switch")
    assert switch.time == pytest.approx(10.0)
    assert "T2 lost, T3 lost" in switch.description and "vectoring" in switch.description
    y1 = frame["y1"].to_numpy()
    assert np.isfinite(frame.select_dtypes("number").to_numpy()).all() or np.isfinite(y1).all()
    assert np.abs(y1[frame["t"] > 40.0]).max() < 2e-3
    s = frame["s"].to_numpy()
    assert s[-1] - s[1000] > 45.0  # the target kept advancing at about 1 m/s
    for i in range(4):
        thrust = frame[f"thrust_{i}"].to_numpy()
        command = frame[f"command_{i}"].to_numpy()
        assert np.all(thrust <= vehicle.upper[i] + 1e-9) and np.all(thrust >= vehicle.lower[i]
                                                                     - 1e-9)
        assert np.abs(np.diff(command)).max() <= vehicle.rate_limits[i] * result.dt + 1e-9


def test_follower_chooses_vectoring_for_the_pair():
    vehicle = vectored_rov()
    follower = PathFollower(Line((0.0, 0.0), (400.0, 0.0)), vehicle.dynamics,
                            thruster_names=vehicle.thruster_names)
    stack = follower.tasks(0.0, np.zeros(6), vehicle.geometry * PAIR, vehicle.lower,
                           vehicle.upper)
    assert stack.law == "vectoring" and follower.mode == "vectoring"
    assert follower.last_reason.startswith("front-starboard lost, rear-port lost: the "
                                           "remaining thrusters push along one direction")
    assert "preferential direction" in follower.last_reason
