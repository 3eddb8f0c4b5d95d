"""The selector's direct SVD helpers against ``numpy.linalg.svd``, bit for bit."""

import numpy as np
import pytest

import varact.guidance._svd as svd


def _matrices():
    rng = np.random.default_rng(12)
    for shape in ((2, 1), (2, 2), (2, 3), (2, 6), (3, 3), (3, 4), (3, 8), (1, 3)):
        for _ in range(40):
            yield rng.standard_normal(shape) * np.exp(rng.uniform(-6.0, 6.0))
        yield np.zeros(shape)
        rank_one = np.outer(rng.standard_normal(shape[0]), rng.standard_normal(shape[1]))
        yield rank_one
        yield rank_one[:, ::-1]  # not contiguous


def test_singular_values_and_reduced_svd_are_numpy_s_bit_for_bit():
    for matrix in _matrices():
        want = np.linalg.svd(matrix, compute_uv=False)
        assert svd.singular_values(matrix).tobytes() == want.tobytes()
        got = svd.reduced_svd(matrix)
        for part, other in zip(got, np.linalg.svd(matrix, full_matrices=False), strict=True):
            assert part.shape == other.shape and part.tobytes() == other.tobytes()


def test_a_result_that_did_not_converge_is_left_to_numpy(monkeypatch):
    calls = []

    def unconverged(matrix, signature):
        calls.append(signature)
        width = min(matrix.shape)
        nan = np.full(width, np.nan)
        if signature == "d->d":
            return nan
        return np.full((matrix.shape[0], width), np.nan), nan, np.full((width, matrix.shape[1]),
                                                                        np.nan)

    monkeypatch.setattr(svd, "_VALUES", unconverged)
    monkeypatch.setattr(svd, "_REDUCED", unconverged)
    matrix = np.array([[1.0, 2.0, 0.5], [0.0, 1.0, -1.0]])
    assert np.array_equal(svd.singular_values(matrix), np.linalg.svd(matrix, compute_uv=False))
    assert np.array_equal(svd.reduced_svd(matrix)[1], np.linalg.svd(matrix)[1])
    assert calls == ["d->d", "d->ddd"]


@pytest.mark.skipif(svd._VALUES is None, reason="NumPy without the SVD ufuncs")
def test_the_helpers_call_the_ufuncs_of_numpy_linalg_svd():
    from numpy.linalg import _umath_linalg

    assert svd._VALUES is _umath_linalg.svd and svd._REDUCED is _umath_linalg.svd_s
