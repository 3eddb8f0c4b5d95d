"""Smooth degradation: sweep d_1 from 1 to 0 in 1000 steps on crab3 with +-2 N limits."""

from __future__ import annotations

import numpy as np

from varact import allocation as al

from .helpers import CRAB3

D_SWEEP = np.linspace(1.0, 0.0, 1001)
LIMIT = 2.0

#: Stated Lipschitz bounds, N per step of 0.001 in d_1 (measured about 4x below these).
QP_STEP_BOUND = 0.01
HQP_STEP_BOUND = 0.01
#: Stated bound on the weighted qp's path residual: the effort (1e-8 relative to the priority-1
#: block) no longer pulls it; the orientation level (1/gamma) does where they conflict.
WEIGHTED_PATH_BOUND = 1e-3


def crab(d1, orientation=True):
    d = np.array([d1, 1.0, 1.0])
    A = CRAB3 * d
    tasks = [al.Task("path", A[:2], [0.3, -0.2], 1)]
    if orientation:
        tasks.append(al.Task("orient", A[2:], [0.5], 2))
    weight, _ = al.efficiency_effort(d)  # commanded force priced once (the rows carry d)
    return al.AllocationProblem(
        tasks, -LIMIT * np.ones(3), LIMIT * np.ones(3), efficiency=d, effort_weight=weight
    )


def sweep(name, orientation=True, **options):
    allocator = al.get(name, **options)
    results = [allocator.allocate(crab(d, orientation)) for d in D_SWEEP]
    forces = np.array([r.forces for r in results])
    path = np.array([np.abs(r.residual["path"]).max() for r in results])
    return forces, path, results


def test_qp_degrades_smoothly():
    forces, path, results = sweep("qp")
    assert np.abs(forces).max() <= LIMIT
    # the effort only breaks ties, so as d_1 -> 0 the weak thruster's command grows like 1 / d_1
    # for the orientation level until it saturates (as with hqp), and drops to 0 at the loss;
    # its useful force d_1 f_1, and the healthy thrusters' commands, are Lipschitz throughout
    useful = forces * np.column_stack([D_SWEEP, np.ones_like(D_SWEEP), np.ones_like(D_SWEEP)])
    assert np.abs(np.diff(useful, axis=0)).max() <= QP_STEP_BOUND
    assert path.max() <= WEIGHTED_PATH_BOUND  # the path stays attainable over the whole sweep
    assert forces[-1, 0] == 0.0
    assert all(r.status == "optimal" for r in results)


def test_hqp_degrades_smoothly_and_keeps_the_path_exact():
    forces, path, _ = sweep("hqp", orientation=False)
    assert np.abs(forces).max() <= LIMIT
    assert np.abs(np.diff(forces, axis=0)).max() <= HQP_STEP_BOUND
    assert path.max() <= 1e-7
    # with the orientation level too, the path stays exact and the forces in the limits; the
    # weak thruster's command then saturates for orientation (strict priority) and drops to 0
    # at the loss, but its useful force d_1 f_1 changes by at most the stated bound
    forces, path, results = sweep("hqp", orientation=True)
    assert path.max() <= 1e-7 and np.abs(forces).max() <= LIMIT
    useful = forces * np.column_stack([D_SWEEP, np.ones_like(D_SWEEP), np.ones_like(D_SWEEP)])
    assert np.abs(np.diff(useful, axis=0)).max() <= HQP_STEP_BOUND
    assert forces[-1, 0] == 0.0


def test_record_what_pinv_zeta_does(capsys):
    forces, path, results = sweep("pinv-zeta")
    steps = np.abs(np.diff(forces, axis=0)).max(axis=1)
    switch = int(np.argmax(steps))
    before = np.abs(forces[:-1]).max()
    with capsys.disabled():
        print(
            f"\n[pinv-zeta sweep] max |f| before the rank switch {before:.1f} N "
            f"(limit {LIMIT} N) at d_1 = {D_SWEEP[-2]:.3f}; jump of {steps[switch]:.1f} N at the "
            f"switch d_1 = {D_SWEEP[switch]:.3f} -> {D_SWEEP[switch + 1]:.3f}; "
            f"rank {results[switch].info['rank']} -> {results[switch + 1].info['rank']}"
        )
    assert before > 10 * LIMIT  # unbounded as d_1 -> 0 (it ignores the limits)
    assert switch == len(D_SWEEP) - 2  # the jump is at the rank switch (d_1 = 0)
    assert results[-1].info["rank"] == 2 and path.max() < 1e-9
