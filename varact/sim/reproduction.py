"""Reproduction of the source report's simulations (section 3.3.1.1, Figure 6, and 3.3.1.2).

Figure 6 of the report: the frictionless "crab" (m = J = 1) in the report's particular case
(section 2.3.4: gamma_i = pi/2, beta_1 = 0, L_i = L = 1 m) with thruster 1 lost,
d = (0, 1, 1), and thrusters 2 and 3 at bearings (beta_2, beta_3); law C without orientation
(rank 2, condition 13); circles of diameter 10, 15, ..., 40 m and straight lines of several
slopes, from X0 = (x, y, u, v, s, theta_m, r) = (-5, 10, 0.5, 0, 0, 0, 0). The allocator is
the report's own, unconstrained ``pinv-zeta`` (eq. 20), and the thrust limits are set so high
(1 kN against forces below 2 N) that the actuator model never clips: the runs are the report's
equations, not a constrained variant. The report's plot is r(t) for each path
(:func:`plot_yaw_rates`).

What the report claims, and what the equations say:

- every case converges to the path (it does);
- r "seems to have a real limit". On a line it does: at steady state no force is needed, so
  no torque, and r is constant. On a circle of radius R it cannot in general: the two working
  thrusters must supply the centripetal force ``m nu^2 / R``, whose direction in the body frame
  depends only on the sideslip beta, and with it the torque. With ``h = a_3^T A_2^-1`` (the
  torque row of the two working thrusters times the inverse of their force rows) the steady
  heading dynamics are ``r_dot = (m nu^2 / (J R)) (-h_1 sin beta + h_2 cos beta)`` and
  ``beta_dot = nu / R - r``: a frictionless pendulum in beta, which conserves
  ``E = (r - nu/R)^2 / 2 + (m nu^2 / (J R)) (h_1 cos beta + h_2 sin beta)``
  (:func:`heading_energy`). So r stays bounded but keeps oscillating (about nu / R, or about
  another mean when beta rotates), unless the transient happens to end at the bottom of the
  potential. :func:`case_summary` reports both the variation of r over the last 10 s and the
  drift of E.

Sampling: the report runs law C at 50 Hz (``REPORT_CONTROL_RATE``). With the heading free the
crab spins on the small circles (about 3 rad/s on the 10 m one) while each force is held in the
body frame for a whole period, so the 50 Hz runs still carry first-order sampled-data error:
against the continuous-time law (:func:`varact.interop.sampled_data_error`) the yaw rate is off
by up to 2.45 rad/s at 50 Hz, 0.93 at 200 Hz, 0.27 at 800 Hz. The reproduction runs at
``FIGURE6_CONTROL_RATE`` = 1 kHz, where the numbers it quotes (settling time, mean and range of
r over the last 10 s, energy drift) are within 2 % of their continuous-time limits on the
hardest case; ``FIGURE6_CONVERGENCE`` holds the study and :func:`convergence_statement` says it
in words (the figure's title carries it).

Section 3.3.1.2 (law C'): the Lapierre-Soetanto AUV with two colinear thrusters
(:func:`colinear_auv`) on a line and on a circle of radius 10 m (:func:`run_colinear`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from varact._validation import as_finite_float, check_positive
from varact.errors import ValidationError
from varact.guidance import Circle, Line
from varact.guidance.paths import Path
from varact.plant import LapierreAUV, RigidBody, Thruster, Vehicle, VehicleEfficiency
from varact.sim.campaign import parallel_map
from varact.sim.loop import simulate
from varact.sim.metrics import MetricOptions
from varact.sim.result import SimulationResult

__all__ = [
    "ALLOCATOR",
    "ANGLE_PAIRS",
    "DIAMETERS",
    "FIGURE6_CONTROL_RATE",
    "FIGURE6_CONVERGENCE",
    "FIGURE6_LIMITS",
    "LINE_SLOPES",
    "REPORT_CONTROL_RATE",
    "REPORT_START",
    "ColinearCase",
    "ReproductionCase",
    "case_summary",
    "colinear_auv",
    "colinear_cases",
    "convergence_statement",
    "figure6_cases",
    "heading_energy",
    "plot_yaw_rates",
    "report_crab",
    "report_initial_state",
    "run_case",
    "run_cases",
    "run_colinear",
    "steady_cross_track",
]

#: the report's start X0 = (x, y, u, v, s, theta_m, r) [m, m, m/s, m/s, m, rad, rad/s]
REPORT_START = (-5.0, 10.0, 0.5, 0.0, 0.0, 0.0, 0.0)
#: circle diameters of Figure 6 [m]
DIAMETERS = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)
#: slopes dy/dx of the straight lines (the report says "several slopes")
LINE_SLOPES = (0.0, 1.0, -1.0)
#: bearings (beta_2, beta_3) [rad] of thrusters 2 and 3 (the report varies them; it does not
#: list its values): the symmetric crab, a right angle, and an asymmetric pair
ANGLE_PAIRS = ((2 * math.pi / 3, -2 * math.pi / 3), (math.pi / 2, math.pi),
               (math.pi / 4, -math.pi / 2))
#: the report's allocator (eq. 20), without limits
ALLOCATOR = "pinv-zeta"
#: the report's control rate [Hz]
REPORT_CONTROL_RATE = 50.0
#: the rate the reproduction runs Figure 6 at [Hz]: its numbers have converged there
FIGURE6_CONTROL_RATE = 1000.0
#: convergence study of Figure 6 on its hardest case (circle D = 10 m, bearings +-120 deg), one
#: row per control rate: ``rate`` [Hz], ``r_error`` = max |r - r_continuous| over the 30 s
#: [rad/s] against the continuous-time law (integrated by python-control, DOP853 at rtol 1e-10),
#: then the numbers :func:`case_summary` quotes: ``settling_time`` [s], ``r_mean`` and
#: ``r_variation`` over the last 10 s [rad/s]. Measured with
#: :func:`varact.interop.sampled_data_error` (notebook 10 shows how). The other two bearing
#: pairs on that circle behave alike: at 1 kHz their r_mean and r_variation are within 2 % of
#: the Richardson limits too (max |r - r_continuous| about 0.12 and 0.3 rad/s).
FIGURE6_CONVERGENCE = tuple(
    dict(zip(("rate", "r_error", "settling_time", "r_mean", "r_variation"), row, strict=True))
    for row in ((50.0, 2.448, 8.72, 4.802, 0.1737), (100.0, 1.301, 8.81, 3.550, 0.2384),
                (200.0, 0.934, 8.86, 3.256, 0.2616), (400.0, 0.485, 8.885, 3.172, 0.2690),
                (800.0, 0.270, 8.898, 3.128, 0.2738), (1000.0, 0.226, 8.90, 3.117, 0.2749),
                (1600.0, 0.149, 8.903, 3.099, 0.2765)))
#: continuous-time limits of the quoted numbers (first-order Richardson from 800 and 1600 Hz)
FIGURE6_LIMITS = {"settling_time": 8.908, "r_mean": 3.070, "r_variation": 0.2792}
#: thrust limit of the reproduction vehicles [N]: never reached, so nothing is clipped
_NO_LIMIT = 1.0e3
#: circle centre [m] (the report does not give it)
_CENTRE = (0.0, 0.0)
#: length of the straight lines [m]
_LINE_LENGTH = 300.0


def report_initial_state(start: Sequence[float] = REPORT_START) -> tuple[list[float], float]:
    """Convert the report's X0 = (x, y, u, v, s, theta_m, r) into (state, s).

    Returns ``([x, y, theta_m, u, v, r], s)``, the state in varact's order and the virtual
    target's initial arc length [m].
    """
    values = [as_finite_float(f"start[{i}]", v) for i, v in enumerate(start)]
    if len(values) != 7:
        raise ValidationError("start", "7 numbers (x, y, u, v, s, theta_m, r)", len(values))
    x, y, u, v, s, theta, r = values
    return [x, y, theta, u, v, r], s


def report_crab(beta2: float, beta3: float, mass: float = 1.0, inertia: float = 1.0,
                length: float = 1.0) -> Vehicle:
    """The report's particular case (section 2.3.4) with thruster 1 lost: d = (0, 1, 1).

    Three thrusters at distance ``length`` [m] from the centre, at bearings 0, ``beta2`` and
    ``beta3`` [rad], pushing at gamma = pi/2 from the radius (columns
    ``[-sin beta_i, cos beta_i, L]``); rigid body without friction, ``mass`` [kg] and
    ``inertia`` [kg m^2]. Limits of 1 kN, never reached. Thrusters 2 and 3 must not be
    colinear (``beta2 - beta3`` not a multiple of pi).
    """
    beta2 = as_finite_float("beta2", beta2)
    beta3 = as_finite_float("beta3", beta3)
    if abs(math.sin(beta2 - beta3)) < 1e-6:
        raise ValidationError("beta3", f"a bearing not colinear with beta2 = {beta2:g} rad "
                              "(law C needs two non-colinear thrusters)", beta3)
    length = check_positive("length", length)
    thrusters = [Thruster.from_polar(length, bearing, math.pi / 2, f_min=-_NO_LIMIT,
                                     f_max=_NO_LIMIT, name=f"T{i + 1}")
                 for i, bearing in enumerate((0.0, beta2, beta3))]
    return Vehicle(thrusters, RigidBody(mass, inertia), VehicleEfficiency(3, [0.0, 1.0, 1.0]),
                   name="report-crab")


@dataclass(frozen=True)
class ReproductionCase:
    """One run of Figure 6.

    Attributes
    ----------
    beta2, beta3
        Bearings of thrusters 2 and 3 [rad].
    kind
        ``"circle"`` or ``"line"``.
    size
        Diameter [m] of a circle, or slope dy/dx of a line.
    duration
        Simulated time [s].
    control_rate
        [Hz].
    """

    beta2: float
    beta3: float
    kind: str
    size: float
    duration: float = 30.0
    control_rate: float = FIGURE6_CONTROL_RATE

    def __post_init__(self) -> None:
        if self.kind not in ("circle", "line"):
            raise ValidationError("kind", "'circle' or 'line'", self.kind)
        if self.kind == "circle":
            check_positive("size", self.size)
        else:
            as_finite_float("size", self.size)
        check_positive("duration", self.duration)
        check_positive("control_rate", self.control_rate)

    @property
    def radius(self) -> float | None:
        """Circle radius [m] (None for a line)."""
        return self.size / 2.0 if self.kind == "circle" else None

    @property
    def path_label(self) -> str:
        """``"circle D = 10 m"`` or ``"line slope 1"``."""
        if self.kind == "circle":
            return f"circle D = {self.size:g} m"
        return f"line slope {self.size:g}"

    @property
    def actuation_label(self) -> str:
        """The thruster bearings in degrees."""
        return (f"beta2 = {math.degrees(self.beta2):.0f} deg, "
                f"beta3 = {math.degrees(self.beta3):.0f} deg")

    def path(self) -> Path:
        """The path: a counter-clockwise circle about the origin, or a line from the origin."""
        if self.kind == "circle":
            return Circle(_CENTRE, self.size / 2.0)
        angle = math.atan(self.size)
        return Line((0.0, 0.0), (_LINE_LENGTH * math.cos(angle),
                                 _LINE_LENGTH * math.sin(angle)))

    def vehicle(self) -> Vehicle:
        """The report's crab with these bearings and thruster 1 lost."""
        return report_crab(self.beta2, self.beta3)


def figure6_cases(angle_pairs: Sequence[tuple[float, float]] = ANGLE_PAIRS,
                  diameters: Sequence[float] = DIAMETERS,
                  slopes: Sequence[float] = LINE_SLOPES, duration: float = 30.0,
                  control_rate: float = FIGURE6_CONTROL_RATE) -> list[ReproductionCase]:
    """Every (angle pair, path) case of Figure 6: circles first, then lines, per pair."""
    return [ReproductionCase(b2, b3, kind, size, duration, control_rate)
            for b2, b3 in angle_pairs
            for kind, sizes in (("circle", diameters), ("line", slopes))
            for size in sizes]


def convergence_statement(control_rate: float = FIGURE6_CONTROL_RATE) -> str:
    """How far the Figure 6 numbers at ``control_rate`` [Hz] are from the continuous-time law.

    Uses the row of ``FIGURE6_CONVERGENCE`` at that rate, or scales the nearest row as first
    order (error proportional to 1 / rate).
    """
    rate = check_positive("control_rate", control_rate)
    row = min(FIGURE6_CONVERGENCE, key=lambda entry: abs(math.log(entry["rate"] / rate)))
    scale = row["rate"] / rate
    parts = [f"{abs(row[key] - limit) * scale / limit:.1%} on {key}"
             for key, limit in FIGURE6_LIMITS.items() if key != "settling_time"]
    return (f"control at {rate:g} Hz (the report's: {REPORT_CONTROL_RATE:g} Hz); sampled-data "
            f"error on the 10 m circle, the hardest case: {row['r_error'] * scale:.2g} rad/s on r "
            f"(max over 30 s), " + ", ".join(parts))


def run_case(case: ReproductionCase) -> SimulationResult:
    """Simulate one case with the report's allocator and gains, from the report's X0."""
    state, s = report_initial_state()
    return simulate(case.vehicle(), case.path(), "auto", ALLOCATOR, initial_state=state,
                    initial_s=s, duration=case.duration, control_rate=case.control_rate,
                    metric_options=MetricOptions(settle_threshold=0.01),
                    label=f"{case.path_label}, {case.actuation_label}")


def run_cases(cases: Sequence[ReproductionCase], workers: int = 1) -> list[SimulationResult]:
    """Run cases, in ``workers`` local processes (see :func:`varact.sim.campaign.parallel_map`)."""
    return parallel_map(run_case, list(cases), workers=workers)


def _working_columns(vehicle: Vehicle) -> NDArray[np.float64]:
    d = vehicle.efficiency(0.0, None)
    return (vehicle.geometry * d)[:, d > 0]


def heading_energy(result: SimulationResult, case: ReproductionCase) -> NDArray[np.float64]:
    """The pendulum energy of the free heading on a circle, per control step.

    ``E = (r - nu/R)^2 / 2 + (m nu^2 / (J R)) (h_1 cos beta + h_2 sin beta)`` with
    ``h = a_3^T A_2^-1`` over the two working thrusters; constant once the vehicle is on
    the circle (see the module docstring) [rad^2/s^2].
    """
    if case.kind != "circle":
        raise ValidationError("case", "a circle case (on a line r simply settles)", case.kind)
    columns = _working_columns(result.vehicle)
    if columns.shape[1] != 2:
        raise ValidationError("case", "exactly two working thrusters", columns.shape[1])
    h = columns[2] @ np.linalg.inv(columns[:2])
    dynamics = result.vehicle.dynamics
    mass, inertia = float(dynamics.M[0, 0]), float(dynamics.M[2, 2])
    frame = result.timeseries
    nu, beta, r = (frame[name].to_numpy() for name in ("nu", "beta", "r"))
    radius = case.radius
    assert radius is not None
    scale = mass * nu**2 / (inertia * radius)
    return 0.5 * (r - nu / radius) ** 2 + scale * (h[0] * np.cos(beta) + h[1] * np.sin(beta))


def case_summary(result: SimulationResult, case: ReproductionCase, window: float = 10.0
                 ) -> dict[str, float | bool | str | None]:
    """Numbers of one case.

    Keys: ``actuation``, ``path``, ``control_rate`` [Hz], ``converged`` (settled at
    |y1| < 1 cm), ``settling_time`` [s], ``y1_final`` [m] (largest |y1| over the last
    ``window`` s), ``r_final`` [rad/s],
    ``r_variation`` (max - min of r over the last ``window`` s) [rad/s], ``r_mean`` over that
    window [rad/s], ``energy_drift`` (circles: max - min of :func:`heading_energy` over the
    last ``window`` s, divided by its mean magnitude plus its potential amplitude; None on
    lines).
    """
    window = check_positive("window", window)
    frame = result.timeseries
    t = frame["t"].to_numpy()
    last = t >= t[-1] - window + 1e-9
    r = frame["r"].to_numpy()
    summary: dict[str, float | bool | str | None] = {
        "actuation": case.actuation_label,
        "path": case.path_label,
        "control_rate": case.control_rate,
        "converged": bool(result.metrics["settled"]),
        "settling_time": result.metrics["settling_time"],
        "y1_final": float(np.abs(frame["y1"].to_numpy()[last]).max()),
        "r_final": float(r[-1]),
        "r_variation": float(np.ptp(r[last])),
        "r_mean": float(r[last].mean()),
        "energy_drift": None,
    }
    if case.kind == "circle":
        energy = heading_energy(result, case)[last]
        columns = _working_columns(result.vehicle)
        h = columns[2] @ np.linalg.inv(columns[:2])
        dynamics = result.vehicle.dynamics
        radius = case.radius
        assert radius is not None
        amplitude = float(dynamics.M[0, 0]) * float(np.hypot(*h)) / (
            float(dynamics.M[2, 2]) * radius)
        summary["energy_drift"] = float(np.ptp(energy) / (abs(energy.mean()) + amplitude))
    return summary


def plot_yaw_rates(results: Sequence[SimulationResult], cases: Sequence[ReproductionCase]):
    """The report's Figure 6: r(t) for each path, one panel per thruster arrangement.

    Returns a :class:`matplotlib.figure.Figure` (circles solid, lines dashed).
    """
    import matplotlib.pyplot as plt

    if len(results) != len(cases) or not cases:
        raise ValidationError("results", f"one result per case ({len(cases)})", len(results))
    groups: dict[str, list[int]] = {}
    for index, case in enumerate(cases):
        groups.setdefault(case.actuation_label, []).append(index)
    fig, axes = plt.subplots(len(groups), 1, figsize=(10.5, 3.2 * len(groups)), sharex=True,
                             layout="constrained", squeeze=False)
    colours = plt.get_cmap("viridis")
    for ax, (label, indices) in zip(axes[:, 0], groups.items(), strict=True):
        circles = [i for i in indices if cases[i].kind == "circle"]
        for rank, index in enumerate(indices):
            case, result = cases[index], results[index]
            if case.kind == "circle":
                colour = colours(rank / max(len(circles) - 1, 1) * 0.9)
                style = "-"
            else:
                colour, style = f"C{(rank - len(circles)) % 10}", "--"
            ax.plot(result.time, result.timeseries["r"], style, color=colour, lw=1.2,
                    label=case.path_label)
        ax.set_ylabel("yaw rate r [rad/s]")
        ax.set_title(f"thruster 1 lost, {label}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    axes[-1, 0].set_xlabel("time t [s]")
    rates = sorted({case.control_rate for case in cases})
    fig.suptitle("Report Figure 6: the free yaw rate under law C (pinv-zeta, no limits)\n"
                 + "; ".join(convergence_statement(rate) for rate in rates), fontsize=9)
    return fig


# ---------------------------------------------------------------------------------------------
# section 3.3.1.2: two colinear thrusters on the AUV, law C'


def colinear_auv(separation: float = 1.0) -> Vehicle:
    """The Lapierre-Soetanto AUV driven by two colinear thrusters only (report section 3.3.1.2).

    Both push along the body x axis, at y = -separation/2 and +separation/2 [m] (so they are
    colinear but not on one line: condition 24 holds). Limits of 100 kN, never reached.
    """
    half = check_positive("separation", separation) / 2.0
    thrusters = [Thruster(0.0, -half, 0.0, f_min=-1.0e5, f_max=1.0e5, name="starboard"),
                 Thruster(0.0, half, 0.0, f_min=-1.0e5, f_max=1.0e5, name="port")]
    return Vehicle(thrusters, LapierreAUV(), name="colinear-auv")


@dataclass(frozen=True)
class ColinearCase:
    """One law-C' run: ``kind`` ``"line"`` (slope ``size``) or ``"circle"`` (radius ``size``)."""

    kind: str
    size: float
    duration: float = 60.0
    control_rate: float = 20.0

    def path(self) -> Path:
        """The path (circle about the origin, counter-clockwise; line from the origin)."""
        if self.kind == "circle":
            return Circle(_CENTRE, check_positive("size", self.size))
        if self.kind == "line":
            angle = math.atan(as_finite_float("size", self.size))
            return Line((0.0, 0.0), (_LINE_LENGTH * math.cos(angle),
                                     _LINE_LENGTH * math.sin(angle)))
        raise ValidationError("kind", "'circle' or 'line'", self.kind)

    @property
    def label(self) -> str:
        """``"line slope 0"`` or ``"circle R = 10 m"``."""
        return f"line slope {self.size:g}" if self.kind == "line" else \
            f"circle R = {self.size:g} m"


def colinear_cases() -> list[ColinearCase]:
    """The report's colinear runs: a straight line and a circle of radius 10 m."""
    return [ColinearCase("line", 0.0), ColinearCase("circle", 10.0)]


def run_colinear(case: ColinearCase, allocator: str = ALLOCATOR) -> SimulationResult:
    """Simulate the colinear AUV on ``case`` from the report's X0 (law chosen by the selector)."""
    state, s = report_initial_state()
    return simulate(colinear_auv(), case.path(), "auto", allocator, initial_state=state,
                    initial_s=s, duration=case.duration, control_rate=case.control_rate,
                    metric_options=MetricOptions(settle_threshold=5e-3),
                    label=f"colinear AUV, {case.label}")


def steady_cross_track(result: SimulationResult, window: float = 20.0) -> float:
    """Largest |y1| [m] over the last ``window`` seconds."""
    window = check_positive("window", window)
    t = result.time
    return float(np.abs(result.timeseries["y1"].to_numpy()[t >= t[-1] - window + 1e-9]).max())
