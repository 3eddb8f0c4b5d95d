import numpy as np
import pandas as pd
import pytest

from varact.sim.metrics import (
    ActuatorLimits,
    command_steps,
    compute_metrics,
    cross_track_after_settling,
    dead_zone_violations,
    dead_zone_zeroed,
    energy_proxy,
    limit_violations,
    path_residual_rms,
    rate_violations,
    saturation_fraction,
    settling_time,
)

LIMITS = ActuatorLimits(lower=np.array([-2.0, -1.0]), upper=np.array([2.0, 3.0]),
                        dead_zones=np.array([0.5, 0.0]), rate_limits=np.array([10.0, np.inf]))


def frame(y1, commands=None, thrust=None, dt=0.1):
    steps = len(y1)
    t = np.arange(steps) * dt
    commands = np.zeros((steps, 2)) if commands is None else np.asarray(commands, float)
    thrust = commands if thrust is None else np.asarray(thrust, float)
    data = {"t": t, "y1": y1, "x": 0.0, "y": 0.0, "theta_m": 0.0, "u": 1.0, "v": 0.0, "r": 0.0,
            "alloc_time": np.full(steps, 1e-5), "alloc_fallback": np.zeros(steps, bool)}
    for i in range(2):
        data[f"command_{i}"] = commands[:, i]
        data[f"thrust_{i}"] = thrust[:, i]
        data[f"saturated_{i}"] = (commands[:, i] >= LIMITS.upper[i]) | (
            commands[:, i] <= LIMITS.lower[i])
    return pd.DataFrame(data)


def test_settling_time_is_first_time_after_which_error_stays_small():
    y1 = np.array([1.0, 0.5, 0.01, 0.2, 0.04, 0.03, 0.0, -0.02])
    assert settling_time(frame(y1), 0.05) == pytest.approx(0.4)
    assert settling_time(frame(np.full(5, 0.01)), 0.05) == 0.0
    assert settling_time(frame(np.array([0.0, 0.0, 0.1])), 0.05) is None


def test_cross_track_after_settling_uses_the_settled_window():
    y1 = np.array([1.0, 0.5, 0.03, -0.04])
    result = cross_track_after_settling(frame(y1), 0.05)
    assert result["settled"] and result["settling_time"] == pytest.approx(0.2)
    assert result["y1_rms_after_settling"] == pytest.approx(np.sqrt((0.03**2 + 0.04**2) / 2))
    assert result["y1_max_after_settling"] == pytest.approx(0.04)
    assert result["y1_max"] == 1.0
    never = cross_track_after_settling(frame(np.array([1.0, 2.0, 3.0, 4.0])), 0.05)
    assert not never["settled"] and never["y1_max_after_settling"] == 4.0


def test_limit_violations_count_commands_beyond_limits_with_tolerance():
    commands = [[2.0, 3.0], [2.0 + 1e-12, -1.0], [2.5, 0.0], [0.0, -1.5]]
    result = limit_violations(frame(np.zeros(4), commands), LIMITS)
    assert result["limit_violations"] == 2
    assert result["limit_violation_max"] == pytest.approx(0.5)


def test_dead_zone_and_rate_violations():
    commands = [[0.0, 0.0], [0.3, 0.1], [0.5, 0.0], [1.6, 2.0], [-0.4, 0.0]]
    data = frame(np.zeros(5), commands)
    assert dead_zone_violations(data, LIMITS) == 2  # 0.3 and -0.4; 0.5 is on the edge
    # rate limit 10 N/s over 0.1 s = 1 N per step on thruster 0 only
    assert rate_violations(data, LIMITS, dt=0.1) == 2  # 0.5 -> 1.6 and 1.6 -> -0.4


def test_command_steps_overall_and_after_faults():
    commands = [[0, 0], [0.1, 0], [0.1, 0], [1.1, 0], [1.1, 0.2], [1.1, 0.2]]
    result = command_steps(frame(np.zeros(6), commands), 2, fault_times=[0.25, 10.0],
                           window=0.2)
    assert result["max_command_step"] == pytest.approx(1.0)
    assert result["command_step_after_fault"] == [pytest.approx(1.0), 0.0]
    assert result["max_command_step_after_faults"] == pytest.approx(1.0)


def test_energy_proxy_and_saturation_fraction():
    thrust = [[1.0, 4.0], [0.0, -1.0]]
    data = frame(np.zeros(2), [[1.0, 3.5], [0.0, 0.0]], thrust=thrust)
    assert energy_proxy(data, 2, dt=0.1) == pytest.approx((1 + 8 + 0 + 1) * 0.1)
    assert saturation_fraction(data, 2) == 0.5


def test_path_residual_rms_uses_priority_one_tasks_only():
    data = frame(np.zeros(2))
    data["residual_speed"] = [3.0, 0.0]
    data["residual_course"] = [4.0, 0.0]
    data["residual_orientation"] = [100.0, 100.0]
    priorities = {"speed": 1, "course": 1, "orientation": 2}
    assert path_residual_rms(data, priorities) == pytest.approx(np.sqrt(25 / 2))
    assert path_residual_rms(data, {}) is None


def test_compute_metrics_flags_divergence_and_reports_every_key():
    data = frame(np.array([0.0, 200.0]))
    metrics = compute_metrics(data, LIMITS, 0.1)
    assert metrics["diverged"] is True
    assert compute_metrics(frame(np.zeros(3)), LIMITS, 0.1)["diverged"] is False
    with_nan = frame(np.zeros(3))
    with_nan.loc[1, "x"] = np.nan
    assert compute_metrics(with_nan, LIMITS, 0.1)["diverged"] is True


def test_dead_zone_violations_use_the_actuator_definition_exactly():
    # one ulp below the edge produces no thrust: it is a violation (no tolerance)
    below = np.nextafter(0.5, 0.0)
    data = frame(np.zeros(3), [[below, 0.0], [0.5, 0.0], [-below, 0.0]])
    assert dead_zone_violations(data, LIMITS) == 2


def test_dead_zone_zeroed_counts_nonzero_commands_without_thrust():
    commands = [[0.0, 0.0], [0.3, 0.1], [0.5, 0.0], [0.2, 1.0]]
    thrust = [[0.0, 0.0], [0.0, 0.1], [0.5, 0.0], [0.0, 1.0]]
    assert dead_zone_zeroed(frame(np.zeros(4), commands, thrust), 2) == 2
