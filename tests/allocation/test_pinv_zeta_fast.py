"""pinv-zeta's fast path (rank reused between faults, LAPACK's SVD called directly) is exact."""

from __future__ import annotations

from fractions import Fraction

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


def _exact_min_norm(matrix, rhs):
    """``G^T (G G^T)^-1 t`` in exact rational arithmetic (G of full row rank), as floats."""
    G = [[Fraction(v) for v in row] for row in matrix]
    k = len(G)
    system = [[sum(a * b for a, b in zip(G[i], G[j], strict=True)) for j in range(k)]
              + [Fraction(rhs[i])] for i in range(k)]
    for c in range(k):  # Gauss-Jordan on the Gram matrix
        pivot = next(r for r in range(c, k) if system[r][c] != 0)
        system[c], system[pivot] = system[pivot], system[c]
        for r in range(k):
            if r != c:
                f = system[r][c] / system[c][c]
                system[r] = [x - f * y for x, y in zip(system[r], system[c], strict=True)]
    y = [system[i][k] / system[i][i] for i in range(k)]
    return np.array([float(sum(G[i][j] * y[i] for i in range(k))) for j in range(3)])


def test_the_closed_form_is_the_exact_minimum_norm_solution_to_round_off():
    from varact.allocation.pinv_zeta import (
        _CLOSED_FORM_RATIO,
        _closed_form,
        _pinv_solve,
        _thin_svd,
    )

    rng = np.random.default_rng(21)
    used = 0
    for rows in (1, 2, 3):
        for _ in range(600):
            # rows and columns of very different lengths, sometimes a lost thruster's column
            matrix = rng.normal(size=(rows, 3)) * rng.uniform(1e-3, 1e3, (rows, 1)) \
                * rng.uniform(0.05, 20.0, (1, 3))
            if rng.random() < 0.2:
                matrix[:, rng.integers(3)] = 0.0
            rhs = rng.normal(size=rows)
            got = _closed_form(matrix.tolist(), rhs.tolist())
            if got is None:  # only nearly dependent rows are left to the SVD
                unit = matrix / np.linalg.norm(matrix, axis=1, keepdims=True)
                assert np.linalg.svd(unit, compute_uv=False)[-1] < 10 * _CLOSED_FORM_RATIO
                continue
            used += 1
            exact = _exact_min_norm(matrix.tolist(), rhs.tolist())
            scale = np.abs(exact).max()
            assert np.abs(np.array(got) - exact).max() <= 1e-13 * scale
            assert np.array_equal(_pinv_solve(matrix, rhs), got)
            # the SVD (the general path) agrees to its own, larger, round-off
            u, sv, vt = _thin_svd(matrix)
            assert np.abs(vt.T @ ((u.T @ rhs) / sv) - exact).max() <= 1e-11 * scale
    assert used > 1500
