"""``pinv-clip``: the report's pseudo-inverse clipped to the bounds (what a naive user does).

Forces from :class:`~varact.allocation.pinv_zeta.PinvZeta` are clipped to the effective bounds
(saturation and rate limit); a force left inside its dead zone is moved to the nearest admissible
value (0 or the edge of the zone). A lost thruster (``d_i = 0``) is commanded exactly what the
constrained allocators command it: 0, or the admissible value nearest to 0 when its rate-limit
window excludes 0 (the pseudo-inverse of a near-singular matrix can give its zero column a
round-off command of thousands of newtons). Nothing is redistributed, so the tasks are generally
missed when a force saturates.
"""

from __future__ import annotations

from time import perf_counter

import numpy as np

from varact.allocation.base import Allocator
from varact.allocation.fallback import respect_dead_zones
from varact.allocation.pinv_zeta import PinvZeta
from varact.allocation.problem import AllocationProblem
from varact.allocation.result import AllocationResult

__all__ = ["PinvClip"]


class PinvClip(Allocator):
    """``pinv-zeta`` followed by clipping.

    Parameters
    ----------
    rank_tol
        Relative tolerance of the rank test (as for ``pinv-zeta``).
    """

    name = "pinv-clip"

    def __init__(self, *, rank_tol: float = 1e-9) -> None:
        super().__init__()
        self._pinv = PinvZeta(rank_tol=rank_tol)

    def solve(self, problem: AllocationProblem) -> AllocationResult:  # noqa: D102
        start = perf_counter()
        raw = self._pinv.solve(problem)
        forces = np.minimum(np.maximum(raw.forces, problem.lo), problem.hi)
        if problem.dead_zones.any():
            forces = respect_dead_zones(problem, forces)
        lost = problem.lost
        if lost.any():
            forces[lost] = problem.fixed_forces[lost]
        return AllocationResult(
            forces,
            problem,
            allocator=self.name,
            solve_time=perf_counter() - start,
            notes=raw.notes,
            info=raw.info,
        )
