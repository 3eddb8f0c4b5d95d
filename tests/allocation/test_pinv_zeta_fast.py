"""pinv-zeta's fast path (rank reused between faults, LAPACK's SVD called directly) is exact."""

from __future__ import annotations

import numpy as np

from varact import allocation as al

from .helpers import CRAB3


def _problem(d, targets):
    A = CRAB3 * np.asarray(d, dtype=float)
    return al.AllocationProblem(
        [al.Task("p", A[:2], targets[:2], 1), al.Task("o", A[2:], targets[2:], 2)],
        -np.ones(3), np.ones(3), actuation=A)


def test_one_allocator_over_a_sequence_equals_a_fresh_one_per_problem():
    rng = np.random.default_rng(12)
    efficiencies = [[1, 1, 1], [1, 1, 1], [0.6, 1, 1], [0.6, 1, 1], [0, 1, 1], [0, 1, 1],
                    [1, 1, 1], [0.6, 1, 1], [0, 0, 1], [1, 0.3, 1]]
    reused = al.get("pinv-zeta")
    for d in efficiencies:
        for _ in range(3):  # the same actuation, new targets: the rank is reused
            problem = _problem(d, rng.normal(size=3))
            got = reused.allocate(problem)
            fresh = al.get("pinv-zeta").allocate(problem)
            assert np.array_equal(got.forces, fresh.forces)
            assert got.info["rank"] == fresh.info["rank"]
            k = {3: 3, 2: 2}.get(fresh.info["rank"], 0)
            want = np.linalg.pinv(problem.G[:k]) @ problem.target[:k] if k else np.zeros(3)
            np.testing.assert_allclose(got.forces, want, rtol=1e-12, atol=1e-12)
    reused.reset()
    problem = _problem([0.6, 1, 1], [0.1, 0.2, 0.3])
    assert np.array_equal(reused.allocate(problem).forces,
                          al.get("pinv-zeta").allocate(problem).forces)


def test_the_pseudo_inverse_is_numpys_on_random_and_rank_deficient_matrices():
    from varact.allocation.pinv_zeta import _pinv_solve

    rng = np.random.default_rng(3)
    for shape in ((1, 3), (2, 3), (3, 3), (2, 2), (3, 6), (3, 8)):
        for _ in range(50):
            matrix = rng.normal(size=shape) * rng.uniform(0.01, 100.0, (1, shape[1]))
            if rng.random() < 0.3 and shape[0] > 1:  # a dependent row: numpy's cutoff drops it
                matrix[-1] = rng.normal() * matrix[0]
            rhs = rng.normal(size=shape[0])
            want = np.linalg.pinv(matrix) @ rhs
            np.testing.assert_allclose(_pinv_solve(matrix, rhs), want, rtol=1e-10,
                                       atol=1e-12 * np.abs(want).max())
