"""QP backends: one small adapter per solver, all solving the same dense problem.

Every backend solves ::

    minimise    0.5 y' H y + h' y
    subject to  lo <= y <= hi,   cl <= C y <= cu

and returns a :class:`BackendSolution`. Two backends keep a persistent solver object between
control steps and only update its data (the fast path): ``daqp`` (a ``daqp.Model`` per problem
shape, warm-started from the previous active set) and ``proxsuite`` (a dense ProxQP object per
shape). Every other name goes through :func:`qpsolvers.solve_qp`.

Accuracy and budgets
--------------------
Active-set solvers (daqp, quadprog; :data:`EXACT_BACKENDS`) are exact on these problems.
First-order and interior-point solvers (osqp, proxqp / proxsuite, clarabel, ...) are
*approximate*: they are run with tight tolerances but under a work budget suited to a control
step (:data:`BACKEND_SETTINGS`: iteration and time limits), so they may stop early. Their
answers are therefore never taken on trust: the constrained allocators check every returned
point (bounds, constraints and, for an approximate backend, the KKT conditions, see
:mod:`varact.allocation.solution_check`) and hand a rejected QP to quadprog (the notes say so).
:func:`backend_facts` lists which backend is which (``varact list`` prints it); the accuracy
reached on the allocation test suite is :data:`BACKEND_ACCURACY` (relative, on forces and
objective), in the way qpsolvers documents a tolerance per solver.

Strict hierarchies (``hqp``, ``qp(path="hard")``) hold levels as thin equality bands. DAQP and
quadprog solve these exactly (quadprog is also the "second opinion" when DAQP wrongly calls a
degenerate stage infeasible). First-order and interior-point solvers get thin bands as
equalities and a regularisation of at least ``min_regularisation``; on the random problems of
the test suite (with dead zones and rate limits) ``hqp`` with proxqp / proxsuite still fails on a
few per cent of them, and then returns the (admissible) fallback with status ``"fallback"``.

Known traps handled here
------------------------
- proxsuite 0.8.0 crashes when warm start from the previous result is set and ``update()`` is
  called before the first ``solve()``: the adapter calls ``init()`` for a new shape and only
  switches the warm start on after a solve. A warm-started degenerate update can also run
  millions of inner iterations (seconds): the inner loop is bounded (``max_iter_in``).
- DAQP 0.11 cannot ``update`` a zero-row constraint matrix: it is then left out of the update.
- OSQP and Clarabel get CSC matrices (no conversion warning) and tight tolerances; HiGHS gets a
  time limit (it can hang on a degenerate QP).
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from varact.errors import SolverError, ValidationError

__all__ = [
    "BACKEND_ACCURACY",
    "BACKEND_BUDGET",
    "BACKEND_SETTINGS",
    "EXACT_BACKENDS",
    "BackendFacts",
    "BackendSolution",
    "DaqpBackend",
    "ProxsuiteBackend",
    "QPBackend",
    "QpsolversBackend",
    "QuadprogBackend",
    "available_backends",
    "backend_facts",
    "make_backend",
]

Array = NDArray[np.float64]

#: Infinite bounds are passed to the solvers as +-INF.
INF = 1e20

#: Two-sided rows narrower than this are passed as equalities to first-order and
#: interior-point solvers.
THIN_BAND = 1e-6

#: Settings used for solvers reached through qpsolvers (tight, because the Hessian is
#: gamma-sized along the range of the task matrix and 1 along its null space).
BACKEND_SETTINGS: dict[str, dict[str, Any]] = {
    "osqp": {
        "eps_abs": 1e-10,
        "eps_rel": 1e-10,
        "max_iter": 2000,
        "time_limit": 0.005,
        "polishing": True,
        "verbose": False,
    },
    "clarabel": {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12,
                 "max_iter": 50, "time_limit": 0.01},
    "highs": {"time_limit": 0.05},
    "quadprog": {},
    "daqp": {},
}

#: Backends exact on these QPs (active-set methods). Every other one is approximate.
EXACT_BACKENDS = frozenset({"daqp", "quadprog", "highs", "qpoases"})

#: The work budget of each backend per QP, in words (see the adapters' settings).
BACKEND_BUDGET: dict[str, str] = {
    "daqp": "active set, 1000 iterations",
    "quadprog": "dual active set, runs to completion (tiny dense QPs)",
    "proxsuite": "300 outer x 30 inner iterations (ProxQP dense, warm-started)",
    "proxqp": "300 outer x 30 inner iterations (ProxQP dense)",
    "osqp": "2000 iterations or 5 ms, then polishing",
    "clarabel": "50 iterations or 10 ms",
    "highs": "50 ms",
}


@dataclass(frozen=True)
class BackendFacts:
    """What one backend is: exact or approximate, its work budget, its tested accuracy."""

    name: str
    exact: bool
    budget: str
    accuracy: float | None

    def describe(self) -> str:
        """A short description, e.g. ``"osqp (approximate, 4000 iterations or 10 ms, ...)"``."""
        kind = "exact" if self.exact else "approximate"
        accuracy = "" if self.accuracy is None else f", tested to {self.accuracy:g} relative"
        return f"{self.name} ({kind}: {self.budget}{accuracy})"


def backend_facts() -> list[BackendFacts]:
    """Return the :class:`BackendFacts` of every installed backend (:func:`available_backends`)."""
    return [
        BackendFacts(name, name in EXACT_BACKENDS, BACKEND_BUDGET.get(name, "solver defaults"),
                     BACKEND_ACCURACY.get(name))
        for name in available_backends()
    ]

#: Relative accuracy each backend is tested to on the allocation suite.
BACKEND_ACCURACY: dict[str, float] = {
    "daqp": 1e-6,
    "quadprog": 1e-6,
    "proxsuite": 1e-4,
    "proxqp": 1e-4,
    "osqp": 1e-3,
    "clarabel": 1e-5,
}


@dataclass
class BackendSolution:
    """What a backend returns.

    Attributes
    ----------
    x : ndarray or None
        The solution, None when the backend failed.
    status : str
        ``"optimal"``, ``"infeasible"`` or ``"failed"``.
    iterations : int
        Solver iterations when known, else -1.
    """

    x: Array | None
    status: str
    iterations: int = -1

    @property
    def ok(self) -> bool:
        """True when a solution was found."""
        return self.status == "optimal" and self.x is not None


class QPBackend(Protocol):
    """The interface every backend implements."""

    name: str
    min_regularisation: float
    #: True for an exact (active-set) backend; an approximate one's points get a KKT check
    exact: bool

    def solve(
        self,
        H: Array,
        h: Array,
        lo: Array,
        hi: Array,
        C: Array,
        cl: Array,
        cu: Array,
    ) -> BackendSolution:
        """Solve the QP described in the module docstring."""
        ...  # pragma: no cover


def _finite(bound: Array, sign: float) -> Array:
    return np.where(np.isfinite(bound), bound, sign * INF)


def eliminating_pinned(solve):
    """Wrap a backend ``solve`` so that variables with ``lo == hi`` are substituted out.

    Interior-point and first-order solvers handle an empty box (``lo == hi``, the dead-zone
    "off" piece) badly; substituting the value is exact and makes the problem smaller.
    """

    def wrapped(self, H, h, lo, hi, C, cl, cu) -> BackendSolution:
        pinned = lo >= hi
        if not pinned.any():
            return solve(self, H, h, lo, hi, C, cl, cu)
        free = ~pinned
        value = lo[pinned]
        if not free.any():
            x = lo.copy()
            if C.shape[0]:
                y = C @ x
                slack = 1e-9 * (1.0 + np.abs(y))
                if ((y < cl - slack) | (y > cu + slack)).any():
                    return BackendSolution(None, "infeasible")
            return BackendSolution(x, "optimal", 0)
        Hf = np.ascontiguousarray(H[np.ix_(free, free)])
        hf = h[free] + H[np.ix_(free, pinned)] @ value
        if C.shape[0]:
            shift = C[:, pinned] @ value
            Cf = np.ascontiguousarray(C[:, free])
            clf, cuf = cl - shift, cu - shift
        else:
            Cf, clf, cuf = np.zeros((0, int(free.sum()))), cl, cu
        solution = solve(self, Hf, hf, lo[free], hi[free], Cf, clf, cuf)
        if solution.x is not None:
            x = lo.copy()
            x[free] = solution.x
            solution.x = x
        return solution

    wrapped.__doc__ = solve.__doc__
    return wrapped


class DaqpBackend:
    """DAQP through persistent ``daqp.Model`` objects, one per problem shape.

    Parameters
    ----------
    primal_tol
        Primal feasibility tolerance (the variables are scaled to O(1) and the constraint rows
        normalised, so this is relative).
    iter_limit
        Iteration limit.
    warm_start
        Reuse the previous active set between calls (DAQP does so when ``sense`` is not
        re-sent); False resets it every call.
    """

    name = "daqp"
    #: smallest relative regularisation this backend solves reliably (hqp residual stages)
    min_regularisation = 0.0
    exact = True

    def __init__(
        self, primal_tol: float = 1e-10, iter_limit: int = 1000, warm_start: bool = True
    ) -> None:
        import daqp

        self._daqp = daqp
        self._models: dict[tuple[int, int], Any] = {}
        self._settings = {"primal_tol": float(primal_tol), "iter_limit": int(iter_limit)}
        self.warm_start = bool(warm_start)

    def solve(self, H, h, lo, hi, C, cl, cu) -> BackendSolution:  # noqa: D102
        nc = C.shape[0]
        # daqp accepts +-inf bounds as they are
        bu = np.concatenate((hi, cu)) if nc else hi
        bl = np.concatenate((lo, cl)) if nc else lo
        x, status, iterations = self.solve_stacked(H, h, C, bu, bl)
        return BackendSolution(x, status, iterations)

    def solve_stacked(self, H, h, C, bu, bl) -> tuple[Array | None, str, int]:
        """Solve with the bounds of ``y`` and of ``C y`` stacked (``bu = [hi, cu]``, ...).

        What :meth:`solve` does, without building the stacked bounds or a
        :class:`BackendSolution` (the hot path of :mod:`varact.allocation.hot_path` keeps the
        stacked bounds in preallocated buffers). Returns ``(x, status, iterations)`` with
        ``x`` None unless ``status`` is ``"optimal"``. The model keeps references to the
        arrays until the next call: they must not change before it returns.
        """
        nc = len(C)  # len: the row count without a shape tuple
        key = (len(H), nc)
        model = self._models.get(key)
        if model is None:
            model = self._daqp.Model()
            model.setup(H, h, C, bu, bl, np.zeros(key[0] + nc, dtype=np.int32))
            model.settings = self._settings
            self._models[key] = model
        elif self.warm_start:
            # daqp 0.11 cannot update a zero-row A: pass A only when there are rows
            if model.update(H, h, C if nc else None, bu, bl) < 0:
                return self._reset(key, H, h, C, bu, bl)
        elif model.update(H, h, C if nc else None, bu, bl, np.zeros(key[0] + nc, np.int32)) < 0:
            return self._reset(key, H, h, C, bu, bl)
        x, _fval, exitflag, info = model.solve()
        if exitflag > 0:
            return x, "optimal", info["iterations"]
        if exitflag == -1:
            return None, "infeasible", info["iterations"]
        # a stale active set can cycle: retry cold once
        return self._reset(key, H, h, C, bu, bl)

    def _reset(self, key, H, h, C, bu, bl) -> tuple[Array | None, str, int]:
        model = self._daqp.Model()
        model.setup(H, h, C, bu, bl, np.zeros(bu.shape[0], dtype=np.int32))
        model.settings = self._settings
        self._models[key] = model
        x, _fval, exitflag, info = model.solve()
        if exitflag == -1:
            return None, "infeasible", info["iterations"]
        if exitflag <= 0:
            return None, "failed", info["iterations"]
        return x, "optimal", info["iterations"]


class QuadprogBackend:
    """quadprog (Goldfarb-Idnani dual active set) called directly: exact, no warm start."""

    name = "quadprog"
    min_regularisation = 0.0
    exact = True

    def __init__(self) -> None:
        import quadprog

        self._solve = quadprog.solve_qp

    @eliminating_pinned
    def solve(self, H, h, lo, hi, C, cl, cu) -> BackendSolution:  # noqa: D102
        ny = H.shape[0]
        eye = np.eye(ny)
        blocks = []
        rhs = []
        for matrix, lower, upper in ((eye, lo, hi), (C, cl, cu)):
            fl = np.isfinite(lower)
            fu = np.isfinite(upper)
            if fl.any():
                blocks.append(matrix[fl])
                rhs.append(lower[fl])
            if fu.any():
                blocks.append(-matrix[fu])
                rhs.append(-upper[fu])
        if not blocks:
            # no finite bound and no row: the unconstrained minimiser (quadprog cannot take an
            # empty constraint matrix)
            try:
                x = np.linalg.solve(H, -h)
            except np.linalg.LinAlgError:
                return BackendSolution(None, "failed")
            return BackendSolution(x, "optimal", 0)
        Cq = np.vstack(blocks).T
        bq = np.concatenate(rhs)
        try:
            x, *_rest, iterations, _lagr, _act = self._solve(H, -h, Cq, bq, 0)
        except ValueError as exc:
            text = str(exc)
            if "constraints are inconsistent" in text:
                return BackendSolution(None, "infeasible")
            return BackendSolution(None, "failed")
        return BackendSolution(np.asarray(x), "optimal", int(iterations[0]))


class ProxsuiteBackend:
    """ProxQP dense objects kept between calls (one per shape), warm-started.

    ``"proxqp"`` is the same adapter without the warm start (the functional ``dense.solve``
    qpsolvers would call cannot bound the inner iterations, which then run for seconds).

    Parameters
    ----------
    eps_abs, eps_rel
        Stopping tolerances (tight by default: see the module docstring).
    max_iter, max_iter_in
        Outer and inner iteration limits (bounded: see ``__init__``).
    warm_start
        Start from the previous result of the same shape.
    """

    name = "proxsuite"
    min_regularisation = 1e-5
    exact = False

    def __init__(
        self,
        eps_abs: float = 1e-10,
        eps_rel: float = 0.0,
        max_iter: int = 300,
        max_iter_in: int = 30,
        warm_start: bool = True,
    ):
        import proxsuite

        self._proxqp = proxsuite.proxqp
        self._objects: dict[tuple[int, int], Any] = {}
        self.eps_abs = float(eps_abs)
        self.eps_rel = float(eps_rel)
        self.max_iter = int(max_iter)
        self.warm_start = bool(warm_start)
        # proxsuite 0.8.0 can run millions of inner iterations (seconds) on a warm-started
        # degenerate update unless the inner loop is bounded too
        self.max_iter_in = int(max_iter_in)

    @eliminating_pinned
    def solve(self, H, h, lo, hi, C, cl, cu) -> BackendSolution:  # noqa: D102
        ny = H.shape[0]
        thin = (cu - cl) <= THIN_BAND  # thin bands become equalities (see QpsolversBackend)
        Aeq = C[thin]
        beq = 0.5 * (cl[thin] + cu[thin])
        Cin = C[~thin]
        neq, nin = Aeq.shape[0], Cin.shape[0]
        key = (ny, neq, nin)
        qp = self._objects.get(key)
        data = (
            H,
            h,
            Aeq if neq else None,
            beq if neq else None,
            Cin if nin else None,
            _finite(cl[~thin], -1.0) if nin else None,
            _finite(cu[~thin], 1.0) if nin else None,
            _finite(lo, -1.0),
            _finite(hi, 1.0),
        )
        if qp is None:
            qp = self._proxqp.dense.QP(ny, neq, nin, True)
            qp.settings.eps_abs = self.eps_abs
            qp.settings.eps_rel = self.eps_rel
            qp.settings.max_iter = self.max_iter
            qp.settings.max_iter_in = self.max_iter_in
            qp.settings.verbose = False
            qp.init(*data)
            qp.solve()
            # only now is warm start from the previous result safe (proxsuite 0.8.0 crash)
            if self.warm_start:
                qp.settings.initial_guess = (
                    self._proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
                )
            self._objects[key] = qp
        else:
            qp.update(*data, update_preconditioner=True)
            qp.solve()
        status = qp.results.info.status
        name = str(status).rsplit(".", 1)[-1]
        iterations = int(qp.results.info.iter)
        if name == "PROXQP_SOLVED":
            return BackendSolution(np.array(qp.results.x), "optimal", iterations)
        self._objects.pop(key, None)
        if "INFEASIBLE" in name:
            return BackendSolution(None, "infeasible", iterations)
        return BackendSolution(None, "failed", iterations)


@contextlib.contextmanager
def _quiet_c_stdout() -> Iterator[None]:
    """Silence writes to file descriptor 1 (OSQP prints from C even with verbose=False)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        fd = 1
    try:
        saved = os.dup(fd)
    except OSError:  # no real stdout: nothing to silence
        yield
        return
    with open(os.devnull, "w") as devnull:
        sys.stdout.flush()
        os.dup2(devnull.fileno(), fd)
        try:
            yield
        finally:
            os.dup2(saved, fd)
            os.close(saved)


class QpsolversBackend:
    """Any solver known to :mod:`qpsolvers` (a new solver object every call).

    First-order and interior-point solvers need a better-conditioned Hessian than the
    active-set ones: :attr:`min_regularisation` is ``1e-5`` (``0`` for daqp / quadprog).

    Parameters
    ----------
    solver
        qpsolvers' name (``"osqp"``, ``"clarabel"``, ``"proxqp"``, ``"quadprog"``, ...).
    settings
        Solver settings; default :data:`BACKEND_SETTINGS` for that solver.
    """

    def __init__(self, solver: str, **settings: Any) -> None:
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise ValidationError(
                "solver",
                f"one of the installed QP solvers {sorted(available_backends())}",
                solver,
                "Install the solver's Python package (pip install qpsolvers[open_source_solvers]).",
            )
        self._qpsolvers = qpsolvers
        self.name = solver
        self.exact = solver in EXACT_BACKENDS
        self.min_regularisation = 0.0 if self.exact else 1e-5
        self.settings = {**BACKEND_SETTINGS.get(solver, {}), **settings}
        self._sparse = solver in qpsolvers.sparse_solvers and solver not in qpsolvers.dense_solvers

    @eliminating_pinned
    def solve(self, H, h, lo, hi, C, cl, cu) -> BackendSolution:  # noqa: D102
        # a band thinner than the solver's tolerance is an equality at its centre for a
        # first-order / interior-point solver (two near-coincident inequalities stall it)
        thin = (cu - cl) <= THIN_BAND
        fu = np.isfinite(cu) & ~thin
        fl = np.isfinite(cl) & ~thin
        G = np.vstack((C[fu], -C[fl])) if C.shape[0] else None
        g = np.concatenate((cu[fu], -cl[fl])) if C.shape[0] else None
        if G is not None and G.shape[0] == 0:
            G = g = None
        Aeq = C[thin] if thin.any() else None
        beq = 0.5 * (cl[thin] + cu[thin]) if thin.any() else None
        P = H
        if self._sparse:
            import scipy.sparse as sp

            P = sp.csc_matrix(H)
            if G is not None:
                G = sp.csc_matrix(G)
            if Aeq is not None:
                Aeq = sp.csc_matrix(Aeq)
        quiet = _quiet_c_stdout() if self.name == "osqp" else contextlib.nullcontext()
        try:
            with warnings.catch_warnings(), quiet:
                warnings.simplefilter("ignore")
                problem = self._qpsolvers.Problem(P, h, G, g, Aeq, beq, lo, hi)
                solution = self._qpsolvers.solve_problem(problem, solver=self.name, **self.settings)
        except Exception as exc:  # a backend error is a failed solve, not a crash
            raise SolverError(f"{self.name} raised {type(exc).__name__}: {exc}") from exc
        if solution.found and solution.x is not None and np.isfinite(solution.x).all():
            return BackendSolution(np.asarray(solution.x, dtype=float), "optimal")
        return BackendSolution(None, "failed")


class ProxqpBackend(ProxsuiteBackend):
    """``"proxqp"``: the ProxQP adapter without warm start (see :class:`ProxsuiteBackend`)."""

    name = "proxqp"

    def __init__(self, eps_abs: float = 1e-10, eps_rel: float = 0.0, max_iter: int = 300,
                 max_iter_in: int = 30):
        super().__init__(eps_abs, eps_rel, max_iter, max_iter_in, warm_start=False)


_NATIVE = {
    "daqp": DaqpBackend,
    "quadprog": QuadprogBackend,
    "proxsuite": ProxsuiteBackend,
    "proxqp": ProxqpBackend,
}


def available_backends() -> list[str]:
    """Names accepted by ``solver=``: the native fast paths plus qpsolvers' installed solvers."""
    import qpsolvers

    names = set(qpsolvers.available_solvers) | set(_NATIVE)
    if "proxqp" not in qpsolvers.available_solvers:
        names.discard("proxsuite")
        names.discard("proxqp")
    return sorted(names)


def make_backend(solver: str, **settings: Any) -> QPBackend:
    """Build the backend for ``solver``.

    ``"daqp"``, ``"quadprog"``, ``"proxsuite"`` and ``"proxqp"`` get the native adapters
    (persistent objects for daqp and ProxQP); any other installed qpsolvers name goes through
    qpsolvers. The settings are tried once on a one-variable QP, so that a setting the solver
    does not know (or a bad value) is refused here rather than failing at every control step.

    Raises
    ------
    ValidationError
        Unknown or uninstalled solver (the message lists the installed ones), or a setting the
        solver refuses (named).
    """
    if not isinstance(solver, str):
        raise ValidationError("solver", "a solver name (str)", solver)
    names = available_backends()
    if solver not in names:
        raise ValidationError(
            "solver",
            f"one of the installed QP solvers {names}",
            solver,
            "Check the spelling, or install the solver's Python package.",
        )
    problem = _probe_failure(solver, settings)
    if problem is not None:
        bad = [key for key in settings if _probe_failure(solver, {key: settings[key]})]
        key = bad[0] if bad else None
        raise ValidationError(
            f"solver_options[{key!r}]" if key else "solver_options",
            f"a setting the {solver} backend accepts",
            settings[key] if key else settings,
            f"{solver} refused it: {problem}",
        )
    return _build(solver, settings)


def _build(solver: str, settings: dict[str, Any]) -> QPBackend:
    native = _NATIVE.get(solver)
    return native(**settings) if native is not None else QpsolversBackend(solver, **settings)


def _probe_failure(solver: str, settings: dict[str, Any]) -> str | None:
    """Build ``solver`` with ``settings`` and solve ``min 0.5 y^2 - y, -2 <= y <= 2`` once.

    Returns None when the solver accepts the settings (whatever it answers: a time budget on a
    busy machine is not the settings' fault), else the error it raised.
    """
    try:
        backend = _build(solver, settings)
        one = np.ones(1)
        backend.solve(np.eye(1), -one, -2 * one, 2 * one, np.zeros((0, 1)), np.zeros(0),
                      np.zeros(0))
    except Exception as exc:  # an error here is the settings' fault
        text = str(exc).splitlines()[0] if str(exc) else ""
        return f"{type(exc).__name__}: {text}"[:200]
    return None
