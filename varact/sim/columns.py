"""Column names of a simulation time series (one row per control step).

=======================  ===========================================================
column                   meaning
=======================  ===========================================================
``t``                    time at the start of the control step [s]
``x, y, theta_m``        pose: inertial position [m], heading [rad]
``u, v, r``              body velocity: surge, sway [m/s], yaw rate [rad/s]
``nu, beta``             speed [m/s] and sideslip atan2(v, u) [rad]
``s, s1, y1``            virtual target arc length, along- and cross-track errors [m]
``psi, delta``           course relative to the path and approach angle [rad]
``law``                  active law: ``"C+orientation"``, ``"C"``, ``"C'"`` or ``"none"``
``command_<i>``          force commanded by the allocator to thruster i [N]
``thrust_<i>``           thrust produced after saturation, dead zone, rate limit [N]
``efficiency_<i>``       true efficiency d_i at the step
``estimate_<i>``         efficiency the controller assumed
``saturated_<i>``        the command was at or beyond a limit (bool)
``target_<task>_<k>``    task target, row k (units of the task)
``achieved_<task>_<k>``  value achieved by the commanded forces, row k
``residual_<task>``      Euclidean norm of (target - achieved) of the task
``orientation_error``    theta_ref - theta_m, wrapped [rad] (NaN without orientation task)
``alloc_status``         allocation status string
``alloc_time``           allocation wall time (build + solve) [s]
``alloc_fallback``       the allocator fell back (bool)
=======================  ===========================================================
"""

from __future__ import annotations

__all__ = [
    "PATH_COLUMNS",
    "STATE_COLUMNS",
    "achieved_column",
    "command_column",
    "efficiency_column",
    "estimate_column",
    "residual_column",
    "saturated_column",
    "target_column",
    "thrust_column",
]

STATE_COLUMNS = ("x", "y", "theta_m", "u", "v", "r")
PATH_COLUMNS = ("nu", "beta", "s", "s1", "y1", "psi", "delta")


def command_column(i: int) -> str:
    """Column of the commanded force of thruster ``i``."""
    return f"command_{i}"


def thrust_column(i: int) -> str:
    """Column of the produced thrust of thruster ``i``."""
    return f"thrust_{i}"


def efficiency_column(i: int) -> str:
    """Column of the true efficiency of thruster ``i``."""
    return f"efficiency_{i}"


def estimate_column(i: int) -> str:
    """Column of the efficiency the controller assumed for thruster ``i``."""
    return f"estimate_{i}"


def saturated_column(i: int) -> str:
    """Column telling whether thruster ``i`` was commanded at or beyond a limit."""
    return f"saturated_{i}"


def target_column(task: str, row: int) -> str:
    """Column of row ``row`` of a task's target."""
    return f"target_{task}_{row}"


def achieved_column(task: str, row: int) -> str:
    """Column of row ``row`` of a task's achieved value."""
    return f"achieved_{task}_{row}"


def residual_column(task: str) -> str:
    """Column of the norm of a task's residual."""
    return f"residual_{task}"
