"""The fixed-structure hot path of ``qp`` (weighted) and ``hqp``: one QP, preallocated buffers.

In a control loop nearly every allocation is the same kind of problem: no dead zone, no L1
effort, an exact backend, and (for ``hqp``) every priority level attainable, so that one QP
decides. For that case this module does what the general machinery
(:class:`~varact.allocation.constrained.ConstrainedAllocator`,
:func:`~varact.allocation.formulation.build_qp`, the solution check, the guard of
:meth:`~varact.allocation.Allocator.allocate`) would do, with the same floating-point
operations in the same order (so the forces are the same to the last bit), but

- into buffers kept per problem :attr:`~varact.allocation.AllocationProblem.structure` (the
  row factors, the effort's top-level rows and the QP arrays are computed or allocated once);
- with the persistent DAQP model updated directly
  (:meth:`~varact.allocation.backends.DaqpBackend.solve_stacked`);
- checking the returned point with an absolute bound test, stricter than the general relative
  one (:data:`~varact.allocation.solution_check.FEASIBILITY_TOL` times ``1 + |bound|``); only a
  point that fails it gets the general check. A point outside its bounds is never clipped into
  place: it goes to the general path, which rejects it and asks the second opinion;
- skipping the guard's clip where it cannot change a bit: for a point strictly inside its
  scaled bounds (``lo_x < x < hi_x``, the problem's quotients ``lo / scale_x``), the forces
  ``x * scale_x`` lie within ``[lo, hi]`` already (see :func:`allocate_weighted`);
- with the Python overhead cut down for the small problems of a control loop: ``qp``'s path
  written out in one function, no ``__array_function__`` dispatch, the scalar operands of the
  in-place products in a 0-d buffer, the result's fields set directly. The floating-point
  operations, the numpy/BLAS calls and their memory layouts are those of the general path
  (:mod:`varact.allocation.fused` repeats them for the controller, bit for bit).

Anything else goes to the general path with what the backend answered: the general path builds
the same QP, takes that answer as the backend's (it does not solve it again, so the solver's
warm start stays what the general path alone would leave) and handles it as always
(infeasibility, solver failure, rejection and the second opinion, level by level for ``hqp``,
fallback).
"""

from __future__ import annotations

from dataclasses import fields
from time import perf_counter
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.allocation.formulation import EFFORT_FLOOR, priority_row_factors
from varact.allocation.problem import AllocationProblem
from varact.allocation.result import AllocationResult, Status
from varact.allocation.solution_check import FEASIBILITY_TOL, violation

__all__ = ["BandedPlan", "WeightedPlan", "allocate_banded", "allocate_weighted"]

Array = NDArray[np.float64]

#: Above this many checked values the point is checked with numpy rather than in Python.
_PYTHON_CHECK = 32

_add, _divide, _multiply = np.add, np.divide, np.multiply
#: ``np.dot`` without its ``__array_function__`` dispatch (the same C function: the same BLAS
#: calls; every operand here is an ndarray)
_dot = getattr(np.dot, "_implementation", np.dot)
_maximum, _minimum, _subtract = np.maximum, np.minimum, np.subtract
_array, _negative, _sqrt, _tolist = np.array, np.negative, np.sqrt, np.ndarray.tolist
#: ``np.copyto`` without its dispatch (as ``_dot``)
_copyto = getattr(np.copyto, "_implementation", np.copyto)
_OPTIMAL = Status.OPTIMAL
_new = object.__new__

#: The fields of :class:`AllocationResult` in their order, which the hot path of ``qp`` sets
#: itself (the dataclass ``__init__`` without its call) while they are these and nothing runs
#: after them (no ``__post_init__``); otherwise it calls the constructor.
_RESULT_FIELDS = ("forces", "problem", "status", "allocator", "solver", "build_time",
                  "solve_time", "infeasible_tasks", "fallback", "notes", "info")
_SET_FIELDS = (tuple(f.name for f in fields(AllocationResult)) == _RESULT_FIELDS
               and not hasattr(AllocationResult, "__post_init__"))


def _uniform(plan: Any, weights: Array) -> bool:
    """True when every effort weight is 1 (remembered for the last weight array seen)."""
    if weights is not plan.weights:
        plan.weights = weights
        plan.uniform = weights.tolist() == plan.ones
    return plan.uniform


class WeightedPlan:
    """Buffers and constants of ``qp``'s weighted QP for one problem structure.

    Parameters
    ----------
    problem
        A problem of the structure.
    gamma, effort
        The allocator's level ratio and relative effort.
    """

    __slots__ = ("Gw", "GwT", "H", "K", "curvature", "diag", "effort_diag", "g", "no_rows",
                 "ones", "rho", "rho_top", "scalar", "scale", "top", "uniform", "weights",
                 "whole_top")

    def __init__(self, problem: AllocationProblem, gamma: float, effort: float) -> None:
        m, nx = problem.Gs.shape
        factors = priority_row_factors(problem, gamma)
        top = problem.level_rows[0]
        # the factor of each entry's row, in the shape of Gs (a same-shape product is about twice
        # as fast as a broadcast one; the products are the same)
        self.rho = np.ascontiguousarray(np.broadcast_to(factors[:, None], (m, nx)))
        self.rho_top = factors[top].copy()
        self.top = top
        self.whole_top = top.start == 0 and top.stop == m
        self.scale = float(factors.max()) + effort
        # the products go to BLAS, whose summation order follows the memory layout: the
        # buffers take the layout the general path's temporaries would have (the layout of
        # Gs is part of the structure)
        Gs = problem.Gs
        self.Gw = np.empty_like(Gs)
        #: H (first rows) and the linear term (last row) in one buffer, scaled by one product
        self.K = np.empty((nx + 1, nx))
        self.H, self.g = self.K[:nx], self.K[nx]
        self.diag = self.H.reshape(-1)[:: nx + 1]
        self.curvature = np.empty(nx)
        self.effort_diag = np.empty(nx)
        self.no_rows = np.zeros((0, nx))
        self.weights: Array | None = None  # the effort weights last seen, and whether all 1
        self.uniform = False
        self.ones = [1.0] * nx
        self.GwT = self.Gw.T
        #: a 0-d buffer for the scalar operand of an in-place product (see allocate_weighted)
        self.scalar = np.empty(())


class BandedPlan:
    """Buffers and constants of ``hqp``'s optimistic QP (every level a band) for one structure.

    Parameters
    ----------
    problem
        A problem of the structure.
    effort
        The allocator's relative effort.
    """

    __slots__ = ("C", "H", "bl", "bl_c", "bl_x", "bu", "bu_c", "bu_x", "curvature",
                 "diag", "h", "norms", "norms_col", "ones", "scalar", "scale", "top", "uniform",
                 "w_top", "weights", "whole_top")

    def __init__(self, problem: AllocationProblem, effort: float) -> None:
        m, nx = problem.Gs.shape
        top = problem.level_rows[0]
        # the final stage has no row factor: the effort scale uses the priority-1 row weights
        self.w_top = problem.row_weights[top] * 1.0
        self.top = top
        self.whole_top = top.start == 0 and top.stop == m
        self.scale = 0.0 + effort
        self.norms = np.empty(m)
        self.norms_col = self.norms[:, None]
        self.C = np.empty((m, nx))
        self.bu = np.empty(nx + m)
        self.bl = np.empty(nx + m)
        self.bu_x, self.bu_c = self.bu[:nx], self.bu[nx:]
        self.bl_x, self.bl_c = self.bl[:nx], self.bl[nx:]
        self.H = np.zeros((nx, nx))
        self.diag = self.H.reshape(-1)[:: nx + 1]
        self.h = np.zeros(nx)
        self.curvature = np.empty(nx)
        self.weights: Array | None = None  # the effort weights last seen, and whether all 1
        self.uniform = False
        self.ones = [1.0] * nx
        #: a 0-d buffer for the scalar operand of an in-place operation (see allocate_weighted)
        self.scalar = np.empty(())


def _plan_of(allocator: Any, structure: tuple, kind: type, *arguments: Any) -> Any:
    """The allocator's plan of ``structure`` (``kind(*arguments)`` the first time), now its last.

    The lookup past the identity test with the last structure that both kernels make first.
    """
    plan = allocator._plans.get(structure)
    if plan is None:
        plan = allocator._plans[structure] = kind(*arguments)
    allocator._last_plan = (structure, plan)
    return plan


def _solve(backend: Any, H: Array, h: Array, C: Array, bu: Array, bl: Array, nx: int):
    """``(x, status, iterations)`` from an exact backend (DAQP's persistent model directly)."""
    stacked = getattr(backend, "solve_stacked", None)
    if stacked is not None:
        return stacked(H, h, C, bu, bl)
    solution = backend.solve(H, h, bl[:nx], bu[:nx], C, bl[nx:], bu[nx:])
    return solution.x, solution.status, solution.iterations


def _effort_scale(problem: AllocationProblem, plan: Any, weights: Array) -> float:
    """:func:`~varact.allocation.formulation.effort_curvature` into the plan's buffers.

    The squared rows come from the problem (:attr:`AllocationProblem.squares`, the same
    values as the general path's ``rows * rows``).
    """
    return effort_scale(problem._squares, problem.h_ref, plan, weights)


def effort_scale(squares: Array, h_ref: float, plan: Any, weights: Array) -> float:
    """The effort curvature ``h_1`` from the squared rows (see :func:`_effort_scale`).

    The product is the general path's (``factors @ (rows * rows)``, BLAS): summed in Python
    it differs in the last bit for some problems, and with the small relative effort one bit
    of ``H`` can move the forces of an over-actuated problem far more than round-off.
    """
    curvature = plan.curvature
    _dot(weights, squares if plan.whole_top else squares[plan.top], curvature)
    values = curvature.tolist()
    largest = max(values)
    if not largest > 0:
        return h_ref
    return max(min(values), EFFORT_FLOOR * largest)


def _finish(allocator: Any, problem: AllocationProblem, x: Array | None, status: str,
            bl: Array, bu: Array, C: Array, started: float, solving: float) -> Any:
    """The guarded result for the backend's answer ``x``, else that answer (not taken).

    ``x`` is taken when it is finite and within the bounds ``bl <= x <= bu`` and the bands
    ``bl <= C x <= bu`` (stacked after them) as the general check says: first an absolute test
    (violation <= FEASIBILITY_TOL, stricter than the general relative one), the general
    :func:`~varact.allocation.solution_check.violation` only if that fails. The forces are
    then what the general path returns: unscaled, and clipped to the effective bounds by the
    guard of :meth:`~varact.allocation.Allocator.allocate` (round-off only).
    """
    if x is None or status != "optimal":
        return allocator.backend, x, status, -1
    nx = x.shape[0]
    if nx == problem.n and not C.shape[0] and nx <= _PYTHON_CHECK:
        forces = _checked_forces(x, bl, bu, problem)
        if forces is None:
            return allocator.backend, x, status, -1
        return _result(allocator, problem, forces, started, solving)
    checked = inside = False
    if nx + C.shape[0] <= _PYTHON_CHECK:
        # NaN fails every comparison; an infinite value passes only an infinite bound, and
        # then makes the forces non-finite (refused below)
        values = x.tolist()
        if C.shape[0]:
            values += _dot(C, x).tolist()
        tol = FEASIBILITY_TOL
        lows, highs = bl.tolist(), bu.tolist()
        inside = True  # every x strictly inside its bounds (see allocate_weighted)
        for value, low, high in zip(values[:nx], lows, highs):  # noqa: B905 (x: nx values)
            if not low < value < high:
                inside = False
                if not low - tol <= value <= high + tol:
                    break
        else:
            for value, low, high in zip(values[nx:], lows[nx:], highs[nx:], strict=True):
                if not low - tol <= value <= high + tol:
                    break
            else:
                checked = True
    if not checked and violation(x, bl[:nx], bu[:nx], C, bl[nx:], bu[nx:]) > FEASIBILITY_TOL:
        return allocator.backend, x, status, -1
    if nx == problem.n:
        forces = x * problem.scale_x
    else:
        forces = problem.fixed_forces.copy()
        forces[problem.free] = x * problem.scale_x
    total = sum(forces.tolist())
    if total - total != 0.0:  # not finite (or overflow): the general path refuses it
        return allocator.backend, x, status, -1
    if not (inside and checked and nx == problem.n):
        # the guard's clip; a point strictly inside bounds that are the problem's own
        # quotients lo / scale_x (the first nx of bl, bu) needs none (see allocate_weighted)
        _maximum(forces, problem.lo, out=forces)
        _minimum(forces, problem.hi, out=forces)
    return _result(allocator, problem, forces, started, solving)


def _checked_forces(x: Array, bl: Array, bu: Array, problem: AllocationProblem) -> Array | None:
    """The forces of ``x`` (every force free, no constraint rows), or None if ``x`` fails.

    What :func:`_finish` does, in one Python loop: the absolute bound test (else None: the
    general check decides), ``x * scale_x`` and the guard's clip to ``[lo, hi]``, the same
    floating-point operations. None also for non-finite forces.
    """
    tol = FEASIBILITY_TOL
    forces = []
    for value, low_x, high_x, s, low, high in zip(x.tolist(), bl.tolist(), bu.tolist(),
                                                  problem.scale_x.tolist(), problem.lo.tolist(),
                                                  problem.hi.tolist(), strict=True):
        # NaN fails every comparison; an infinite value passes only an infinite bound, and
        # then makes the forces non-finite (refused below)
        if not low_x - tol <= value <= high_x + tol:
            return None
        force = value * s
        if force < low:  # lo <= hi: max(min(...)) written out
            force = low
        elif force > high:
            force = high
        forces.append(force)
    total = sum(forces)
    if total - total != 0.0:
        return None
    return np.array(forces)


def _result(allocator: Any, problem: AllocationProblem, forces: Array, started: float,
            solving: float) -> AllocationResult:
    """The optimal result of the hot path (counted in the allocator's stats)."""
    notes = problem.notes
    if notes:
        notes = tuple(dict.fromkeys(notes))
    allocator.stats["calls"] += 1
    return AllocationResult(forces, problem, Status.OPTIMAL, allocator.name,
                            allocator.solver_name, solving - started, perf_counter() - solving,
                            (), None, notes, {"solves": 1})


def allocate_weighted(allocator: Any, problem: AllocationProblem) -> Any:
    """``qp`` weighted on ``problem`` by the hot path.

    Returns the result, or ``(backend, x, status, iterations)``, what the backend answered,
    when the hot path does not take that answer (for the general path to judge, see
    :meth:`~varact.allocation.constrained.BackendAllocator._allocate_hot`). The caller has
    checked that the problem has no dead zone and no L1 effort, that some force is free, and
    that the allocator's backend is exact.

    What :func:`_effort_scale`, :func:`_finish`, :func:`_checked_forces` and :func:`_result`
    do is written out here for the common case (every force free): the same floating-point
    operations, fewer Python calls. The scalars of the in-place products go in as the plan's
    0-d arrays (a Python float costs a conversion per call; the products are the same).
    """
    started = perf_counter()
    # the problem's arrays first, together (their first touches can overlap)
    structure, Gs, squares, ts, lo, hi = (problem.structure, problem.Gs, problem._squares,
                                          problem.ts, problem.lo_x, problem.hi_x)
    last = allocator._last_plan
    if last[0] is structure or last[0] == structure:  # the last structure (tuples: no hash)
        plan = last[1]
    else:
        plan = _plan_of(allocator, structure, WeightedPlan, problem, allocator.gamma,
                        allocator.effort)
    # the effort curvature (effort_scale, written out)
    curvature = plan.curvature
    _dot(plan.rho_top, squares if plan.whole_top else squares[plan.top], curvature)
    values = _tolist(curvature)
    total = sum(values)
    if total == total:  # no NaN: the sorted list's ends are max and min (faster than the
        values.sort()  # builtins for a few values; ties: the same values, the same bits)
        largest = values[-1]
        smallest = values[0]
    else:
        largest = max(values)
        smallest = min(values)
    if largest > 0:  # max(min(values), EFFORT_FLOOR * largest), written out
        floor = EFFORT_FLOOR * largest
        mu = allocator.effort * (floor if floor > smallest else smallest)
    else:
        mu = allocator.effort * problem.h_ref
    H, g, diag, scalar, Gw = plan.H, plan.g, plan.diag, plan.scalar, plan.Gw
    _multiply(Gs, plan.rho, Gw)
    _dot(Gs.T, Gw, H)
    e_x = problem.e_x
    scalar[()] = mu
    if e_x is plan.weights and plan.uniform or _uniform(plan, e_x):  # mu * 1.0 is mu
        _add(diag, scalar, diag)
    else:
        effort_diag = plan.effort_diag
        _multiply(e_x, scalar, effort_diag)
        _add(diag, effort_diag, diag)
    _dot(plan.GwT, ts, g)
    if problem.has_preferred:
        g += mu * (e_x * problem.xp)
    top = problem.h_ref * plan.scale
    scalar[()] = 1.0 / top if top > 0 else 1.0
    _multiply(plan.K, scalar, plan.K)  # H * inv and g * inv in one product,
    _negative(g, g)  # and -(g * inv) is g * -inv
    solving = perf_counter()
    backend = allocator.backend
    stacked = getattr(backend, "solve_stacked", None)
    if stacked is not None:
        x, status, iterations = stacked(H, g, plan.no_rows, hi, lo)
    else:
        x, status, iterations = _solve(backend, H, g, plan.no_rows, hi, lo, H.shape[0])
    if x is None or status != "optimal":
        return backend, x, status, iterations
    n = problem.n
    if len(x) != n or n > _PYTHON_CHECK:  # some force lost, or many: the general finish
        answer = _finish(allocator, problem, x, status, lo, hi, plan.no_rows, started, solving)
        return answer if type(answer) is AllocationResult else (backend, x, status, iterations)
    # the bound test, x * scale_x and the guard's clip (_checked_forces, written out): a
    # value strictly inside its bounds passes the bound test, and its force needs no clip
    # (lo_x is lo / scale_x rounded, the problem's own quotient, so that x > lo_x gives
    # x * scale_x > lo exactly and its rounding >= lo; the same for hi); a value at or past a
    # bound takes the test and the clip of _checked_forces
    tol = FEASIBILITY_TOL
    inside = True
    for value, low_x, high_x in zip(_tolist(x), _tolist(lo), _tolist(hi)):  # noqa: B905
        if low_x < value < high_x:
            continue
        # NaN fails every comparison; an infinite value passes only an infinite bound, and
        # then makes the forces non-finite (refused below)
        if not low_x - tol <= value <= high_x + tol:
            return backend, x, status, iterations
        inside = False
    if inside:
        forces = _multiply(x, problem.scale_x)
        total = sum(_tolist(forces))
        if total - total != 0.0:  # not finite (an infinite bound, or overflow)
            return backend, x, status, iterations
    else:
        forces = _checked_forces(x, lo, hi, problem)
        if forces is None:
            return backend, x, status, iterations
    # the result (_result, written out)
    notes = problem.notes
    if notes:
        notes = tuple(dict.fromkeys(notes))
    allocator.stats["calls"] += 1
    if not _SET_FIELDS:
        return AllocationResult(forces, problem, _OPTIMAL, allocator.name,
                                allocator.solver_name, solving - started,
                                perf_counter() - solving, (), None, notes, {"solves": 1})
    # what the dataclass __init__ does, in its order, without its call
    result = _new(AllocationResult)
    result.forces = forces
    result.problem = problem
    result.status = _OPTIMAL
    result.allocator = allocator.name
    result.solver = allocator.solver_name
    result.build_time = solving - started
    result.solve_time = perf_counter() - solving
    result.infeasible_tasks = ()
    result.fallback = None
    result.notes = notes
    result.info = {"solves": 1}
    return result


def allocate_banded(allocator: Any, problem: AllocationProblem) -> Any:
    """``hqp``'s optimistic QP (every level a band around its target) by the hot path.

    Returns the result, or what the backend answered (as :func:`allocate_weighted`; the
    general path then goes level by level if that QP was infeasible), or None when the general
    path would not try that QP first (more rows than forces, a row that cannot be held). The
    caller has checked what :func:`allocate_weighted` needs.
    """
    started = perf_counter()
    Gs = problem.Gs
    m, nx = Gs.shape
    if m > nx:  # more equality rows than forces: the general path goes level by level
        return None
    structure = problem.structure
    last = allocator._last_plan
    if last[0] is structure or last[0] == structure:  # the last structure (tuples: no hash)
        plan = last[1]
    else:
        plan = _plan_of(allocator, structure, BandedPlan, problem, allocator.effort)
    norms = plan.norms
    _sqrt(problem._row_norms_squared, norms)
    values = _tolist(norms)
    largest = max(values)
    if not largest > 0 or min(values) <= 1e-12 * largest:
        return None  # a row that cannot be held: the general path decides
    C, bu, bl, bu_c, scalar = plan.C, plan.bu, plan.bl, plan.bu_c, plan.scalar
    _divide(Gs, plan.norms_col, C)
    scalar[()] = allocator.band
    _divide(problem.ts, norms, bu_c)
    _subtract(bu_c, scalar, plan.bl_c)
    _add(bu_c, scalar, bu_c)
    _copyto(plan.bu_x, problem.hi_x)
    _copyto(plan.bl_x, problem.lo_x)
    mu = allocator.effort * _effort_scale(problem, plan, plan.w_top)
    top = problem.h_ref * plan.scale
    inv = 1.0 / top if top > 0 else 1.0
    e_x = problem.e_x
    if e_x is plan.weights and plan.uniform or _uniform(plan, e_x):
        plan.diag.fill(mu * inv)  # (0 + mu * 1.0) * inv
    else:
        _multiply(e_x, mu, plan.diag)
        _multiply(plan.diag, inv, plan.diag)
    h = plan.h
    if problem.has_preferred:
        h = mu * (e_x * problem.xp)
        h *= -inv
    solving = perf_counter()
    backend = allocator.backend
    stacked = getattr(backend, "solve_stacked", None)
    if stacked is not None:
        x, status, iterations = stacked(plan.H, h, C, bu, bl)
    else:
        x, status, iterations = _solve(backend, plan.H, h, C, bu, bl, nx)
    answer = _finish(allocator, problem, x, status, bl, bu, C, started, solving)
    return answer if type(answer) is AllocationResult else (backend, x, status, iterations)
