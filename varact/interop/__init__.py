"""python-control interoperability: the plant and the controller as I/O systems.

- :func:`vehicle_iosystem` (also :meth:`varact.plant.Vehicle.to_iosystem`): the vehicle as a
  continuous-time :func:`control.nlsys`; :func:`sampled_plant` the same sampled with varact's
  actuator model and integrator.
- :func:`controller_iosystem`: the guidance-and-allocation controller as a discrete-time
  system at its control rate; :func:`closed_loop` interconnects the two and
  :func:`closed_loop_response` simulates the result with python-control.
"""

from varact.interop.closed_loop import ClosedLoop, closed_loop, closed_loop_response
from varact.interop.controller import (
    LawController,
    continuous_controller_iosystem,
    controller_iosystem,
)
from varact.interop.plant import DISTURBANCE_NAMES, sampled_plant, vehicle_iosystem

__all__ = [
    "DISTURBANCE_NAMES",
    "ClosedLoop",
    "LawController",
    "closed_loop",
    "closed_loop_response",
    "continuous_controller_iosystem",
    "controller_iosystem",
    "sampled_plant",
    "vehicle_iosystem",
]
