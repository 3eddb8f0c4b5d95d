"""Linearised path-error dynamics (control.linearize on the I/O systems) against closed forms."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from varact.guidance import AlongPath, Circle, Line, PathFollower, Spline
from varact.interop import (
    closed_form_poles,
    error_iosystem,
    gains_from_specs,
    linearised_path_errors,
)
from varact.plant import crab3, seed_auv
from varact.sim.reproduction import colinear_auv

LINE = Line((0.0, 0.0), (100.0, 0.0))
CIRCLE = Circle((0.0, 0.0), 5.0)
PATHS = {"line": LINE, "circle R=5": CIRCLE}
#: default gains: k_nu = k_psi = 2, k1 = 2, k0 = 1 (law C orientation, C' course), k_s = 1,
#: theta_a = pi/2, k_delta = 1, nu_ref = 1
A = 0.5 * math.pi


def _poles(system):
    return np.sort_complex(control.poles(system))


def _match(found, expected, tol):
    """Each expected pole has a found one within tol (one-to-one, sorted)."""
    found = list(found)
    for pole in expected:
        index = int(np.argmin(np.abs(np.array(found) - pole)))
        assert abs(found[index] - pole) < tol, (found, expected)
        found.pop(index)
    assert not found


def _along_track_pair(kappa, nu=1.0, k_s=1.0, a=A):
    # s1_dot = -k_s s1 + kappa nu y1, y1_dot = -kappa nu s1 - nu a y1 (+ nu chi)
    return np.roots([1.0, k_s + nu * a, k_s * nu * a + (kappa * nu) ** 2])


@pytest.mark.parametrize("name", PATHS)
@pytest.mark.parametrize("make_vehicle", [crab3, seed_auv], ids=["crab3", "seed AUV"])
def test_law_c_rank3_poles_are_the_closed_forms(name, make_vehicle):
    path = PATHS[name]
    vehicle = make_vehicle()
    follower = PathFollower(path, vehicle.dynamics, orientation=AlongPath())
    linear = linearised_path_errors(vehicle, path, follower)
    assert isinstance(linear, control.StateSpace)
    assert linear.state_labels == ["s1", "y1", "chi", "speed_error", "heading_error", "r"]
    kappa = path.evaluate(0.0).curvature
    # -k_nu, -k_psi, double pole at -1 (k1 = 2, k0 = 1), the s1/y1 pair
    expected = [-2.0, -2.0, -1.0, -1.0, *_along_track_pair(kappa)]
    found = _poles(linear)
    print(f"law C rank 3, {vehicle.name}, {name}: {np.round(found, 6)} vs {np.round(expected, 6)}")
    _match(found, expected, 1e-3)  # the double pole splits by ~sqrt(finite-difference error)
    np.testing.assert_allclose(np.poly(linear.A), np.poly(expected), atol=1e-5)
    assert np.all(found.real < 0)


@pytest.mark.parametrize("name", PATHS)
@pytest.mark.parametrize("make_vehicle", [crab3, seed_auv], ids=["crab3", "seed AUV"])
def test_law_c_rank2_path_errors_are_the_closed_forms_and_the_heading_is_internal(
        name, make_vehicle):
    path = PATHS[name]
    vehicle = make_vehicle()
    d = [0.0, 1.0, 1.0]  # T1 lost: two non-colinear thrusters, rank 2
    linear = linearised_path_errors(vehicle, path, "auto", efficiency=d)
    assert linear.state_labels == ["s1", "y1", "chi", "speed_error"]
    kappa = path.evaluate(0.0).curvature
    expected = [-2.0, -2.0, *_along_track_pair(kappa)]
    found = _poles(linear)
    print(f"law C rank 2, {vehicle.name}, {name}: {np.round(found, 6)}")
    _match(found, expected, 1e-5)
    assert np.all(found.real < 0)
    if name == "line" and vehicle.name == "crab3":
        # frictionless and uncontrolled: the heading and r stay where they are (poles at 0)
        full = linearised_path_errors(vehicle, path, "auto", efficiency=d, internal=True)
        internal = [p for p in _poles(full) if abs(p) < 1e-5]
        assert len(internal) == 2


@pytest.mark.parametrize("name", ["line", "circle R=10"])
def test_law_c_prime_poles_are_the_closed_forms_plus_the_sway_zero_dynamics(name):
    vehicle = colinear_auv()
    path = LINE if name == "line" else Circle((0.0, 0.0), 10.0)
    linear = linearised_path_errors(vehicle, path, "auto")
    assert linear.state_labels == ["s1", "y1", "chi", "speed_error", "lateral_velocity", "r"]
    found = _poles(linear)
    assert np.all(found.real < 0)
    dynamics = vehicle.dynamics
    if name == "line":
        # zero dynamics with the course held: (m_v - m_ur) v_dot = Y_v U v
        sway = dynamics.Y_v * 1.0 / (dynamics.m_v - dynamics.m_ur)
        expected = [-2.0, -1.0, -1.0, sway, *_along_track_pair(0.0)]
        print(f"law C' line: {np.round(found, 6)} vs {np.round(expected, 6)}")
        _match(found, expected, 1e-3)
    else:
        # the steady speed nu0 = |(u_ref, v_steady)| includes the steady sway on the circle
        nu0 = error_iosystem(vehicle, path).speed
        assert nu0 > 1.01
        expected = [-2.0, -1.0, -1.0, *_along_track_pair(0.1, nu0)]
        known = [p for p in found if min(abs(p - q) for q in expected) < 1e-3]
        print(f"law C' circle: {np.round(found, 6)} vs {np.round(expected, 6)} + sway")
        _match(known, expected, 1e-3)
        np.testing.assert_allclose(np.poly(known), np.poly(expected), atol=1e-5)


def test_disturbance_to_cross_track_dc_gain_is_the_closed_form():
    """A steady sway force Y_d on the crab under law C: chi = Y_d / (m nu k_psi), y1 = chi / a."""
    vehicle = crab3()
    follower = PathFollower(LINE, vehicle.dynamics, orientation=AlongPath())
    linear = linearised_path_errors(vehicle, LINE, follower)
    gain = control.dcgain(linear)
    y1, sway = linear.output_labels.index("y1"), linear.input_labels.index("Y_d")
    assert gain[y1, sway] == pytest.approx(1.0 / (1.0 * 1.0 * 2.0 * A), rel=1e-5)


def test_linearisation_refuses_a_path_of_varying_curvature():
    path = Spline([(0, 0), (10, 5), (20, 0), (30, 5)])
    with pytest.raises(ValueError, match="^path"):
        linearised_path_errors(crab3(), path)


@pytest.mark.parametrize("name", PATHS)
def test_gains_from_specifications_place_the_linearised_poles(name):
    path = PATHS[name]
    vehicle = crab3()
    kappa = path.evaluate(0.0).curvature
    gains = gains_from_specs("C", speed=3.0, course=(1.5, 1.2), orientation=(2.0, 0.7),
                             target=0.8, nu_ref=0.8)
    linear = linearised_path_errors(vehicle, path, gains.follower(path, vehicle.dynamics,
                                                                  orientation=AlongPath()))
    found = _poles(linear)
    if kappa == 0.0:  # the specification itself
        expected = [-3.0, -0.8, *np.roots([1.0, 2 * 1.2 * 1.5, 1.5 ** 2]),
                    *np.roots([1.0, 2 * 0.7 * 2.0, 2.0 ** 2])]
        _match(found, expected, 1e-5)
    _match(found, closed_form_poles(gains, kappa), 1e-5)


def test_gains_from_specifications_for_law_c_prime():
    vehicle = colinear_auv()
    gains = gains_from_specs("C'", speed=1.0, course=(0.8, 0.7), cross_track=0.6)
    linear = linearised_path_errors(vehicle, LINE, gains.follower(LINE, vehicle.dynamics))
    expected = [-1.0, -1.0, -0.6, *np.roots([1.0, 2 * 0.7 * 0.8, 0.8 ** 2])]
    found = [p for p in _poles(linear) if abs(p + 0.16093) > 1e-3]  # minus the sway
    _match(found, expected, 1e-5)


def test_gains_from_specifications_refuse_what_the_law_cannot_do():
    with pytest.raises(ValueError, match="^course"):
        gains_from_specs("C", speed=1.0, course=(1.0, 0.5))  # C: real cascade only
    with pytest.raises(ValueError, match="^cross_track"):
        gains_from_specs("C'", speed=1.0, course=(1.0, 0.5))
    with pytest.raises(ValueError, match="^law"):
        gains_from_specs("D", speed=1.0, course=1.0)


VECTORED_PAIR = [1.0, 0.0, 0.0, 1.0]  # vectored_rov left with its antiparallel 45 deg pair


@pytest.mark.parametrize("name", ["line", "circle R=10"])
def test_vectoring_law_linearisation_is_stable_with_the_decoupled_closed_forms(name):
    from varact.plant import vectored_rov

    vehicle = vectored_rov()
    path = LINE if name == "line" else Circle((0.0, 0.0), 10.0)
    model = error_iosystem(vehicle, path, "auto", efficiency=VECTORED_PAIR)
    assert model.mode == "vectoring"
    linear = linearised_path_errors(vehicle, path, "auto", efficiency=VECTORED_PAIR)
    found = _poles(linear)
    print(f"vectoring, {name}: {np.round(found, 6)}")
    assert np.all(found.real < 0)
    if name == "line":
        # the along-track error (-k_s) and the speed along the path (-k_v) decouple; the
        # axis is along the wanted force (the drag: along the path), so theta_m = theta_c - a
        assert model.equilibrium[4] == pytest.approx(-0.25 * math.pi, abs=1e-9)
        _match([p for p in found if abs(p + 1.0) < 1e-4], [-1.0, -1.0], 1e-4)


@pytest.mark.slow
def test_vectoring_linearisation_predicts_the_nonlinear_error_response():
    """No closed form for the coupled heading/velocity loops: check against the nonlinear loop."""
    from varact.plant import vectored_rov

    vehicle = vectored_rov()
    model = error_iosystem(vehicle, LINE, "auto", efficiency=VECTORED_PAIR)
    linear = linearised_path_errors(vehicle, LINE, "auto", efficiency=VECTORED_PAIR)
    times = np.linspace(0.0, 10.0, 101)
    offset = np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0])  # 1 cm off the line
    nonlinear = control.input_output_response(
        model.system, times, 0.0, model.equilibrium + offset,
        solve_ivp_kwargs={"method": "DOP853", "rtol": 1e-9, "atol": 1e-12})
    predicted = control.initial_response(linear, times, offset)
    deviation = nonlinear.outputs - model.equilibrium[:, None]
    error = np.abs(deviation - predicted.outputs).max()
    assert error < 1e-2 * np.abs(predicted.outputs).max()  # O(offset) relative: 3.5e-3
    assert abs(deviation[1, -1]) < 1e-3 * 0.01  # converged
