"""Seeded disturbance forces and state noise: closed forms, spectra, reproducibility."""

import math

import numpy as np
import pytest

from varact.errors import ValidationError
from varact.plant import SinusoidalDisturbance, StateNoise, crab3, seed_auv


def test_a_sinusoidal_surge_force_on_a_free_body_follows_the_closed_form():
    """m u_dot = a sin(w t) from rest: u = a (1 - cos w t) / (m w), x = a (t - sin(w t)/w)/(m w)."""
    mass, a, f = 2.0, 0.5, 0.2
    w = 2 * math.pi * f
    wave = SinusoidalDisturbance([[a, 0.0, 0.0]], [f])
    vehicle = crab3(mass=mass).with_environment(disturbance=wave)
    state = np.zeros(6)
    dt = 0.01
    for k in range(1000):
        state = vehicle.step(k * dt, state, np.zeros(3), dt)
    t = 10.0
    assert state[3] == pytest.approx(a * (1 - math.cos(w * t)) / (mass * w), abs=1e-10)
    assert state[0] == pytest.approx(a * (t - math.sin(w * t) / w) / (mass * w), abs=1e-10)
    np.testing.assert_array_equal(state[[1, 2, 4, 5]], 0.0)


def test_the_disturbance_adds_its_force_to_tau():
    wave = SinusoidalDisturbance([[10.0, -5.0, 3.0], [2.0, 1.0, -1.0]], [0.1, 0.35],
                                 [[0.0, 1.0, 2.0], [0.5, 0.2, -1.0]])
    still = seed_auv()
    disturbed = still.with_environment(disturbance=wave)
    state = np.array([1.0, 2.0, 0.4, 1.0, 0.2, -0.1])
    forces = np.array([30.0, -20.0, 10.0])
    t = 3.7
    expected = np.array([10 * math.sin(0.2 * math.pi * t) + 2 * math.sin(0.7 * math.pi * t + 0.5),
                         -5 * math.sin(0.2 * math.pi * t + 1) + math.sin(0.7 * math.pi * t + 0.2),
                         3 * math.sin(0.2 * math.pi * t + 2) - math.sin(0.7 * math.pi * t - 1)])
    np.testing.assert_allclose(wave.force(t, state), expected, rtol=1e-14)
    difference = disturbed.derivative(t, state, forces) - still.derivative(t, state, forces)
    np.testing.assert_allclose(difference[3:], still.dynamics.M_inv @ expected, rtol=1e-9,
                               atol=1e-12)
    np.testing.assert_array_equal(difference[:3], 0.0)


def test_an_inertial_wave_force_is_rotated_into_the_body_frame():
    wave = SinusoidalDisturbance([[1.0, 0.0, 0.5]], [0.0], [[math.pi / 2] * 3], frame="inertial")
    heading = np.array([0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0])
    # a force along earth x on a vehicle heading along earth y pushes it to starboard (-y body)
    np.testing.assert_allclose(wave.force(0.0, heading), [0.0, -1.0, 0.5], atol=1e-15)


def test_band_limited_noise_has_its_variance_and_no_power_above_the_cutoff():
    std, cutoff, components = np.array([4.0, 2.0, 0.5]), 0.5, 32
    noise = SinusoidalDisturbance.band_limited(std, cutoff, seed=3, components=components)
    period = components / cutoff
    samples = 256  # > 2 K: the discrete mean over one period is exact
    times = np.arange(samples) * period / samples
    values = np.array([noise.force(t, np.zeros(6)) for t in times])
    np.testing.assert_allclose(values.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(values.std(axis=0), std, rtol=1e-12)
    spectrum = np.abs(np.fft.rfft(values, axis=0)) / samples
    frequencies = np.fft.rfftfreq(samples, period / samples)
    assert np.abs(spectrum[frequencies > cutoff * (1 + 1e-9)]).max() < 1e-12
    assert np.all(spectrum[(frequencies > 0) & (frequencies <= cutoff)] > 0.1 * std.min()
                  / math.sqrt(components))
    # the axes are independent draws
    correlation = np.corrcoef(values.T)
    assert np.abs(correlation[np.triu_indices(3, 1)]).max() < 0.5


def test_band_limited_noise_is_reproducible_from_its_seed():
    one = SinusoidalDisturbance.band_limited([1.0, 1.0, 1.0], 0.3, seed=5)
    two = SinusoidalDisturbance.band_limited([1.0, 1.0, 1.0], 0.3, seed=5)
    other = SinusoidalDisturbance.band_limited([1.0, 1.0, 1.0], 0.3, seed=6)
    state = np.zeros(6)
    assert np.array_equal(one.force(12.3, state), two.force(12.3, state))
    assert not np.allclose(one.force(12.3, state), other.force(12.3, state))


def test_state_noise_is_a_seeded_function_of_time_with_the_given_statistics():
    std = np.array([0.5, 0.5, 0.01, 0.05, 0.05, 0.002])
    noise = StateNoise(std, seed=1)
    vehicle = seed_auv().with_environment(state_noise=noise)
    state = np.array([1.0, 2.0, 0.3, 1.0, 0.0, 0.0])
    assert np.array_equal(vehicle.measured_state(2.5, state), vehicle.measured_state(2.5, state))
    assert np.array_equal(vehicle.measured_state(2.5, state),
                          StateNoise(std, seed=1).apply(2.5, state))
    assert not np.array_equal(vehicle.measured_state(2.5, state),
                              vehicle.measured_state(2.6, state))
    draws = np.array([noise.sample(0.1 * k) for k in range(4000)]) / std
    # 4000 standard normal draws: mean within 4 sigma / sqrt(n), std within 5 %
    assert np.abs(draws.mean(axis=0)).max() < 4 / math.sqrt(4000)
    np.testing.assert_allclose(draws.std(axis=0), 1.0, rtol=0.05)
    # the plant never sees it, and without noise the state is handed over as it is
    assert np.array_equal(vehicle.derivative(0.0, state, np.zeros(3)),
                          seed_auv().derivative(0.0, state, np.zeros(3)))
    assert seed_auv().measured_state(0.0, state) is state


def test_disturbance_input_is_checked():
    with pytest.raises(ValidationError, match="frequencies"):
        SinusoidalDisturbance([[1.0, 0.0, 0.0]], [-1.0])
    with pytest.raises(ValidationError, match="frame"):
        SinusoidalDisturbance([[1.0, 0.0, 0.0]], [1.0], frame="earth")
    with pytest.raises(ValidationError, match="seed"):
        SinusoidalDisturbance.band_limited([1.0, 1.0, 1.0], 0.3, seed=-1)
    with pytest.raises(ValidationError, match="std"):
        StateNoise([0.1] * 5, seed=0)
    with pytest.raises(ValidationError, match="disturbance"):
        seed_auv().with_environment(disturbance=lambda t, s: np.zeros(3))
