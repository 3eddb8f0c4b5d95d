"""Ready-made vehicles used in the examples, the tests and the source report.

Each preset documents where its numbers come from and the limits chosen for it.
"""

from __future__ import annotations

import math

import numpy as np

from varact.plant.dynamics import Fossen3DOF, LapierreAUV, RigidBody
from varact.plant.efficiency import SpeedDependentEfficiency, VehicleEfficiency
from varact.plant.thruster import Thruster
from varact.plant.vehicle import Vehicle

__all__ = ["PRESETS", "crab3", "seed_auv", "supply_vessel", "twin_propeller", "vectored_rov"]


def _tangential_thrusters(
    bearings: tuple[float, ...],
    radius: float,
    f_min: float,
    f_max: float,
    rate_limit: float | None,
    dead_zone: float = 0.0,
) -> list[Thruster]:
    """Thrusters on a circle of ``radius`` pushing tangentially (gamma = -pi/2)."""
    return [
        Thruster.from_polar(radius, bearing, -math.pi / 2, f_min=f_min, f_max=f_max,
                            dead_zone=dead_zone, rate_limit=rate_limit, name=f"T{i + 1}")
        for i, bearing in enumerate(bearings)
    ]


def crab3(
    mass: float = 1.0,
    inertia: float = 1.0,
    f_max: float = 2.0,
    f_min: float | None = None,
    dead_zone: float = 0.0,
    rate_limit: float | None = 20.0,
) -> Vehicle:
    """The source report's frictionless "crab": three tangential thrusters on a unit circle.

    Thrusters at bearings 0, 2 pi/3 and -2 pi/3 (L = 1 m) push tangentially, giving
    ``A' = [[0, .866, -.866], [-1, .5, .5], [-1, -1, -1]]`` (rank 3). Losing any one leaves
    two non-colinear thrusters (law C). Dynamics: :class:`RigidBody` with m = J = 1 as in the
    report's simulations.

    Limits chosen: +-2 N (20 times the 0.1 N a 10 m circle at 1 m/s needs, so nominal runs
    do not saturate, while aggressive paths do), rate limit 20 N/s, no dead zone.
    ``f_min`` defaults to ``-f_max``.
    """
    thrusters = _tangential_thrusters(
        (0.0, 2 * math.pi / 3, -2 * math.pi / 3), 1.0,
        f_min=-f_max if f_min is None else f_min, f_max=f_max,
        rate_limit=rate_limit, dead_zone=dead_zone)
    return Vehicle(thrusters, RigidBody(mass, inertia), name="crab3")


def seed_auv(f_max: float = 400.0, rate_limit: float | None = 2000.0) -> Vehicle:
    """The Lapierre-Soetanto AUV with the report's three thrusters (bearings 0, 2 pi/3, -2.5 rad).

    Dynamics: :class:`LapierreAUV` with the coefficients of reference-data.md. Thrusters:
    tangential at L = 1 m, like the crab, at the bearings of the report's AUV runs. Limits
    chosen: +-400 N each (the surge drag at 1 m/s is 35 N and the sway drag 1 kN at 1 m/s,
    so cruising at 1 m/s uses a fraction of it), rate limit 2 kN/s.
    """
    thrusters = _tangential_thrusters((0.0, 2 * math.pi / 3, -2.5), 1.0, f_min=-f_max,
                                      f_max=f_max, rate_limit=rate_limit)
    return Vehicle(thrusters, LapierreAUV(), name="seed_auv")


def twin_propeller(rate_limit: float | None = 200.0) -> Vehicle:
    """An Otter-like twin-propeller surface vehicle: the natural law C' case.

    Two propellers at y = -0.395 m (starboard) and +0.395 m (port) pushing along +x (columns
    ``[1, 0, 0.395]`` and ``[1, 0, -0.395]``), 120 N ahead and 67 N astern each, rate
    limit 200 N/s. Dynamics: :class:`Fossen3DOF` with numbers in the spirit of Fossen's Otter
    model (hull plus payload m = 80 kg, radius of gyration 0.25 L with L = 2 m, added mass
    0.1 m in surge, 1.5 m in sway and 1.7 I_z in yaw, surge damping that gives about 3 m/s
    at full thrust, sway and yaw time constants of about 1 s). Surge is easier than sway
    (m11/m22 = 0.44), the preferential direction law C' needs.
    """
    mass, length = 80.0, 2.0
    inertia = mass * (0.25 * length) ** 2
    added_mass = np.diag([0.1 * mass, 1.5 * mass, 1.7 * inertia])
    total = np.diag([mass, mass, inertia]) + added_mass
    linear_damping = np.diag([77.5, total[1, 1] / 1.0, total[2, 2] / 1.0])
    quadratic_damping = np.diag([0.0, 0.0, 10.0])
    dynamics = Fossen3DOF(mass, inertia, added_mass=added_mass,
                          linear_damping=linear_damping, quadratic_damping=quadratic_damping)
    # y is to port (z up): the starboard propeller (y < 0) turns the bow to port (N > 0).
    thrusters = [
        Thruster(0.0, -0.395, 0.0, f_min=-67.0, f_max=120.0, rate_limit=rate_limit,
                 name="starboard"),
        Thruster(0.0, 0.395, 0.0, f_min=-67.0, f_max=120.0, rate_limit=rate_limit,
                 name="port"),
    ]
    return Vehicle(thrusters, dynamics, name="twin_propeller")


def supply_vessel(critical_speed: float = 4.0, minimum_efficiency: float = 0.0) -> Vehicle:
    """Fossen's supply vessel with four tunnel thrusters and two main propellers.

    Tunnel thrusters (pure sway) at x = 30, 22, -22, -30 m, +-200 kN, rate limit 50 kN/s;
    main propellers (pure surge) at y = -8 and +8 m, 800 kN ahead and 500 kN astern, rate limit
    100 kN/s. The tunnel thrusters lose effect with forward speed (cross flow):
    ``d(u) = clip(1 - |u| / critical_speed, minimum_efficiency, 1)`` with U_c = 4 m/s by
    default, so above 4 m/s only the colinear main propellers remain. Dynamics:
    :meth:`Fossen3DOF.supply_vessel` with Coriolis terms, since it runs at speed.

    Law C' is *not* available for this model: its inertia matrix couples sway and yaw
    (M[1, 2] != 0), so the sideslip's second derivative would depend on the yaw jerk, and
    :class:`~varact.guidance.LawCPrime` refuses it. With ``minimum_efficiency = 0`` the path
    therefore cannot be followed above U_c (the selector reports it); a small residual
    efficiency (e.g. 0.1-0.2, tunnels rarely lose all effect) keeps law C available.

    Note: reference-data.md lists the main propellers' moment row as [-8, 8] for y = -8, +8;
    with the column ``x sin a - y cos a`` a propeller at y = -8 m pushing ahead gives +8 N m/N
    (it turns the bow to port with z up). The geometry, not the table's signs, is used here.
    """
    tunnels = [Thruster(x, 0.0, math.pi / 2, f_min=-2.0e5, f_max=2.0e5, rate_limit=5.0e4,
                        name=f"tunnel{i + 1}") for i, x in enumerate((30.0, 22.0, -22.0, -30.0))]
    mains = [Thruster(0.0, y, 0.0, f_min=-5.0e5, f_max=8.0e5, rate_limit=1.0e5,
                      name=f"main{i + 1}") for i, y in enumerate((-8.0, 8.0))]
    tunnel_efficiency = SpeedDependentEfficiency(critical_speed, minimum_efficiency)
    efficiency = VehicleEfficiency(6, {i: tunnel_efficiency for i in range(4)})
    return Vehicle(tunnels + mains, Fossen3DOF.supply_vessel(coriolis=True), efficiency,
                   name="supply_vessel")


def vectored_rov(f_max: float = 40.0, rate_limit: float | None = 200.0) -> Vehicle:
    """A small ROV with four horizontal thrusters vectored at 45 deg, and no preferred direction.

    Thrusters at the corners (x, y) = (+-0.2, +-0.1) m: ``front-port`` (0.2, 0.1) and
    ``rear-starboard`` (-0.2, -0.1) push along +-45 deg (antiparallel, on the parallel lines
    x - y = +-0.1 m, so together they give a force along 45 deg and a moment, arm 0.0707 m);
    ``front-starboard`` (0.2, -0.1) and ``rear-port`` (-0.2, 0.1) along -45 / 135 deg, the other
    antiparallel pair. All four: rank 3. Losing one pair leaves rank 2, one force axis and a
    moment: the vectoring law's case.

    Dynamics: :class:`Fossen3DOF` in the spirit of a BlueROV2-class vehicle but made
    *symmetric* on purpose: m = 12 kg, I_z = 0.3 kg m^2, equal added mass 6 kg in surge and
    sway (0.2 kg m^2 in yaw), equal linear damping 10 N s/m in surge and sway (1 N m s in yaw),
    no quadratic damping. Surge and sway are then identical: no preferential direction, law C'
    is unavailable for every axis (its factor is cos(2 a) (m22 - m11) / ... = 0). Limits
    chosen: +-40 N per thruster (about 2 m/s top speed against the damping with one pair),
    rate limit 200 N/s.
    """
    corners = (("front-port", 0.2, 0.1, 0.25 * math.pi),
               ("front-starboard", 0.2, -0.1, -0.25 * math.pi),
               ("rear-port", -0.2, 0.1, 0.75 * math.pi),
               ("rear-starboard", -0.2, -0.1, -0.75 * math.pi))
    thrusters = [Thruster(x, y, angle, f_min=-f_max, f_max=f_max, rate_limit=rate_limit,
                          name=name) for name, x, y, angle in corners]
    dynamics = Fossen3DOF(12.0, 0.3, added_mass=np.diag([6.0, 6.0, 0.2]),
                          linear_damping=np.diag([10.0, 10.0, 1.0]))
    return Vehicle(thrusters, dynamics, name="vectored_rov")


#: name -> preset factory
PRESETS = {
    "crab3": crab3,
    "seed_auv": seed_auv,
    "twin_propeller": twin_propeller,
    "supply_vessel": supply_vessel,
    "vectored_rov": vectored_rov,
}
