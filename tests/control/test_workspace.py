"""The refilled problem is the problem the builder would build from the same inputs."""

from __future__ import annotations

import numpy as np
import pytest

from varact.allocation import ProblemBuilder, get
from varact.control.workspace import ProblemWorkspace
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
