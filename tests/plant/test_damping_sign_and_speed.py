"""Damping signs, the speed a tunnel-thruster efficiency reads, and efficiency sequences.

- A negative diagonal damping entry (the tabulated sign, X_u = -4.03, typed into D) is
  anti-damping: refused with a hint; with the right sign a free-running vehicle loses energy.
- ``"surge-speed"`` reads |u|, ``"ground-speed"`` reads sqrt(u^2 + v^2): they differ exactly
  when the vehicle crabs.
- Several ``[[efficiency]]`` entries of one thruster run in turn ("lost, then back"), in closed
  loop identical to the same schedule written in Python.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from varact.errors import ScenarioError, ValidationError
from varact.plant import Fossen3DOF, LapierreAUV, StepEfficiency, crab3
from varact.plant.integrators import integrate
from varact.sim import columns, parse_scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def test_tabulated_negative_linear_damping_is_refused_with_the_sign_hint():
    with pytest.raises(ValidationError) as info:
        Fossen3DOF(10.0, 5.0, linear_damping=np.diag([-4.03, 6.0, 2.0]))
    assert info.value.name == "linear_damping[0][0]"
    assert "X_u" in str(info.value) and "tabulated" in str(info.value)
    assert "4.03" in str(info.value)
    with pytest.raises(ValidationError, match=r"quadratic_damping\[2\]\[2\]"):
        Fossen3DOF(10.0, 5.0, quadratic_damping=np.diag([1.0, 1.0, -0.5]))


def test_lapierre_auv_refuses_a_damping_derivative_with_the_wrong_sign():
    with pytest.raises(ValidationError) as info:
        LapierreAUV(X_uu=35.0)
    assert info.value.name == "X_uu" and "tabulated" in str(info.value)


def test_accepted_damping_dissipates_energy_of_free_motion():
    # with D = diag(4.03, 6, 2) and no thrust, the kinetic energy 1/2 nu' M nu decays
    # monotonically (dE/dt = -nu' D nu < 0); the refused sign would make it grow
    dynamics = Fossen3DOF(10.0, 5.0, linear_damping=np.diag([4.03, 6.0, 2.0]), coriolis=True)
    state = np.array([0.0, 0.0, 0.0, 1.0, 0.5, 0.3])

    def energy(x):
        nu = x[3:]
        return 0.5 * nu @ dynamics.M @ nu

    def derivative(t, x):
        c, s = np.cos(x[2]), np.sin(x[2])
        u, v, r = x[3:]
        nu_dot = dynamics.M_inv @ (-dynamics.bias(x))
        return np.array([c * u - s * v, s * u + c * v, r, *nu_dot])

    energies = [energy(state)]
    for k in range(200):
        state = integrate(derivative, 0.01 * k, state, 0.01)
        energies.append(energy(state))
    assert np.all(np.diff(energies) < 0)
    # the surge-only decay is exponential with rate X_u / m: check it against the analytic
    # solution on a pure-surge start
    surge = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    for k in range(100):
        surge = integrate(derivative, 0.01 * k, surge, 0.01)
    assert surge[3] == pytest.approx(np.exp(-4.03 / 10.0 * 1.0), rel=1e-8)


SCENARIO = """
[scenario]
name = "plant"
duration = {duration}
control_rate = 50.0
[vehicle]
{vehicle}
[path]
type = "circle"
center = [0.0, 0.0]
radius = 10.0
[guidance]
speed = 1.0
[guidance.orientation]
type = "fixed"
heading = 0.785398
[initial]
state = [-4.0, -12.0, 0.0, 0.5, 0.0, 0.0]
{efficiency}
"""
CRAB3 = 'preset = "crab3"'


def _scenario(vehicle=CRAB3, efficiency="", duration=2.0):
    text = SCENARIO.format(vehicle=vehicle, efficiency=efficiency, duration=duration)
    return parse_scenario(tomllib.loads(text), "plant.toml")


def test_scenario_with_tabulated_damping_sign_names_the_key():
    vehicle = ('name = "x"\n[[vehicle.thrusters]]\nx = 0.0\ny = 0.0\nangle = 0.0\nf_min = -1.0\n'
               'f_max = 1.0\n[vehicle.dynamics]\nmodel = "fossen3dof"\nmass = 10.0\n'
               "inertia = 5.0\nlinear_damping = [[-4.03, 0, 0], [0, 6, 0], [0, 0, 2]]")
    with pytest.raises(ScenarioError) as info:
        _scenario(vehicle)
    assert info.value.key == "vehicle.dynamics.linear_damping[0][0]"
    assert "tabulated" in str(info.value)


def _speed_entry(kind: str) -> str:
    return (f'[[efficiency]]\nthruster = 0\ntype = "{kind}"\ncritical_speed = 2.0\n'
            "minimum = 0.1\n")


@pytest.mark.parametrize(("kind", "expected"), [
    ("surge-speed", 1.0 - 0.6 / 2.0),          # reads |u| = 0.6
    ("speed", 1.0 - 0.6 / 2.0),                # the former name, still surge
    ("ground-speed", 1.0 - 1.0 / 2.0),         # reads sqrt(0.6^2 + 0.8^2) = 1
])
def test_speed_efficiency_reads_the_named_speed(kind, expected):
    vehicle = _scenario(efficiency=_speed_entry(kind)).vehicle
    crabbing = np.array([0.0, 0.0, 0.3, -0.6, 0.8, 0.1])
    assert vehicle.efficiency(0.0, crabbing)[0] == pytest.approx(expected, abs=1e-15)
    # pure sway: the surge measure sees no speed, the ground one sees all of it
    sway = np.array([0.0, 0.0, 0.0, 0.0, 1.9, 0.0])
    value = vehicle.efficiency(0.0, sway)[0]
    assert value == (1.0 if kind != "ground-speed" else pytest.approx(0.1))


LOST_THEN_BACK = ('[[efficiency]]\nthruster = 0\ntype = "step"\ntime = 5.0\nvalue = 0.0\n'
                  '[[efficiency]]\nthruster = 0\ntype = "step"\ntime = 15.0\nbefore = 0.0\n'
                  "value = 1.0\n")


def _modes(frame):
    laws = frame["law"].tolist()
    return [law for k, law in enumerate(laws) if k == 0 or laws[k - 1] != law]


@pytest.mark.slow
def test_lost_then_back_in_closed_loop_matches_the_python_schedule():
    scenario = _scenario(efficiency=LOST_THEN_BACK, duration=35.0)
    result = scenario.run("qp", progress=False)
    frame = result.timeseries
    t, d0 = frame["t"].to_numpy(), frame[columns.efficiency_column(0)].to_numpy()
    np.testing.assert_array_equal(d0, np.where((t >= 5.0) & (t < 15.0), 0.0, 1.0))
    # the heading task is dropped while T1 is lost and resumes when it is back
    assert _modes(frame) == ["C+orientation", "C", "C+orientation"]
    assert sorted(result.fault_times) == [5.0, 15.0]
    last = t >= 30.0
    assert np.abs(frame["orientation_error"].to_numpy()[last]).max() < 0.05
    assert np.abs(frame["y1"].to_numpy()[last]).max() < 0.05
    # the same schedule in Python gives the same run, step for step
    from varact.plant import CallableEfficiency
    from varact.sim import simulate

    def lost_then_back(time, state):
        return StepEfficiency(15.0, 1.0, 0.0)(time) if time >= 15.0 else \
            StepEfficiency(5.0, 0.0)(time)

    vehicle = crab3().with_efficiency({0: CallableEfficiency(lost_then_back, (5.0, 15.0),
                                                             depends_on_state=False)})
    python = simulate(vehicle, None, scenario.guidance(), "qp",
                      initial_state=scenario.initial_state, duration=35.0, control_rate=50.0)
    for column in ("x", "y", "theta_m", "y1"):
        np.testing.assert_allclose(frame[column], python.timeseries[column], rtol=0, atol=1e-12)


def test_entries_of_one_thruster_must_be_in_time_order():
    backwards = LOST_THEN_BACK.replace("time = 15.0", "time = 3.0")
    with pytest.raises(ScenarioError) as info:
        _scenario(efficiency=backwards)
    assert info.value.key == "efficiency[1].time"
    constant_second = ('[[efficiency]]\nthruster = 0\ntype = "step"\ntime = 5.0\nvalue = 0.0\n'
                       '[[efficiency]]\nthruster = 0\ntype = "constant"\nvalue = 0.5\n')
    with pytest.raises(ScenarioError, match="efficiency\\[1\\]"):
        _scenario(efficiency=constant_second)
