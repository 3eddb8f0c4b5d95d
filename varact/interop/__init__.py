"""python-control interoperability: the plant and the controller as I/O systems.

- :func:`vehicle_iosystem` (also :meth:`varact.plant.Vehicle.to_iosystem`): the vehicle as a
  continuous-time :func:`control.nlsys`; :func:`sampled_plant` the same sampled with varact's
  actuator model and integrator.
- :func:`controller_iosystem`: the guidance-and-allocation controller as a discrete-time
  system at its control rate; :func:`closed_loop` interconnects the two and
  :func:`closed_loop_response` simulates the result with python-control.
- :func:`linearised_path_errors`: the closed loop linearised (``control.linearize``) about
  steady following of a line or circle, in error coordinates; :func:`closed_form_poles` and
  :func:`gains_from_specs` relate its poles to the law gains.
- :func:`sampled_data_error` and :func:`discrete_loop_poles`: what the control rate does,
  against the continuous-time law and through :func:`control.c2d`.
"""

from varact.interop.closed_loop import ClosedLoop, closed_loop, closed_loop_response
from varact.interop.controller import (
    SteppedController,
    continuous_controller_iosystem,
    controller_iosystem,
    law_controller,
)
from varact.interop.gains import (
    LawGains,
    closed_form_poles,
    gains_from_specs,
    second_order_gains,
)
from varact.interop.linearise import (
    ErrorModel,
    continuous_closed_loop,
    error_iosystem,
    linearised_path_errors,
)
from varact.interop.plant import DISTURBANCE_NAMES, sampled_plant, vehicle_iosystem
from varact.interop.sampling import continuous_response, discrete_loop_poles, sampled_data_error

__all__ = [
    "DISTURBANCE_NAMES",
    "ClosedLoop",
    "ErrorModel",
    "LawGains",
    "SteppedController",
    "closed_loop",
    "closed_form_poles",
    "closed_loop_response",
    "continuous_closed_loop",
    "continuous_response",
    "continuous_controller_iosystem",
    "controller_iosystem",
    "discrete_loop_poles",
    "error_iosystem",
    "gains_from_specs",
    "law_controller",
    "linearised_path_errors",
    "sampled_data_error",
    "sampled_plant",
    "second_order_gains",
    "vehicle_iosystem",
]
