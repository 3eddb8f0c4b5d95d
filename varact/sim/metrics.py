"""Metrics of a closed-loop run, each defined once, here, in its function's docstring.

All metrics are computed from the time series (one row per control step, columns in
:mod:`varact.sim.columns`) and the run's events. :func:`compute_metrics` returns them all in
a flat dict (JSON-ready: ``None`` stands for "not applicable" or "never").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from varact.dead_zone import inside_dead_zone
from varact.sim.columns import command_column, residual_column, saturated_column, thrust_column

__all__ = [
    "METRIC_NAMES",
    "ActuatorLimits",
    "MetricOptions",
    "allocation_fallbacks",
    "allocation_time_stats",
    "command_steps",
    "compute_metrics",
    "cross_track_after_settling",
    "dead_zone_violations",
    "dead_zone_zeroed",
    "diverged",
    "energy_proxy",
    "limit_violations",
    "orientation_error_rms",
    "path_residual_rms",
    "rate_violations",
    "saturation_fraction",
    "settling_time",
]


@dataclass(frozen=True)
class ActuatorLimits:
    """The limits commands are checked against (arrays of shape (n,)) [N, N, N, N/s]."""

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    dead_zones: NDArray[np.float64]
    rate_limits: NDArray[np.float64]


@dataclass(frozen=True)
class MetricOptions:
    """Thresholds used by the metrics.

    Attributes
    ----------
    settle_threshold
        |y1| bound that defines settling [m] (default 0.05 m).
    divergence_bound
        |y1| above which a run is declared diverged [m].
    fault_window
        Window after each fault event for the command-step metric [s].
    tolerance
        Relative tolerance on limit checks (1e-9 of the limit, at least 1e-9 N).
    path_priority
        Priority level of the path tasks (1).
    """

    settle_threshold: float = 0.05
    divergence_bound: float = 100.0
    fault_window: float = 2.0
    tolerance: float = 1e-9
    path_priority: int = 1
    task_priorities: Mapping[str, int] = field(default_factory=dict)


def _commands(frame: pd.DataFrame, n: int) -> NDArray[np.float64]:
    return frame[[command_column(i) for i in range(n)]].to_numpy(dtype=float)


def _slack(limit: NDArray[np.float64], tolerance: float) -> NDArray[np.float64]:
    return np.maximum(tolerance * np.abs(limit), tolerance)


def settling_time(frame: pd.DataFrame, threshold: float = 0.05) -> float | None:
    """Settling time [s]: the first time after which |y1| stays below ``threshold`` for good.

    ``None`` when |y1| is above the threshold at the last sample (the run never settled).
    """
    t = frame["t"].to_numpy()
    outside = ~(np.abs(frame["y1"].to_numpy()) < threshold)
    if outside[-1]:
        return None
    if not outside.any():
        return float(t[0])
    last_outside = int(np.flatnonzero(outside)[-1])
    return float(t[last_outside + 1])


def cross_track_after_settling(frame: pd.DataFrame, threshold: float = 0.05) -> dict:
    """RMS and max of |y1| [m] over the samples at and after the settling time.

    A run that never settles reports them over its second half instead, with
    ``settled = False``.
    """
    settled_at = settling_time(frame, threshold)
    t = frame["t"].to_numpy()
    y1 = np.abs(frame["y1"].to_numpy())
    start = settled_at if settled_at is not None else t[0] + 0.5 * (t[-1] - t[0])
    window = y1[t >= start]
    return {
        "settled": settled_at is not None,
        "settling_time": settled_at,
        "y1_rms_after_settling": float(np.sqrt(np.mean(window**2))),
        "y1_max_after_settling": float(window.max()),
        "y1_max": float(np.nanmax(y1)),
    }


def path_residual_rms(frame: pd.DataFrame, priorities: Mapping[str, int],
                      path_priority: int = 1) -> float | None:
    """RMS over time of the norm of the path tasks' residual (target - achieved).

    The path tasks are those of priority ``path_priority`` (speed and course, or forward speed
    and yaw under law C'). Units are those of the tasks (m/s^2, rad/s^2). ``None`` without tasks.
    """
    names = [name for name, level in priorities.items() if level == path_priority
             and residual_column(name) in frame]
    if not names:
        return None
    squares = sum(frame[residual_column(name)].fillna(0.0).to_numpy() ** 2 for name in names)
    return float(np.sqrt(np.mean(squares)))


def orientation_error_rms(frame: pd.DataFrame) -> float | None:
    """RMS of the wrapped orientation error theta_ref - theta_m [rad] where the task exists.

    ``None`` when the run has no orientation task.
    """
    if "orientation_error" not in frame:
        return None
    error = frame["orientation_error"].to_numpy(dtype=float)
    error = error[np.isfinite(error)]
    return float(np.sqrt(np.mean(error**2))) if error.size else None


def saturation_fraction(frame: pd.DataFrame, n: int) -> float:
    """Fraction of control steps in which at least one thruster was commanded at or past a limit."""
    flags = frame[[saturated_column(i) for i in range(n)]].to_numpy(dtype=bool)
    return float(flags.any(axis=1).mean())


def limit_violations(frame: pd.DataFrame, limits: ActuatorLimits,
                     tolerance: float = 1e-9) -> dict:
    """Commanded forces outside [f_min, f_max] (what the allocator asked for).

    ``limit_violations`` counts (step, thruster) pairs beyond a limit by more than
    ``tolerance`` relative; ``limit_violation_max`` is the largest excess [N].
    """
    commands = _commands(frame, limits.lower.size)
    excess = np.maximum(commands - limits.upper, limits.lower - commands)
    violating = excess > np.maximum(_slack(limits.upper, tolerance),
                                    _slack(limits.lower, tolerance))
    return {"limit_violations": int(violating.sum()),
            "limit_violation_max": float(max(0.0, excess.max()))}


def dead_zone_violations(frame: pd.DataFrame, limits: ActuatorLimits,
                         tolerance: float = 1e-9) -> int:
    """Count of (step, thruster) commands strictly inside a dead zone: 0 < |f| < z_i.

    Exactly the actuator's definition (:func:`varact.dead_zone.inside_dead_zone`), with no
    tolerance: a command one ulp below ``z_i`` produces no thrust and is counted.
    ``tolerance`` is accepted for a uniform signature and not used.
    """
    del tolerance
    return int(inside_dead_zone(_commands(frame, limits.lower.size), limits.dead_zones).sum())


def dead_zone_zeroed(frame: pd.DataFrame, n: int) -> int:
    """Count of (step, thruster) pairs where a non-zero command produced zero thrust.

    The thrust lost to dead zones (after saturation and before the efficiency): the command was
    not 0 and the thruster produced exactly 0.
    """
    commands = _commands(frame, n)
    thrust = frame[[thrust_column(i) for i in range(n)]].to_numpy(dtype=float)
    return int(((commands != 0.0) & (thrust == 0.0)).sum())


def rate_violations(frame: pd.DataFrame, limits: ActuatorLimits, dt: float,
                    tolerance: float = 1e-9) -> int:
    """Count of (step, thruster) command changes larger than ``rate_limit * dt``."""
    commands = _commands(frame, limits.lower.size)
    if len(commands) < 2:
        return 0
    steps = np.abs(np.diff(commands, axis=0))
    allowed = limits.rate_limits * dt
    return int((steps > allowed + _slack(allowed, tolerance)).sum())


def command_steps(frame: pd.DataFrame, n: int, fault_times: Sequence[float],
                  window: float = 2.0) -> dict:
    """Largest command change of any thruster in one control step [N].

    ``max_command_step`` over the whole run; ``max_command_step_after_faults`` within
    ``window`` seconds after each fault event (the largest over events; ``None`` without
    faults); ``command_step_after_fault`` lists it per event.
    """
    commands = _commands(frame, n)
    t = frame["t"].to_numpy()
    if len(commands) < 2:
        return {"max_command_step": 0.0, "max_command_step_after_faults": None,
                "command_step_after_fault": []}
    steps = np.abs(np.diff(commands, axis=0)).max(axis=1)
    step_times = t[1:]
    per_fault = []
    for time in fault_times:
        mask = (step_times >= time) & (step_times <= time + window)
        per_fault.append(float(steps[mask].max()) if mask.any() else 0.0)
    return {
        "max_command_step": float(steps.max()),
        "max_command_step_after_faults": max(per_fault) if per_fault else None,
        "command_step_after_fault": per_fault,
    }


def energy_proxy(frame: pd.DataFrame, n: int, dt: float) -> float:
    """Energy proxy ``sum_i sum_k |thrust_i(k)|^1.5 dt`` [N^1.5 s] of the produced thrust."""
    thrust = frame[[thrust_column(i) for i in range(n)]].to_numpy(dtype=float)
    return float((np.abs(thrust) ** 1.5).sum() * dt)


def allocation_time_stats(frame: pd.DataFrame) -> dict:
    """Median and 99th percentile of the allocation wall time per control step [us]."""
    times = frame["alloc_time"].to_numpy(dtype=float) * 1e6
    return {"alloc_time_median_us": float(np.median(times)),
            "alloc_time_p99_us": float(np.percentile(times, 99))}


def allocation_fallbacks(frame: pd.DataFrame) -> int:
    """Number of control steps in which the allocator fell back (solver failure)."""
    return int(frame["alloc_fallback"].to_numpy(dtype=bool).sum())


def diverged(frame: pd.DataFrame, bound: float = 100.0) -> bool:
    """Whether the run diverged: a non-finite state, or |y1| above ``bound`` [m] at some step."""
    state = frame[["x", "y", "theta_m", "u", "v", "r"]].to_numpy(dtype=float)
    y1 = frame["y1"].to_numpy(dtype=float)
    return bool((~np.isfinite(state)).any() or (~np.isfinite(y1)).any()
                or (np.abs(y1) > bound).any())


#: every key :func:`compute_metrics` returns
METRIC_NAMES = (
    "settled", "settling_time", "y1_rms_after_settling", "y1_max_after_settling", "y1_max",
    "path_residual_rms", "orientation_error_rms", "saturation_fraction", "limit_violations",
    "limit_violation_max", "dead_zone_violations", "dead_zone_zeroed", "rate_violations",
    "max_command_step", "max_command_step_after_faults", "command_step_after_fault", "energy",
    "alloc_time_median_us", "alloc_time_p99_us", "alloc_fallbacks", "diverged", "duration",
)


def compute_metrics(
    frame: pd.DataFrame,
    limits: ActuatorLimits,
    dt: float,
    fault_times: Sequence[float] = (),
    options: MetricOptions | None = None,
) -> dict:
    """Compute every metric of a run (keys in :data:`METRIC_NAMES`).

    Parameters
    ----------
    frame
        The run's time series.
    limits
        The thrusters' limits.
    dt
        Control period [s].
    fault_times
        Times of the efficiency events [s].
    options
        Thresholds (:class:`MetricOptions`).
    """
    options = options or MetricOptions()
    n = limits.lower.size
    result: dict = {}
    result.update(cross_track_after_settling(frame, options.settle_threshold))
    result["path_residual_rms"] = path_residual_rms(frame, options.task_priorities,
                                                    options.path_priority)
    result["orientation_error_rms"] = orientation_error_rms(frame)
    result["saturation_fraction"] = saturation_fraction(frame, n)
    result.update(limit_violations(frame, limits, options.tolerance))
    result["dead_zone_violations"] = dead_zone_violations(frame, limits, options.tolerance)
    result["dead_zone_zeroed"] = dead_zone_zeroed(frame, n)
    result["rate_violations"] = rate_violations(frame, limits, dt, options.tolerance)
    result.update(command_steps(frame, n, fault_times, options.fault_window))
    result["energy"] = energy_proxy(frame, n, dt)
    result.update(allocation_time_stats(frame))
    result["alloc_fallbacks"] = allocation_fallbacks(frame)
    result["diverged"] = diverged(frame, options.divergence_bound)
    result["duration"] = float(frame["t"].iloc[-1] - frame["t"].iloc[0] + dt)
    return result
