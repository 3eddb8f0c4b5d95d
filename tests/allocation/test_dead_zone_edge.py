"""Dead-zone edges: an optimum on the edge produces thrust (issue 10, item 3).

The allocators work in ``x = f / s``; an optimum on the edge ``x = z / s`` used to come back one
ulp below ``z`` for about 5 % of the (z, s) pairs, and the actuator then produced nothing.
"""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation as al
from varact.plant import ActuatorModel, Thruster

ALLOCATORS = ("qp", "wls", "hqp")
Z = 0.4386380406105091


def one_thruster(z, lower, upper, target):
    return al.AllocationProblem([al.Task("t", [[1.0]], [target])], [lower], [upper],
                                dead_zones=[z])


def produced(force, z, lower, upper):
    thruster = Thruster.from_polar(1.0, 0.0, 0.0, f_min=lower, f_max=upper, dead_zone=z)
    return ActuatorModel([thruster]).apply([force]).thrust[0]


@pytest.mark.parametrize("name", ALLOCATORS)
@pytest.mark.parametrize(("lower", "upper"), [(-2.8973, 2.9549), (-2.8973, 2.8973)])
def test_issue_reproducer_edge_is_exactly_z(name, lower, upper):
    # target 0.7 z: the optimum is on the edge (0.3 z away) rather than off (0.7 z away)
    result = al.get(name).allocate(one_thruster(Z, lower, upper, 0.7 * Z))
    assert result.forces[0] == Z
    assert produced(result.forces[0], Z, lower, upper) == Z


@pytest.mark.parametrize("name", ALLOCATORS)
def test_edge_exact_for_many_zone_scale_pairs(name):
    rng = np.random.default_rng(2026)
    allocator = al.get(name)
    lost = []
    for _ in range(150):
        z = float(rng.uniform(0.01, 1.0))
        upper = float(rng.uniform(1.1, 5.0))
        lower = -float(rng.uniform(1.1, 5.0))
        sign = 1.0 if rng.random() < 0.5 else -1.0
        result = allocator.allocate(one_thruster(z, lower, upper, sign * 0.7 * z))
        f = result.forces[0]
        if f != sign * z or produced(f, z, lower, upper) != sign * z:
            lost.append((z, lower, upper, f))
    assert not lost, lost[:3]


def test_edge_snapping_respects_the_rate_window():
    from varact.dead_zone import inside_dead_zone, snap_to_edge

    z = np.array([0.11, 0.11, 0.11])
    f = np.array([0.11 * (1 - 1e-12), 0.05, -0.11 * (1 + 1e-12)])
    np.testing.assert_array_equal(snap_to_edge(f, z), [0.11, 0.05, -0.11])
    # the edge lies outside the window [.., 0.1099999]: unchanged (the window wins)
    assert snap_to_edge(f[:1], z[:1], upper=[0.1099999])[0] == f[0]
    np.testing.assert_array_equal(inside_dead_zone([0.0, 0.11, np.nextafter(0.11, 0)], 0.11),
                                  [False, False, True])
