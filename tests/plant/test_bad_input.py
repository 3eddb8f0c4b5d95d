import math

import numpy as np
import pytest

from varact.errors import ValidationError
from varact.plant import (
    ActuatorModel,
    Fossen3DOF,
    LapierreAUV,
    RampEfficiency,
    RigidBody,
    StepEfficiency,
    Thruster,
    Vehicle,
    VehicleEfficiency,
    crab3,
    effective_actuation_matrix,
)


@pytest.mark.parametrize(
    ("kwargs", "name", "expected"),
    [
        ({"x": math.nan}, "x", "finite"),
        ({"angle": math.inf}, "angle", "finite"),
        ({"f_min": 1.0}, "f_min", "negative"),
        ({"f_min": -1.0, "f_max": -0.5}, "f_max", ">= 0"),
        ({"dead_zone": -0.1}, "dead_zone", ">= 0"),
        ({"dead_zone": 1.0}, "dead_zone", "min"),
        ({"dead_zone": 5.0, "f_max": 10.0}, "dead_zone", "min"),
        ({"rate_limit": 0.0}, "rate_limit", "> 0"),
        ({"rate_limit": math.nan}, "rate_limit", "finite"),
    ],
)
def test_thruster_rejects(kwargs, name, expected):
    arguments = {"x": 0.0, "y": 0.0, "angle": 0.0, "f_min": -1.0, "f_max": 2.0}
    arguments.update(kwargs)
    with pytest.raises(ValidationError) as info:
        Thruster(**arguments)
    message = str(info.value)
    assert name in message and expected in message and "found" in message
    assert isinstance(info.value, ValueError)


def test_f_min_not_below_f_max_names_both():
    with pytest.raises(ValueError, match=r"f_min.*negative"):
        Thruster(0, 0, 0, f_min=0.0, f_max=0.0)


@pytest.mark.parametrize("mass, inertia, name", [(-1.0, 1.0, "mass"), (1.0, 0.0, "inertia"),
                                                 (math.nan, 1.0, "mass")])
def test_rigid_body_rejects(mass, inertia, name):
    with pytest.raises(ValueError, match=name):
        RigidBody(mass, inertia)


def test_fossen_rejects_non_positive_definite_mass():
    with pytest.raises(ValueError, match="positive-definite") as info:
        Fossen3DOF(10.0, 1.0, added_mass=np.diag([0.0, -20.0, 0.0]))
    assert "eigenvalue" in str(info.value)


def test_fossen_rejects_wrong_shapes():
    with pytest.raises(ValueError, match=r"linear_damping.*shape \(3, 3\).*\(2, 2\)"):
        Fossen3DOF(10.0, 1.0, linear_damping=np.eye(2))


def test_lapierre_rejects_negative_effective_mass():
    with pytest.raises(ValueError, match="m_v"):
        LapierreAUV(mass=100.0, Y_vdot=200.0)


@pytest.mark.parametrize("d", [[1.2, 1, 1], [-0.1, 1, 1], [math.nan, 1, 1]])
def test_efficiency_out_of_range(d):
    with pytest.raises(ValueError, match="efficiency"):
        effective_actuation_matrix(crab3().geometry, d)


def test_efficiency_wrong_shape_gives_expected_and_found():
    with pytest.raises(ValueError, match=r"shape \(3,\).*shape \(2,\)"):
        effective_actuation_matrix(crab3().geometry, [1, 1])


@pytest.mark.parametrize("factory", [
    lambda: StepEfficiency(time=1.0, value=1.5),
    lambda: StepEfficiency(time=math.nan, value=0.5),
    lambda: RampEfficiency(t0=2.0, t1=1.0),
    lambda: VehicleEfficiency(3, {3: 0.5}),
    lambda: VehicleEfficiency(3, [1.0, 1.0]),
    lambda: VehicleEfficiency(0),
])
def test_efficiency_schedules_reject(factory):
    with pytest.raises(ValueError):
        factory()


def test_vehicle_rejects_bad_state_and_forces():
    vehicle = crab3()
    with pytest.raises(ValueError, match=r"state.*shape \(6,\)"):
        vehicle.step(0.0, np.zeros(5), np.zeros(3), 0.1)
    with pytest.raises(ValueError, match="state.*finite"):
        vehicle.step(0.0, [0, 0, 0, math.nan, 0, 0], np.zeros(3), 0.1)
    with pytest.raises(ValueError, match=r"forces.*shape \(3,\)"):
        vehicle.step(0.0, np.zeros(6), np.zeros(4), 0.1)
    with pytest.raises(ValueError, match="dt"):
        vehicle.step(0.0, np.zeros(6), np.zeros(3), -0.1)
    with pytest.raises(ValueError, match="method"):
        vehicle.step(0.0, np.zeros(6), np.zeros(3), 0.1, method="euler")


def test_vehicle_rejects_mismatched_efficiency_and_dynamics():
    thrusters = crab3().thrusters
    with pytest.raises(ValueError, match="efficiency"):
        Vehicle(thrusters, RigidBody(), VehicleEfficiency(2))
    with pytest.raises(ValueError, match="dynamics"):
        Vehicle(thrusters, "rigid")


def test_actuator_rejects_nan_command():
    with pytest.raises(ValueError, match="command"):
        ActuatorModel(crab3().thrusters).apply([0.0, math.nan, 0.0])


def test_callable_efficiency_result_is_checked():
    efficiency = VehicleEfficiency(3, {1: lambda t, state: 1.5})
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        efficiency(0.0, np.zeros(6))
