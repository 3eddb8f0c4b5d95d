"""Sampled-data error: first order in the control period, against the continuous-time law."""

from __future__ import annotations

import numpy as np
import pytest

from varact.guidance import AlongPath, Circle, Line, PathFollower
from varact.interop import linearised_path_errors
from varact.interop.sampling import continuous_response, discrete_loop_poles, sampled_data_error
from varact.plant import crab3
from varact.sim import simulate

LINE = Line((0.0, 0.0), (100.0, 0.0))


def test_c2d_loop_poles_tend_to_the_continuous_ones_at_first_order():
    vehicle = crab3()
    follower = PathFollower(LINE, vehicle.dynamics, orientation=AlongPath())
    continuous = np.r_[np.linalg.eigvals(linearised_path_errors(vehicle, LINE, follower).A),
                       0.0]  # + the translation mode along the line
    errors = []
    for rate in (50.0, 200.0):
        discrete, mapped = discrete_loop_poles(vehicle, LINE, follower, control_rate=rate)
        np.testing.assert_allclose(np.sort(np.abs(mapped)),
                                   np.sort(np.abs(np.exp(continuous / rate))), atol=1e-5)
        assert np.all(np.abs(discrete) <= 1.0 + 1e-9)
        # equivalent continuous poles log(z)/dt; compare characteristic polynomials (the
        # double pole at -1 splits like sqrt(dt), its polynomial moves like dt)
        equivalent = np.log(discrete.astype(complex)) * rate
        errors.append(np.abs(np.poly(equivalent) - np.poly(continuous)).max())
    assert 3.5 < errors[0] / errors[1] < 4.5  # error ~ dt: 4x the rate, 4x smaller
    assert errors[1] < 0.03 * np.abs(np.poly(continuous)).max()  # 1.7 % at 200 Hz


@pytest.mark.slow
def test_sampled_runs_converge_to_the_continuous_time_law_at_first_order():
    vehicle = crab3(f_max=100.0, rate_limit=None)  # the continuous law has no rate limit
    path = Circle((0.0, 0.0), 5.0)
    start = [0.0, -3.0, 0.5, 0.5, 0.0, 0.0]
    law = PathFollower(path, vehicle.dynamics, orientation=AlongPath())
    reference = continuous_response(vehicle, path, law, initial_state=start, duration=4.0,
                                    sample_period=0.04)

    def run(rate):
        follower = PathFollower(path, vehicle.dynamics, orientation=AlongPath())
        return simulate(vehicle, path, follower, "pinv-zeta", initial_state=start,
                        duration=4.0, control_rate=rate)

    table = sampled_data_error(run, [25.0, 50.0, 100.0], reference, path)
    print(table.drop(columns="result"))
    assert np.all(np.diff(table.r_error) < 0)
    assert table.order.iloc[1:].between(0.7, 1.3).all()  # first order in dt
    assert table.y1_error.iloc[-1] < table.y1_error.iloc[0] / 3


def test_sampled_data_error_refuses_rates_off_the_reference_grid():
    vehicle = crab3()
    reference = continuous_response(vehicle, LINE, initial_state=[0, 1, 0, 1, 0, 0],
                                    duration=0.2, sample_period=0.1)
    with pytest.raises(ValueError, match="rate"):
        sampled_data_error(lambda rate: None, [15.0], reference, LINE)
