"""The plant: thrusters, efficiencies, the actuator model, dynamics and vehicles.

State vector order everywhere: ``[x, y, theta_m, u, v, r]`` (m, m, rad, m/s, m/s, rad/s).
"""

from varact.plant.actuation import (
    actuation_matrix,
    check_efficiency,
    effective_actuation_matrix,
)
from varact.plant.actuator import ActuatorModel, ActuatorOutput
from varact.plant.current import CallableCurrent, ConstantCurrent, CurrentField, body_current
from varact.plant.disturbance import Disturbance, SinusoidalDisturbance, StateNoise
from varact.plant.dynamics import (
    Dynamics,
    Fossen3DOF,
    KnownCurrentModel,
    LapierreAUV,
    RigidBody,
)
from varact.plant.efficiency import (
    CallableEfficiency,
    ConstantEfficiency,
    EfficiencyEvent,
    EfficiencySchedule,
    RampEfficiency,
    SequenceEfficiency,
    SpeedDependentEfficiency,
    StepEfficiency,
    VehicleEfficiency,
)
from varact.plant.presets import (
    PRESETS,
    crab3,
    seed_auv,
    supply_vessel,
    twin_propeller,
    vectored_rov,
)
from varact.plant.thruster import Thruster
from varact.plant.vehicle import STATE_NAMES, Vehicle

__all__ = [
    "PRESETS",
    "STATE_NAMES",
    "ActuatorModel",
    "ActuatorOutput",
    "CallableCurrent",
    "CallableEfficiency",
    "ConstantCurrent",
    "ConstantEfficiency",
    "CurrentField",
    "Disturbance",
    "Dynamics",
    "EfficiencyEvent",
    "EfficiencySchedule",
    "Fossen3DOF",
    "KnownCurrentModel",
    "LapierreAUV",
    "RampEfficiency",
    "SequenceEfficiency",
    "RigidBody",
    "SinusoidalDisturbance",
    "SpeedDependentEfficiency",
    "StateNoise",
    "StepEfficiency",
    "Thruster",
    "Vehicle",
    "VehicleEfficiency",
    "actuation_matrix",
    "body_current",
    "check_efficiency",
    "crab3",
    "effective_actuation_matrix",
    "seed_auv",
    "supply_vessel",
    "twin_propeller",
    "vectored_rov",
]
