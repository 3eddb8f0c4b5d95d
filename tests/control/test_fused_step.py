"""The controller's fused qp step equals the general path (refill or build, then qp.allocate).

The fused step (:mod:`varact.allocation.fused`) does the floating-point operations of the
refill and of qp's hot path (which the build-and-allocate path takes on these problems), so the
forces and residuals are compared bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from varact.allocation import ProblemBuilder, get
from varact.allocation.fused import FusedWeighted
from varact.allocation.qp import PrioritisedQP
from varact.control.workspace import ProblemWorkspace
from varact.guidance.tasks import Task

GEOMETRY = np.array([[0.0, 0.866, -0.866], [-1.0, 0.5, 0.5], [-1.0, -1.0, -1.0]])


def _stack(rng, scale=1.0):
    c, s = np.cos(rng.uniform(-1, 1)), np.sin(rng.uniform(-1, 1))
    return (Task("speed", [[c, s, 0.0]], scale * rng.normal(size=1), 1, 1.0),
            Task("course", [[-s, c, 0.0]], scale * rng.normal(size=1), 1, 2.0),
            Task("orientation", [[0.0, 0.0, 1.0]], scale * rng.normal(size=1), 2, 1.0))


def _builder(rates: bool, effort: str = "efficiency", effort_linear: float = 0.0):
    return ProblemBuilder(-np.full(3, 2.0), np.full(3, 2.0), M=np.diag([1.2, 1.5, 0.8]),
                          rate_limits=np.full(3, 20.0) if rates else None,
                          dt=0.01 if rates else None, effort=effort,
                          effort_linear=effort_linear)


def _close(a, b):
    scale = max(1.0, float(np.abs(b).max()))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("rates", [True, False])
@pytest.mark.parametrize("d", [[1.0, 1.0, 1.0], [0.4, 0.7, 1.0], [0.0, 1.0, 1.0],
                               [0.6, 0.0, 1.0]])
@pytest.mark.parametrize("scale", [1.0, 1e-3, 1e3])
def test_the_fused_step_gives_the_general_forces_and_residuals(rates, d, scale):
    """Also with a lost thruster (d_i = 0: its force fixed at the admissible value nearest 0)."""
    rng = np.random.default_rng(11)
    d = np.array(d)
    A = GEOMETRY * d
    builder = _builder(rates)
    fused_qp, general_qp = get("qp"), get("qp")  # each with its own warm start
    previous = rng.uniform(-1, 1, 3)
    workspace = ProblemWorkspace(builder, _stack(rng, scale), rng.normal(size=3), A, previous,
                                 d, fused_qp)
    assert isinstance(workspace.fused, FusedWeighted)
    taken = 0
    for _ in range(40):
        tasks = _stack(rng, scale)
        bias = scale * rng.normal(size=3)
        answer = workspace.allocate(tasks, bias, previous)
        problem = builder.build(tasks, bias, A, previous, d)
        reference = general_qp.allocate(problem)
        assert answer is not None and len(answer) == 2
        forces, residual = answer
        np.testing.assert_array_equal(forces, reference.forces)
        np.testing.assert_array_equal(residual, problem.G @ reference.forces - problem.target)
        assert (forces >= problem.lo).all() and (forces <= problem.hi).all()
        previous = forces
        taken += 1
    assert taken == 40 and fused_qp.stats["calls"] == 40


@pytest.mark.parametrize("case", ["linear", "hard", "hqp", "subclass"])
def test_the_fused_step_stays_off_where_it_does_not_stand_for_the_general_path(case):
    rng = np.random.default_rng(2)
    d = np.array([0.5, 0.8, 1.0]) if case == "linear" else np.ones(3)
    # with effort="efficiency" the L1 weight grows as d falls (0 at d = 1)
    builder = _builder(True, effort_linear=0.1 if case == "linear" else 0.0)

    class Custom(PrioritisedQP):
        def factors(self, problem):
            return super().factors(problem) * 2.0

    allocator = {"hard": lambda: get("qp", path="hard"), "hqp": lambda: get("hqp"),
                 "subclass": Custom}.get(case, lambda: get("qp"))()
    workspace = ProblemWorkspace(builder, _stack(rng), np.zeros(3), GEOMETRY * d, np.zeros(3),
                                 d, allocator)
    assert workspace.fused is None
    assert workspace.allocate(_stack(rng), np.zeros(3), np.zeros(3)) is None


def test_unusual_data_goes_back_to_the_general_path():
    rng = np.random.default_rng(5)
    ones = np.ones(3)
    builder = _builder(True)
    qp = get("qp")
    workspace = ProblemWorkspace(builder, _stack(rng), np.zeros(3), GEOMETRY, np.zeros(3), ones,
                                 qp)
    tasks = _stack(rng)
    # a non-finite bias or target: the refill refuses it, so the fused step hands it over
    assert workspace.allocate(tasks, np.array([np.nan, 0.0, 0.0]), np.zeros(3)) is None
    huge = (Task("speed", [[1.0, 0.0, 0.0]], [1e120], 1, 1.0),) + tasks[1:]
    assert workspace.allocate(huge, np.zeros(3), np.zeros(3)) is None
    # a previous command outside the bounds by more than a rate step: the window is pinned
    # (the general path reports the conflict)
    assert workspace.allocate(tasks, np.zeros(3), np.array([3.0, 0.0, 0.0])) is None
    general = workspace.refill(tasks, np.zeros(3), np.array([3.0, 0.0, 0.0]))
    assert general.notes
    # task rows at a scale far from 1: the general path (with its power-of-two scaling)
    tiny = tuple(Task(t.name, t.S * 1e-110, t.target * 1e-110, t.priority, t.weight)
                 for t in tasks)
    tiny_workspace = ProblemWorkspace(builder, tiny, np.zeros(3), GEOMETRY, np.zeros(3), ones,
                                      get("qp"))
    assert tiny_workspace.allocate(tiny, np.zeros(3), np.zeros(3)) is None


class _Outside:
    """DAQP answering a point outside its bounds (a broken solver) on every stacked call."""

    exact = True
    name = "daqp"

    def __init__(self, backend):
        self.inner = backend

    def solve_stacked(self, H, h, C, bu, bl):
        x, status, iterations = self.inner.solve_stacked(H, h, C, bu, bl)
        return bu + 0.5, status, iterations

    def __getattr__(self, name):
        return getattr(self.inner, name)


def test_an_answer_outside_its_bounds_is_judged_by_the_general_path_never_clipped():
    rng = np.random.default_rng(8)
    ones = np.ones(3)
    builder = _builder(True)
    qp = get("qp")
    qp.backend = _Outside(qp.backend)
    workspace = ProblemWorkspace(builder, _stack(rng), np.zeros(3), GEOMETRY, np.zeros(3), ones,
                                 qp)
    tasks = _stack(rng)
    answer = workspace.allocate(tasks, np.zeros(3), np.zeros(3))
    assert answer is not None and len(answer) == 4 and answer[0] is qp.backend
    problem = workspace.refill(tasks, np.zeros(3), np.zeros(3))
    result = qp._allocate_answered(problem, answer)
    # the general path rejected that point (counted) and took the second opinion
    assert qp.rejected[qp.backend.name] >= 1
    reference = get("qp", solver="quadprog").allocate(builder.build(tasks, np.zeros(3),
                                                                    GEOMETRY, np.zeros(3),
                                                                    ones))
    np.testing.assert_allclose(result.forces, reference.forces, rtol=0, atol=1e-9)
    assert qp._presolved is None


def test_stacked_law_arrays_are_taken_only_in_their_own_layout():
    """Rows that are consecutive views of one array are used as that array, nothing else."""
    from varact.control.workspace import _stacked_base

    rows, goals = np.arange(9.0).reshape(3, 3).copy(), np.arange(3.0)  # each owns its data

    def tasks(order):
        return tuple(Task._unchecked(f"t{i}", rows[i:i + 1], goals[i:i + 1], 1, 1.0)
                     for i in order)

    assert _stacked_base(tasks([0, 1, 2]), "S", (3, 3)) is rows
    assert _stacked_base(tasks([0, 1, 2]), "target", (3,)) is goals
    assert _stacked_base(tasks([1, 0, 2]), "S", (3, 3)) is None
    assert _stacked_base(tasks([0, 1]), "S", (3, 3)) is None
    assert _stacked_base(tasks([0, 2, 1]), "target", (3,)) is None
    mixed = tasks([0, 1]) + (Task._unchecked("t2", rows[2:3].copy(), goals[2:3], 1, 1.0),)
    assert _stacked_base(mixed, "S", (3, 3)) is None


def test_the_controller_takes_law_c_arrays_and_matches_the_records_path():
    from varact.control import Controller
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import crab3

    def controller(records):
        vehicle = crab3()
        follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                                orientation=FixedHeading(0.3))
        return Controller(vehicle, follower, "qp", records=records)

    fast, full = controller(False), controller(True)
    state = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])
    for k in range(60):
        state = state + np.array([0.03, 0.02, 0.004, 0.001, 0.002, 0.001])
        a, b = fast.step(0.01 * k, state), full.step(0.01 * k, state)
        np.testing.assert_array_equal(a.forces, b.forces)
        _close(a.tasks.residuals, b.tasks.residuals)  # the records path: G f - t per task
    assert fast._workspace._law_tasks is not None  # the law's arrays were taken
