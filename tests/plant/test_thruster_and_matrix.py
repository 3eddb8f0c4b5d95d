import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from varact.plant import (
    Thruster,
    actuation_matrix,
    crab3,
    effective_actuation_matrix,
    supply_vessel,
    twin_propeller,
)

S3 = math.sqrt(3) / 2
# reference-data.md prints 0.866 for sqrt(3)/2.
CRAB3_REFERENCE = np.array([[0.0, S3, -S3], [-1.0, 0.5, 0.5], [-1.0, -1.0, -1.0]])


def test_crab3_matrix_matches_reference():
    np.testing.assert_allclose(crab3().geometry, CRAB3_REFERENCE, atol=1e-12, rtol=0)


def test_crab3_rank_and_single_loss_leaves_two_non_colinear():
    geometry = crab3().geometry
    assert np.linalg.matrix_rank(geometry) == 3
    for lost in range(3):
        d = np.ones(3)
        d[lost] = 0.0
        A = effective_actuation_matrix(geometry, d)
        assert np.linalg.matrix_rank(A) == 2
        assert np.linalg.matrix_rank(A[:2]) == 2  # condition (13): non-colinear pair


def test_twin_propeller_columns_match_reference():
    np.testing.assert_allclose(twin_propeller().geometry,
                               [[1, 1], [0, 0], [0.395, -0.395]], atol=1e-15)


def test_supply_vessel_columns():
    geometry = supply_vessel().geometry
    np.testing.assert_allclose(geometry[0], [0, 0, 0, 0, 1, 1], atol=1e-12)
    np.testing.assert_allclose(geometry[1], [1, 1, 1, 1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(geometry[2, :4], [30, 22, -22, -30], atol=1e-12)
    # y = -8 pushing ahead: N = -y * 1 = +8 (see the preset's docstring note)
    np.testing.assert_allclose(geometry[2, 4:], [8, -8], atol=1e-12)


def test_moment_is_cross_product_of_position_and_force():
    thruster = Thruster(0.7, -1.3, 0.4, f_min=-1, f_max=1)
    position = np.array([0.7, -1.3, 0.0])
    force = np.array([math.cos(0.4), math.sin(0.4), 0.0])
    assert thruster.column[2] == pytest.approx(np.cross(position, force)[2], abs=1e-15)


@settings(max_examples=60, deadline=None)
@given(
    radius=st.floats(0.0, 10.0),
    bearing=st.floats(-math.pi, math.pi),
    gamma=st.floats(-math.pi, math.pi),
)
def test_polar_and_cartesian_constructors_agree(radius, bearing, gamma):
    polar = Thruster.from_polar(radius, bearing, gamma, f_min=-1, f_max=1)
    alpha = bearing + gamma
    cartesian = Thruster(radius * math.cos(bearing), radius * math.sin(bearing), alpha,
                         f_min=-1, f_max=1)
    np.testing.assert_allclose(polar.column, cartesian.column, atol=1e-12)
    # the report's torque arm: L sin(gamma)
    assert polar.column[2] == pytest.approx(radius * math.sin(gamma), abs=1e-12)


def test_effective_matrix_scales_columns():
    geometry = crab3().geometry
    d = np.array([0.0, 0.5, 1.0])
    A = effective_actuation_matrix(geometry, d)
    np.testing.assert_array_equal(A[:, 0], 0.0)
    np.testing.assert_allclose(A[:, 1], 0.5 * geometry[:, 1])
    np.testing.assert_allclose(A[:, 2], geometry[:, 2])


def test_thruster_is_immutable():
    thruster = Thruster(0, 0, 0, f_min=-1, f_max=1)
    with pytest.raises(AttributeError):
        thruster.f_max = 3.0


def test_actuation_matrix_rejects_empty_and_non_thrusters():
    with pytest.raises(ValueError, match="thrusters"):
        actuation_matrix([])
    with pytest.raises(ValueError, match=r"thrusters\[1\]"):
        actuation_matrix([Thruster(0, 0, 0, f_min=-1, f_max=1), "T2"])
