"""Control allocation: from task rows on the forces to thruster forces.

An :class:`AllocationProblem` holds tasks ``G f ~ target`` by priority, force bounds, rate
limits, dead zones and an effort; it knows nothing about vehicles or paths.
:func:`problem_from_tasks` builds one from a guidance task stack and the plant's ``M``, bias and
``A``. Allocators are looked up by name::

    from varact import allocation
    allocation.available()  # ['hqp', 'pinv-clip', 'pinv-zeta', 'qp', 'redistributed', 'wls']
    qp = allocation.get("qp", solver="daqp")
    result = qp.allocate(problem)   # AllocationResult: forces, residuals, status, timings

Built-in allocators
-------------------
``pinv-zeta``  the source report's rank-switched pseudo-inverse (no limits), the reference;
``pinv-clip``  the same clipped to the bounds;
``redistributed``  redistributed pseudo-inverse (sequential desaturation);
``wls``  box-constrained weighted least squares, active set, warm-started;
``qp``  prioritised weighted QP (or hard path task), any QP backend, persistent solver objects;
``hqp``  strict priorities, level by level.

``qp``, ``hqp`` and ``wls`` handle dead zones exactly (branch and bound) and hold lost thrusters
(``d_i = 0``) at exactly zero. Third-party allocators register with :func:`register` or the
entry-point group ``varact.allocators`` (see ``docs/allocators.md``).
"""

from __future__ import annotations

from varact.allocation.backends import available_backends
from varact.allocation.base import Allocator, FunctionAllocator
from varact.allocation.builder import ProblemBuilder, problem_from_tasks, problem_from_vehicle
from varact.allocation.effort import efficiency_effort
from varact.allocation.formulation import QPData
from varact.allocation.hqp import HierarchicalQP
from varact.allocation.limits import ForceLimits
from varact.allocation.pinv_clip import PinvClip
from varact.allocation.pinv_zeta import PinvZeta
from varact.allocation.problem import AllocationProblem
from varact.allocation.qp import PrioritisedQP
from varact.allocation.redistributed import Redistributed
from varact.allocation.registry import ENTRY_POINT_GROUP, available, get, register, unregister
from varact.allocation.result import AllocationResult, Status
from varact.allocation.task import Task
from varact.allocation.wls import WeightedLeastSquares

__all__ = [
    "ENTRY_POINT_GROUP",
    "AllocationProblem",
    "AllocationResult",
    "Allocator",
    "ForceLimits",
    "FunctionAllocator",
    "HierarchicalQP",
    "PinvClip",
    "PinvZeta",
    "PrioritisedQP",
    "ProblemBuilder",
    "QPData",
    "Redistributed",
    "Status",
    "Task",
    "WeightedLeastSquares",
    "available",
    "available_backends",
    "efficiency_effort",
    "get",
    "problem_from_tasks",
    "problem_from_vehicle",
    "register",
    "unregister",
]

for _cls in (
    PinvZeta,
    PinvClip,
    Redistributed,
    WeightedLeastSquares,
    PrioritisedQP,
    HierarchicalQP,
):
    register(_cls.name, _cls, replace=True)
del _cls
