"""Reproduction of the source report's simulations (section 3.3.1.1, Figure 6; 3.3.1.2)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from varact.sim.reproduction import (
    ANGLE_PAIRS,
    DIAMETERS,
    LINE_SLOPES,
    ColinearCase,
    ReproductionCase,
    case_summary,
    colinear_auv,
    colinear_cases,
    figure6_cases,
    heading_energy,
    plot_yaw_rates,
    report_crab,
    report_initial_state,
    run_case,
    run_colinear,
    steady_cross_track,
)

CASES = figure6_cases()
IDS = [f"{c.beta2:.2f},{c.beta3:.2f}-{c.kind}-{c.size:g}" for c in CASES]
#: tolerance on the variation of r over the last 10 s for "r settles" [rad/s]
R_TOLERANCE = 1e-4


def test_the_cases_are_the_reports():
    assert len(CASES) == len(ANGLE_PAIRS) * (len(DIAMETERS) + len(LINE_SLOPES))
    assert DIAMETERS == (10, 15, 20, 25, 30, 35, 40)
    assert len(LINE_SLOPES) >= 3 and len(ANGLE_PAIRS) >= 3
    assert report_initial_state() == ([-5.0, 10.0, 0.0, 0.5, 0.0, 0.0], 0.0)


def test_report_crab_is_the_particular_case_with_thruster_1_lost():
    beta2, beta3 = 2.0, -1.0
    vehicle = report_crab(beta2, beta3)
    expected = np.array([[-math.sin(b) for b in (0, beta2, beta3)],
                         [math.cos(b) for b in (0, beta2, beta3)],
                         [1.0, 1.0, 1.0]])
    np.testing.assert_allclose(vehicle.geometry, expected, atol=1e-15)
    assert vehicle.efficiency(0.0, None).tolist() == [0.0, 1.0, 1.0]
    np.testing.assert_allclose(np.diag(vehicle.dynamics.M), [1.0, 1.0, 1.0])


def test_bad_reproduction_input_names_the_parameter():
    with pytest.raises(ValueError, match="^beta3"):
        report_crab(1.0, 1.0 + math.pi)
    with pytest.raises(ValueError, match="^kind"):
        ReproductionCase(1.0, 2.0, "spiral", 10.0)
    with pytest.raises(ValueError, match="^size"):
        ReproductionCase(1.0, 2.0, "circle", -10.0)
    with pytest.raises(ValueError, match="^start"):
        report_initial_state((0.0, 1.0))
    line = ReproductionCase(*ANGLE_PAIRS[0], "line", 0.0, duration=0.1)
    with pytest.raises(ValueError, match="^case"):
        heading_energy(run_case(line), line)


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(CASES)), ids=IDS)
def test_every_case_converges_to_the_path(figure6_runs, index):
    cases, results = figure6_runs
    summary = case_summary(results[index], cases[index])
    assert summary["converged"]
    assert summary["y1_final"] < 1e-3
    # the report's allocator, unconstrained: the 1 kN limits are never reached
    np.testing.assert_array_equal(results[index].thrusts(), results[index].commands())
    assert set(results[index].timeseries["law"]) == {"C"}  # rank 2: no orientation task


@pytest.mark.slow
@pytest.mark.parametrize("index", [i for i, c in enumerate(CASES) if c.kind == "line"],
                         ids=[IDS[i] for i, c in enumerate(CASES) if c.kind == "line"])
def test_yaw_rate_settles_to_a_finite_limit_on_lines(figure6_runs, index):
    cases, results = figure6_runs
    summary = case_summary(results[index], cases[index])
    assert summary["r_variation"] < R_TOLERANCE
    assert math.isfinite(summary["r_final"])


@pytest.mark.slow
@pytest.mark.parametrize("index", [i for i, c in enumerate(CASES) if c.kind == "circle"],
                         ids=[IDS[i] for i, c in enumerate(CASES) if c.kind == "circle"])
def test_yaw_rate_on_circles_is_a_bounded_pendulum_not_a_limit(figure6_runs, index):
    """On a circle the free heading conserves a pendulum energy: r stays bounded but swings.

    The report's "r seems to have a real limit" holds on lines; on circles what the equations
    give (and the simulation shows) is a conserved energy, so r keeps oscillating.
    """
    cases, results = figure6_runs
    case, result = cases[index], results[index]
    summary = case_summary(result, case)
    assert summary["energy_drift"] < 1e-2
    assert np.abs(result.timeseries["r"]).max() < 20.0
    assert summary["r_variation"] > 10 * R_TOLERANCE  # recorded: no limit on circles


@pytest.mark.slow
def test_figure6_plot_is_r_against_time_per_path(figure6_runs, tmp_path):
    cases, results = figure6_runs
    fig = plot_yaw_rates(results, cases)
    axes = fig.axes
    assert len(axes) == len(ANGLE_PAIRS)
    for ax in axes:
        assert len(ax.lines) == len(DIAMETERS) + len(LINE_SLOPES)
        assert "[rad/s]" in ax.get_ylabel()
    assert "[s]" in axes[-1].get_xlabel()
    from varact.viz import save_figure

    assert save_figure(fig, tmp_path / "figure6.png").stat().st_size > 10_000


def test_figure6_plot_needs_one_result_per_case():
    with pytest.raises(ValueError, match="^results"):
        plot_yaw_rates([], CASES[:2])


def test_colinear_auv_has_two_colinear_thrusters_not_on_one_line():
    vehicle = colinear_auv()
    A = vehicle.geometry
    assert abs(A[0, 0] * A[1, 1] - A[1, 0] * A[0, 1]) < 1e-12  # condition 13 fails
    assert abs(A[0, 0] * A[2, 1] - A[2, 0] * A[0, 1]) > 0.5    # condition 24 holds


@pytest.mark.parametrize("case", colinear_cases(), ids=lambda c: c.label)
def test_colinear_case_under_c_prime_holds_the_path_within_5_mm(case):
    result = run_colinear(case)
    assert set(result.timeseries["law"]) == {"C'"}
    assert result.metrics["settled"]
    assert steady_cross_track(result) <= 5e-3


def test_colinear_circle_is_the_reports_radius():
    assert [(c.kind, c.size) for c in colinear_cases()] == [("line", 0.0), ("circle", 10.0)]
    with pytest.raises(ValueError, match="^kind"):
        ColinearCase("spiral", 1.0).path()


@pytest.mark.slow
def test_figure6_default_rate_has_converged():
    """Halving the default rate changes the quoted numbers of the hardest case by < 2.5 %.

    With first-order sampled-data error, |Q(f/2) - Q(f)| estimates the error of Q(f). At the
    report's 50 Hz the mean of r on the 10 m circle moves by a third (it has not converged).
    """
    cases = figure6_cases()  # at the reproduction's own rate
    case = next(c for c in cases if c.kind == "circle" and c.size == 10.0
                and (c.beta2, c.beta3) == ANGLE_PAIRS[0])  # bearings +-120 deg
    full = case_summary(run_case(case), case)
    half_case = replace(case, control_rate=case.control_rate / 2)
    half = case_summary(run_case(half_case), half_case)
    for key in ("r_mean", "r_variation", "settling_time"):
        change = abs(half[key] - full[key]) / abs(full[key])
        print(f"{key}: {half[key]:.4g} at {half_case.control_rate:g} Hz, {full[key]:.4g} at "
              f"{case.control_rate:g} Hz ({change:.2%})")
        assert change < 0.025, key


def test_convergence_statement_names_the_rate_and_the_error():
    from varact.sim.reproduction import FIGURE6_CONTROL_RATE, convergence_statement

    text = convergence_statement()
    assert f"{FIGURE6_CONTROL_RATE:g} Hz" in text and "rad/s" in text
    assert figure6_cases()[0].control_rate == FIGURE6_CONTROL_RATE
