"""The plant and the controller as python-control I/O systems, and their closed loop."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from varact.guidance import AlongPath, Circle, Line, PathFollower
from varact.interop import (
    closed_loop,
    closed_loop_response,
    sampled_plant,
    vehicle_iosystem,
)
from varact.plant import StepEfficiency, VehicleEfficiency, crab3, seed_auv
from varact.sim import simulate

STATES = ["x", "y", "theta_m", "u", "v", "r"]


def test_vehicle_iosystem_is_labelled_continuous_and_is_the_vehicle_model():
    vehicle = seed_auv()
    system = vehicle.to_iosystem()
    assert isinstance(system, control.NonlinearIOSystem) and control.isctime(system)
    assert system.state_labels == STATES and system.output_labels == STATES
    assert system.input_labels == vehicle.thruster_names == ["T1", "T2", "T3"]
    assert "efficiency" in system.params
    rng = np.random.default_rng(3)
    for _ in range(5):
        state, forces = rng.normal(size=6), rng.normal(size=3) * 50
        np.testing.assert_allclose(system.dynamics(0.0, state, forces),
                                   vehicle.derivative(0.0, state, forces), rtol=1e-14)


def test_linearised_plant_at_rest_is_kinematics_and_inverse_inertia_times_actuation():
    """At rest the Jacobians are exact: d(pos)/d(vel) = R(theta), d(nu_dot)/df = M^-1 A' D."""
    vehicle = crab3(mass=2.0, inertia=0.5)
    d = np.array([0.0, 1.0, 0.5])
    theta = 0.3
    linear = control.linearize(vehicle.to_iosystem(), [1.0, 2.0, theta, 0, 0, 0],
                               np.zeros(3), params={"efficiency": d})
    c, s = math.cos(theta), math.sin(theta)
    expected_A = np.zeros((6, 6))
    expected_A[:3, 3:] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    np.testing.assert_allclose(linear.A, expected_A, atol=1e-9)
    expected_B = np.vstack([np.zeros((3, 3)), vehicle.dynamics.M_inv @ vehicle.geometry * d])
    np.testing.assert_allclose(linear.B, expected_B, atol=1e-9)
    assert np.all(linear.B[:, 0] == 0.0)  # the lost thruster does nothing


def test_disturbance_inputs_add_to_the_generalised_force():
    vehicle = seed_auv()
    system = vehicle_iosystem(vehicle, disturbance=True)
    assert system.input_labels[-3:] == ["X_d", "Y_d", "N_d"]
    state = np.array([0.0, 0.0, 0.2, 1.0, 0.1, 0.05])
    forces, tau = np.array([10.0, -5.0, 3.0]), np.array([4.0, -2.0, 1.0])
    nu_dot = vehicle.dynamics.M_inv @ (vehicle.geometry @ forces + tau
                                       - vehicle.dynamics.bias(state))
    np.testing.assert_allclose(system.dynamics(0.0, state, np.r_[forces, tau])[3:], nu_dot,
                               rtol=1e-12)


def test_sampled_plant_applies_the_rate_limit_against_the_previous_thrust():
    vehicle = crab3(rate_limit=20.0)
    dt = 0.01
    plant = sampled_plant(vehicle, dt)
    assert control.isdtime(plant) and plant.dt == dt
    after = plant.dynamics(0.0, np.zeros(9), [1.5, -1.0, 0.0])
    np.testing.assert_allclose(after[6:], [0.2, -0.2, 0.0])  # 20 N/s * 10 ms


def test_controller_to_iosystem_is_discrete_at_its_control_rate_and_steps_like_it():
    from varact.control import Controller

    vehicle = crab3()
    path = Circle((0.0, 0.0), 5.0)
    controller = Controller(vehicle, path, "qp", control_rate=40.0)
    system = controller.to_iosystem()
    assert control.isdtime(system) and system.dt == pytest.approx(0.025)
    assert system.input_labels == STATES + ["d_T1", "d_T2", "d_T3"]
    assert system.state_labels == ["s", "command_T1", "command_T2", "command_T3"]
    assert system.output_labels == ["T1", "T2", "T3"]
    state = np.array([0.0, -4.0, 0.0, 0.5, 0.0, 0.0])
    s0 = system.stepped.reset(state)
    u = np.r_[state, np.ones(3)]
    forces = system.output(0.0, np.r_[s0, np.zeros(3)], u)
    after = system.dynamics(0.0, np.r_[s0, np.zeros(3)], u)
    reference = Controller(vehicle, path, "qp", control_rate=40.0)
    reference.reset(state)
    out = reference.step(0.0, state, np.ones(3))
    np.testing.assert_allclose(forces, out.forces, atol=1e-12)
    np.testing.assert_allclose(after, np.r_[reference.s, out.forces], atol=1e-12)
    assert after[0] > s0  # the target moved on


def _crab3_with_loss():
    efficiency = VehicleEfficiency(3, {0: StepEfficiency(time=6.0, value=0.0)})
    return crab3().with_efficiency(efficiency)


CASES = {
    "crab3 circle, orientation, loses T1": (
        _crab3_with_loss, lambda vehicle: PathFollower(Circle((0.0, 0.0), 5.0), vehicle.dynamics,
                                                       orientation=AlongPath()),
        [0.0, -4.0, 0.0, 0.5, 0.0, 0.0]),
    "seed AUV line": (seed_auv, lambda vehicle: "auto", [-5.0, 2.0, 0.3, 1.0, 0.0, 0.0]),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_input_output_response_of_the_interconnection_agrees_with_simulate(case):
    make_vehicle, make_law, start = CASES[case]
    vehicle = make_vehicle()
    path = Line((0.0, 0.0), (300.0, 0.0)) if "line" in case else Circle((0.0, 0.0), 5.0)
    law = make_law(vehicle)
    reference = simulate(vehicle, path, law, "qp", initial_state=start, duration=12.0,
                         control_rate=50.0)
    loop = closed_loop(vehicle, path, make_law(vehicle), "qp", control_rate=50.0)
    assert control.isdtime(loop.system) and loop.dt == pytest.approx(0.02)
    response = closed_loop_response(loop, start, 12.0)
    states = reference.timeseries[STATES].to_numpy()
    error = np.abs(response.states[:6].T - states).max()
    print(f"{case}: max |state difference| = {error:.3g}")
    assert error < 1e-6
    commands = response.outputs[6:].T
    assert np.abs(commands - reference.commands()).max() < 1e-6
    if "loses" in case:
        assert list(dict.fromkeys(reference.timeseries["law"])) == ["C+orientation", "C"]
    moved = np.abs(states[-1] - states[0]).max()
    assert moved > 1.0  # the runs do something


def test_closed_loop_response_refuses_a_state_dependent_schedule():
    from varact.plant import supply_vessel

    vehicle = supply_vessel()
    loop = closed_loop(vehicle, Line((0.0, 0.0), (100.0, 0.0)), control_rate=10.0)
    with pytest.raises(ValueError, match="^vehicle.efficiency"):
        closed_loop_response(loop, np.zeros(6), 1.0)
