"""The controller's fused pinv-zeta step equals the general path (build, then allocate).

The fused step (:mod:`varact.allocation.fused_pinv`) does the floating-point operations of the
refill and of ``PinvZeta.solve``, so forces and residuals are compared bit for bit, at every
rank the efficiencies give (3: every row; 2: the path rows; 1: no row, zero forces).
"""

from __future__ import annotations

import numpy as np
import pytest

from varact.allocation import ProblemBuilder, get
from varact.allocation.fused_pinv import FusedPinvZeta
from varact.allocation.pinv_zeta import PinvZeta
from varact.control.workspace import ProblemWorkspace
from varact.guidance.tasks import Task

GEOMETRY = np.array([[0.0, 0.866, -0.866], [-1.0, 0.5, 0.5], [-1.0, -1.0, -1.0]])


def _stack(rng, scale=1.0, turn=1.0):
    c, s = np.cos(rng.uniform(-turn, turn)), np.sin(rng.uniform(-turn, turn))
    return (Task("speed", [[c, s, 0.0]], scale * rng.normal(size=1), 1, 1.0),
            Task("course", [[-s, c, 0.0]], scale * rng.normal(size=1), 1, 2.0),
            Task("orientation", [[0.0, 0.0, 1.0]], scale * rng.normal(size=1), 2, 1.0))


def _builder():
    return ProblemBuilder(-np.full(3, 2.0), np.full(3, 2.0), M=np.diag([1.2, 1.5, 0.8]),
                          rate_limits=np.full(3, 20.0), dt=0.01)


@pytest.mark.parametrize(("d", "rank", "rows"), [
    ([1.0, 1.0, 1.0], 3, 3), ([0.4, 0.7, 1.0], 3, 3), ([0.0, 1.0, 1.0], 2, 2),
    ([1.0, 1e-7, 1.0], 3, 3), ([0.0, 0.0, 1.0], 1, 0)])
@pytest.mark.parametrize("scale", [1.0, 1e-3, 1e3])
def test_the_fused_step_gives_the_general_forces_and_residuals(d, rank, rows, scale):
    rng = np.random.default_rng(4)
    d = np.array(d)
    A = GEOMETRY * d
    builder = _builder()
    fused_pinv, general_pinv = get("pinv-zeta"), get("pinv-zeta")
    workspace = ProblemWorkspace(builder, _stack(rng, scale), rng.normal(size=3), A,
                                 np.zeros(3), d, fused_pinv)
    assert isinstance(workspace.fused, FusedPinvZeta)
    assert workspace.fused.k == rows
    previous = np.zeros(3)
    for _ in range(30):
        tasks = _stack(rng, scale)
        bias = scale * rng.normal(size=3)
        answer = workspace.allocate(tasks, bias, previous)
        problem = builder.build(tasks, bias, A, previous, d)
        reference = general_pinv.allocate(problem)
        assert reference.info["rank"] == rank
        assert answer is not None
        forces, residual = answer
        np.testing.assert_array_equal(forces, reference.forces)
        np.testing.assert_array_equal(residual, problem.G @ reference.forces - problem.target)
        # the kept rows are met exactly (to round-off): the report's inverse (its forces grow
        # like 1 / d_i as a thruster weakens)
        if rows:
            size = np.abs(problem.G).max() * np.abs(forces).max() + np.abs(problem.target).max()
            assert np.abs(residual[:rows]).max() <= 1e-12 * size
        previous = forces
    assert fused_pinv.stats["calls"] == 30


def test_nearly_dependent_rows_take_the_same_svd():
    """Rows too close to dependent for the closed form: both paths take the one SVD."""
    rng = np.random.default_rng(9)
    builder, d = _builder(), np.ones(3)
    tasks = (Task("speed", [[1.0, 0.0, 0.0]], [0.3], 1, 1.0),
             Task("course", [[1.0, 1e-6, 0.0]], [0.2], 1, 1.0),
             Task("orientation", [[0.0, 0.0, 1.0]], [0.1], 2, 1.0))
    workspace = ProblemWorkspace(builder, tasks, np.zeros(3), GEOMETRY, np.zeros(3), d,
                                 get("pinv-zeta"))
    bias = rng.normal(size=3)
    forces, _ = workspace.allocate(tasks, bias, np.zeros(3))
    reference = get("pinv-zeta").allocate(builder.build(tasks, bias, GEOMETRY, np.zeros(3), d))
    np.testing.assert_array_equal(forces, reference.forces)


def test_unusual_data_goes_back_to_the_general_path():
    rng = np.random.default_rng(5)
    builder, d = _builder(), np.ones(3)
    workspace = ProblemWorkspace(builder, _stack(rng), np.zeros(3), GEOMETRY, np.zeros(3), d,
                                 get("pinv-zeta"))
    tasks = _stack(rng)
    assert workspace.allocate(tasks, np.array([np.nan, 0.0, 0.0]), np.zeros(3)) is None
    huge = (Task("speed", [[1.0, 0.0, 0.0]], [1e120], 1, 1.0),) + tasks[1:]
    assert workspace.allocate(huge, np.zeros(3), np.zeros(3)) is None
    zero = tuple(Task(t.name, 0.0 * t.S, t.target, t.priority, t.weight) for t in tasks)
    assert workspace.allocate(zero, np.zeros(3), np.zeros(3)) is None


def test_the_fused_step_stays_off_for_a_subclass_or_other_allocators():
    rng = np.random.default_rng(2)

    class Custom(PinvZeta):
        pass

    for allocator in (Custom(), get("wls"), get("hqp")):
        workspace = ProblemWorkspace(_builder(), _stack(rng), np.zeros(3), GEOMETRY,
                                     np.zeros(3), np.ones(3), allocator)
        assert workspace.fused is None


@pytest.mark.parametrize("lost_at", [None, 0.3])
def test_the_controller_matches_the_records_path(lost_at):
    """Controller with pinv-zeta, fused step against the records path, a thruster lost midway."""
    from varact.control import Controller
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import crab3

    def controller(records):
        vehicle = crab3()
        follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                                orientation=FixedHeading(0.3))
        return Controller(vehicle, follower, "pinv-zeta", records=records)

    fast, full = controller(False), controller(True)
    state = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])
    for k in range(60):
        t = 0.01 * k
        d = np.array([0.0 if lost_at is not None and t >= lost_at else 1.0, 1.0, 1.0])
        state = state + np.array([0.03, 0.02, 0.004, 0.001, 0.002, 0.001])
        a, b = fast.step(t, state, d), full.step(t, state, d)
        np.testing.assert_array_equal(a.forces, b.forces)
        assert a.law == b.law
        np.testing.assert_allclose(a.tasks.residuals, b.tasks.residuals, rtol=0, atol=1e-12)
    assert isinstance(fast._workspace.fused, FusedPinvZeta)
    assert fast.allocator.stats["calls"] == 60
