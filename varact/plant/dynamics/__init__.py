"""Planar dynamics models of the form ``M nu_dot + n(nu) = tau``."""

from varact.plant.dynamics.base import Dynamics
from varact.plant.dynamics.fossen import Fossen3DOF
from varact.plant.dynamics.known_current import KnownCurrentModel
from varact.plant.dynamics.lapierre_auv import LapierreAUV
from varact.plant.dynamics.rigid_body import RigidBody

__all__ = ["Dynamics", "Fossen3DOF", "KnownCurrentModel", "LapierreAUV", "RigidBody"]
