"""The allocator interface and the guard every allocation goes through.

An allocator implements :meth:`Allocator.solve` (problem -> :class:`AllocationResult` or a force
array). Callers use :meth:`Allocator.allocate`, which adds what the framework guarantees for
every allocator, built-in or third-party:

- an exception inside ``solve`` (other than a :class:`~varact.errors.ValidationError` about
  the caller's own input) is caught;
- forces that are not a finite array of shape ``(n,)`` are rejected;
- in both cases the fallback chain (:mod:`varact.allocation.fallback`) produces the forces, the
  status is ``"fallback"``, the reason is in ``notes`` and ``info["error"]`` holds a
  :class:`~varact.errors.PluginError`, and :attr:`Allocator.stats` counts it. Nothing non-finite
  ever reaches the plant.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import Counter
from time import perf_counter
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from varact.allocation.fallback import fallback_forces
from varact.allocation.problem import AllocationProblem
from varact.allocation.result import AllocationResult, Status
from varact.errors import PluginError, ValidationError

__all__ = ["Allocator", "FunctionAllocator"]


class Allocator(ABC):
    """Base class of allocators.

    Subclasses set :attr:`name`, take their options as keyword arguments in ``__init__`` and
    implement :meth:`solve`. They may implement :meth:`build` to expose the QP they would solve.

    Attributes
    ----------
    name : str
        Registered name.
    respects_limits : bool
        True when the forces honour the bounds, rate limits and dead zones (every allocator
        except ``pinv-zeta``). The guard clips the forces of such an allocator to the effective
        bounds (a no-op for a correct one, it removes round-off).
    stats : collections.Counter
        ``calls``, ``fallbacks`` and ``errors`` counts.
    """

    name: ClassVar[str] = "custom"
    respects_limits: ClassVar[bool] = True

    def __init__(self) -> None:
        self.stats: Counter[str] = Counter()

    @abstractmethod
    def solve(self, problem: AllocationProblem) -> AllocationResult | ArrayLike:
        """Compute forces for ``problem`` (N); may return a result or just the forces."""

    def build(self, problem: AllocationProblem) -> Any:
        """Return the QP this allocator would solve (for inspection); None if it solves none."""
        return None

    def reset(self) -> None:
        """Forget warm-start state (call between unrelated problem sequences)."""
        return None

    def allocate(self, problem: AllocationProblem) -> AllocationResult:
        """Solve ``problem`` under the guard described in the module docstring."""
        if not isinstance(problem, AllocationProblem):
            raise ValidationError(
                "problem",
                "an AllocationProblem",
                type(problem).__name__,
                "Build one with AllocationProblem(...) or problem_from_tasks(...).",
            )
        start = perf_counter()
        self.stats["calls"] += 1
        try:
            out = self.solve(problem)
        except ValidationError:
            raise
        except Exception as exc:  # a broken allocator must not reach the plant
            return self._fallback(problem, start, f"{self.name} raised {type(exc).__name__}: {exc}")
        if isinstance(out, AllocationResult):
            result = out
            forces = result.forces
        else:
            try:
                forces = np.asarray(out, dtype=float)
            except (TypeError, ValueError):
                return self._fallback(problem, start, f"{self.name} returned {type(out).__name__}")
            result = None
        if forces.shape != (problem.n,):
            return self._fallback(
                problem,
                start,
                f"{self.name} returned forces of shape {forces.shape}, expected ({problem.n},)",
            )
        total = float(forces.sum())  # finite unless some force is not (or they overflow)
        if total - total != 0.0 and not np.isfinite(forces).all():
            return self._fallback(problem, start, f"{self.name} returned non-finite forces")
        if self.respects_limits:
            forces = np.minimum(np.maximum(forces, problem.lo), problem.hi)
        if result is None:
            elapsed = perf_counter() - start
            return AllocationResult(forces, problem, allocator=self.name, solve_time=elapsed)
        result.forces = forces
        if not result.allocator:
            result.allocator = self.name
        if result.status == Status.FALLBACK:
            self.stats["fallbacks"] += 1
        return result

    def _fallback(self, problem: AllocationProblem, start: float, reason: str) -> AllocationResult:
        self.stats["errors"] += 1
        self.stats["fallbacks"] += 1
        forces, which = fallback_forces(problem)
        error = PluginError(reason)
        return AllocationResult(
            forces,
            problem,
            status=Status.FALLBACK,
            allocator=self.name,
            solver="none",
            solve_time=perf_counter() - start,
            fallback=which,
            notes=(reason, f"forces from the fallback ({which})"),
            info={"error": error},
        )

    def __repr__(self) -> str:
        return f"<allocator {self.name!r}>"


class FunctionAllocator(Allocator):
    """Wrap a plain function ``problem -> forces`` (or an object with ``allocate``).

    This is how :func:`varact.allocation.register` accepts a third-party allocator that does
    not subclass :class:`Allocator`: the guard applies to it all the same.
    """

    def __init__(self, function: Any, name: str = "custom", respects_limits: bool = True):
        super().__init__()
        self._function = function
        self.name = name  # type: ignore[misc]
        self.respects_limits = respects_limits  # type: ignore[misc]

    def solve(self, problem: AllocationProblem) -> AllocationResult | ArrayLike:  # noqa: D102
        target = getattr(self._function, "allocate", self._function)
        out = target(problem)
        if isinstance(out, AllocationResult):
            return out
        return out
