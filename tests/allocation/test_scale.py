"""Scale: the solution does not depend on the units of the tasks (L1 effort, extreme scales)."""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation as al

from .helpers import geometry

FIVE = geometry([0.3, 1.9, -2.2, 0.9, -0.7], [-1.0, -0.5, 0.2, 0.8, 1.0],
                [0.4, -0.6, 0.5, -0.3, 0.1])


def build(factor, **kwargs):
    A = FIVE * factor
    tasks = [al.Task("path", A[:2], np.array([0.8, -0.5]) * factor, 1),
             al.Task("orient", A[2:], [0.3 * factor], 2)]
    return al.AllocationProblem(tasks, -2 * np.ones(5), 2 * np.ones(5), **kwargs)


@pytest.mark.parametrize(("name", "options"), [
    ("qp", {"solver": "daqp"}), ("qp", {"solver": "quadprog"}), ("wls", {}),
    ("hqp", {"solver": "daqp"}), ("hqp", {"solver": "quadprog"}),
])
def test_l1_effort_is_relative_to_the_task_scale(name, options):
    linear = [0.0, 0.3, 0.05, 0.4, 0.0]
    base = al.get(name, **options).allocate(build(1.0, effort_linear=linear))
    small = al.get(name, **options).allocate(build(1e-6, effort_linear=linear))
    assert base.status == small.status == "optimal"
    np.testing.assert_allclose(small.forces, base.forces, atol=1e-7)
    # and the L1 term acts at both scales: a force is switched off exactly
    assert (base.forces == 0).any()
