"""The controller as one component: guidance, allocation problem and allocator per step.

>>> import numpy as np
>>> from varact.control import Controller
>>> from varact.guidance import Circle
>>> from varact.plant import crab3
>>> controller = Controller(crab3(), Circle((0, 0), 10), "qp", control_rate=100)
>>> out = controller.step(0.0, [0, -9, 0, 0.5, 0, 0], np.ones(3))
>>> out.law, out.status, out.forces.shape
('C', 'optimal', (3,))

See ``docs/own-loop.md`` for using it in your own loop.
"""

from varact.control.controller import Controller, as_allocator, as_follower
from varact.control.current_observer import CurrentEstimate, CurrentObserver
from varact.control.output import ControlOutput, StepTimings, TaskValues

__all__ = ["ControlOutput", "Controller", "CurrentEstimate", "CurrentObserver", "StepTimings",
           "TaskValues", "as_allocator", "as_follower"]
