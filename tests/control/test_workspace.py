"""The refilled problem is the problem the builder would build from the same inputs."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from varact.allocation import ProblemBuilder, get
from varact.control.workspace import ProblemWorkspace
from varact.errors import ValidationError
from varact.guidance.tasks import Task

FIELDS = ("G", "target", "Gs", "lo", "hi", "lo_x", "hi_x", "fixed_forces", "free", "e_x", "c_x",
          "row_weights", "row_levels", "held", "Gn", "tn")


def _stack(rng, order):
    tasks = {
        "speed": Task("speed", rng.normal(size=(1, 3)), rng.normal(size=1), 1, 1.0),
        "course": Task("course", rng.normal(size=(1, 3)), rng.normal(size=1), 1, 2.0),
        "orientation": Task("orientation", [[0.0, 0.0, 1.0]], rng.normal(size=1), 2, 1.0),
    }
    return tuple(tasks[name] for name in order)


@pytest.mark.parametrize("order", [("speed", "course", "orientation"),
                                   ("orientation", "speed", "course")])
@pytest.mark.parametrize("d", [[1.0, 1.0, 1.0], [0.0, 0.7, 1.0]])
def test_refill_equals_a_fresh_build(order, d):
    rng = np.random.default_rng(3)
    d = np.array(d)
    geometry = np.array([[0.0, 0.866, -0.866], [-1.0, 0.5, 0.5], [-1.0, -1.0, -1.0]])
    A = geometry * d
    builder = ProblemBuilder(-np.full(3, 2.0), np.full(3, 2.0), M=np.diag([1.2, 1.5, 0.8]),
                             rate_limits=np.full(3, 20.0), dt=0.01, effort="efficiency",
                             effort_linear=0.1)
    previous = rng.uniform(-2, 2, 3)
    workspace = ProblemWorkspace(builder, _stack(rng, order), rng.normal(size=3), A, previous,
                                 d)
    qp_refilled, qp_fresh = get("qp"), get("qp")  # each with its own warm-start history
    for _ in range(20):
        tasks = _stack(rng, order)
        bias = rng.normal(size=3)
        previous = rng.uniform(-2.5, 2.5, 3)  # sometimes outside the bounds: conflict notes
        fresh = builder.build(tasks, bias, A, previous, d)
        refilled = workspace.refill(tasks, bias, previous)
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(refilled, name), getattr(fresh, name), name)
        assert refilled.h_ref == fresh.h_ref and refilled.notes == fresh.notes
        assert refilled.levels == fresh.levels and refilled.level_rows == fresh.level_rows
        for a, b in zip(refilled.tasks, fresh.tasks, strict=True):
            assert a.name == b.name
            np.testing.assert_array_equal(a.G, b.G)
            np.testing.assert_array_equal(a.target, b.target)
        np.testing.assert_array_equal(qp_refilled.allocate(refilled).forces,
                                      qp_fresh.allocate(fresh).forces)


def _assert_same_problem(refilled, fresh):
    for name in FIELDS + ("ts", "squares", "row_norms_squared"):
        np.testing.assert_array_equal(getattr(refilled, name), getattr(fresh, name), name)
    assert refilled.h_ref == fresh.h_ref and refilled.notes == fresh.notes
    assert refilled.task_exponent == fresh.task_exponent
    assert refilled.structure == fresh.structure


@pytest.mark.parametrize("seed", range(6))
def test_refill_equals_a_fresh_build_on_random_structures(seed):
    """Random sizes, priorities, weights and orders; task scales from 1e-305 to 1e200."""
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(3, 7))
    d = rng.choice([1.0, 0.5, 0.1], size=n)
    if seed % 2:
        d[rng.integers(n)] = 0.0
    geometry = rng.normal(size=(3, n))
    A = geometry * d
    rates = {} if seed % 3 == 0 else {"rate_limits": rng.uniform(5.0, 50.0, n), "dt": 0.02}
    builder = ProblemBuilder(-rng.uniform(0.5, 3.0, n), rng.uniform(0.5, 3.0, n),
                             M=np.diag(rng.uniform(0.5, 2.0, 3)), effort="efficiency", **rates)
    layout = [(f"task{i}", int(rng.integers(1, 3)), int(rng.integers(0, 3)),
               float(rng.choice([1.0, 2.0]))) for i in range(int(rng.integers(1, 4)))]
    scale = [1.0, 1e-200, 1e200, 1e-305][seed % 4]  # 1e-305: past the exact-product range

    def stack():
        return tuple(Task(name, rng.normal(size=(k, 3)) * scale, rng.normal(size=k) * scale,
                          priority, weight) for name, k, priority, weight in layout)

    previous = rng.uniform(-2, 2, n)
    workspace = ProblemWorkspace(builder, stack(), rng.normal(size=3), A, previous, d)
    hot, general = get("qp"), get("qp")
    for _ in range(15):
        tasks, bias = stack(), rng.normal(size=3)
        previous = rng.uniform(-3.0, 3.0, n)
        fresh = builder.build(tasks, bias, A, previous, d)
        refilled = workspace.refill(tasks, bias, previous)
        _assert_same_problem(refilled, fresh)
        np.testing.assert_array_equal(hot.allocate(refilled).forces,
                                      general.allocate(fresh).forces)


def test_a_refill_refuses_what_a_build_refuses():
    """A target far beyond what any force produces is refused by both, naming the task."""
    builder = ProblemBuilder(-np.full(3, 2.0), np.full(3, 2.0), M=np.eye(3))
    A = np.array([[0.0, 0.866, -0.866], [-1.0, 0.5, 0.5], [-1.0, -1.0, -1.0]])
    ones = np.ones(3)

    def stack(goal):
        return (Task("speed", [[1.0, 0.0, 0.0]], [goal], 1, 1.0),)

    workspace = ProblemWorkspace(builder, stack(0.5), np.zeros(3), A, None, ones)
    for goal in (1e120, -1e300):
        with pytest.raises(ValidationError, match="speed") as built:
            builder.build(stack(goal), np.zeros(3), A, None, ones)
        with pytest.raises(ValidationError, match="speed") as refilled:
            workspace.refill(stack(goal), np.zeros(3), None)
        assert str(refilled.value) == str(built.value)
    # and the workspace still refills afterwards
    _assert_same_problem(workspace.refill(stack(0.25), np.zeros(3), None),
                         builder.build(stack(0.25), np.zeros(3), A, None, ones))


def test_a_pickled_refilled_problem_refills_like_a_fresh_one():
    rng = np.random.default_rng(7)
    d = np.array([1.0, 0.0, 0.6])
    A = np.array([[0.0, 0.866, -0.866], [-1.0, 0.5, 0.5], [-1.0, -1.0, -1.0]]) * d
    builder = ProblemBuilder(-np.full(3, 2.0), np.full(3, 2.0), M=np.eye(3),
                             rate_limits=np.full(3, 20.0), dt=0.01)
    workspace = ProblemWorkspace(builder, _stack(rng, ("speed", "course", "orientation")),
                                 np.zeros(3), A, np.zeros(3), d)
    workspace.refill(_stack(rng, ("speed", "course", "orientation")), np.zeros(3), np.zeros(3))
    copy = pickle.loads(pickle.dumps(workspace.problem))
    for _ in range(3):
        tasks, bias, previous = (_stack(rng, ("speed", "course", "orientation")),
                                 rng.normal(size=3), rng.uniform(-2, 2, 3))
        # write this step's rows into the copy's own stacked arrays, as the workspace does
        copy.G[...] = workspace.refill(tasks, bias, previous).G
        copy.target[...] = workspace.problem.target
        copy._refresh(previous)
        _assert_same_problem(copy, builder.build(tasks, bias, A, previous, d))


def test_structures_with_per_row_weights_compare():
    """A task weighted row by row (an array) makes a structure ``==`` can still compare."""
    from varact.control.workspace import structure_of

    S = np.eye(3)[:2]
    first = (Task("course", S, np.zeros(2), priority=1, weight=np.array([1.0, 2.0])),)
    same = (Task("course", S, np.ones(2), priority=1, weight=np.array([1.0, 2.0])),)
    other = (Task("course", S, np.zeros(2), priority=1, weight=np.array([1.0, 3.0])),)
    assert structure_of(first) == structure_of(same)
    assert structure_of(first) != structure_of(other)
    assert structure_of(first) != structure_of((Task("course", S, np.zeros(2), priority=1),))


def test_a_law_weight_changed_between_steps_gives_a_new_problem_structure():
    """The law's reused task objects: a changed weight is a new structure (a new problem)."""
    from varact.control import Controller
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import crab3

    def run(change_at):
        vehicle = crab3()
        follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                                orientation=FixedHeading(0.3))
        controller = Controller(vehicle, follower, "qp")
        state = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])
        forces = []
        for k in range(20):
            if k == change_at:
                follower.law_c.weights = (1.0, 1.0, 50.0)
            state = state + np.array([0.03, 0.02, 0.004, 0.001, 0.002, 0.001])
            forces.append(controller.step(0.01 * k, state).forces)
            if k == 5:
                first = controller._workspace
        return np.array(forces), first, controller._workspace

    plain, kept, same = run(None)
    changed, before, after = run(10)
    assert same is kept and after is not before  # a new workspace for the new weights
    assert after.structure != before.structure
    # the new weights shift the balance against the small effort term: the forces move (by
    # far more than round-off; every row is attainable here, so not by much)
    np.testing.assert_array_equal(changed[:10], plain[:10])
    assert np.abs(changed[10:] - plain[10:]).max() > 1e-8
    # and they are what a fresh problem of those weights gives (the records path)
    vehicle = crab3()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                            orientation=FixedHeading(0.3))
    full = Controller(vehicle, follower, "qp", records=True)
    state = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])
    for k in range(20):
        if k == 10:
            follower.law_c.weights = (1.0, 1.0, 50.0)
        state = state + np.array([0.03, 0.02, 0.004, 0.001, 0.002, 0.001])
        np.testing.assert_array_equal(full.step(0.01 * k, state).forces, changed[k])


@pytest.mark.parametrize("allocator", ["qp", "pinv-zeta", "wls", "hqp"])
@pytest.mark.parametrize("effort_linear", [0.0, 0.05])
def test_a_weakening_thruster_keeps_the_workspace_and_the_forces_of_a_fresh_build(
        allocator, effort_linear):
    """d ramps down every step (same lost set): the workspace takes each new d in place.

    The forces are those of the records path (a new problem from ProblemBuilder.build every
    step) to the last bit, through the ramp and past the step where the thruster is lost (a new
    lost set: a new workspace).
    """
    from varact.control import Controller
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import crab3

    def controller(records):
        vehicle = crab3()
        follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                                orientation=FixedHeading(0.3))
        return Controller(vehicle, follower, allocator, records=records,
                          effort_linear=effort_linear)

    fast, full = controller(False), controller(True)
    state = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])
    workspaces = []
    for k in range(50):
        d = np.array([max(0.0, 1.0 - 0.025 * k), 1.0, 1.0])  # 0 from k = 40 on
        state = state + np.array([0.03, 0.02, 0.004, 0.001, 0.002, 0.001])
        a, b = fast.step(0.01 * k, state, d), full.step(0.01 * k, state, d)
        np.testing.assert_array_equal(a.forces, b.forces)
        assert a.law == b.law and a.status == b.status
        np.testing.assert_allclose(a.tasks.residuals, b.tasks.residuals, rtol=0, atol=1e-12)
        workspaces.append(fast._workspace)
    # one workspace while the thruster weakens; the selector drops the orientation task at
    # d_1 = 5 % (k = 38: a new structure) and the thruster is lost at k = 40 (a new lost set)
    assert len({id(w) for w in workspaces[:38]}) == 1
    assert workspaces[39] is not workspaces[37] and workspaces[40] is not workspaces[39]
    assert workspaces[45] is not workspaces[30]
    if allocator == "qp" and effort_linear == 0.0:
        assert workspaces[30].fused is not None
    if allocator == "qp" and effort_linear > 0.0:  # d < 1 turns the L1 effort on: no fused step
        assert workspaces[30].fused is None
