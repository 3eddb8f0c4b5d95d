"""The ``[environment]`` table of scenario files: what it builds, and every bad value named."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from varact.errors import ScenarioError
from varact.plant import ConstantCurrent, KnownCurrentModel, SinusoidalDisturbance, StateNoise
from varact.sim.keypath import set_key
from varact.sim.scenario import parse_scenario, parse_scenario_text

if importlib.util.find_spec("tomllib"):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

BASE = """
[scenario]
name = "env"
duration = 2.0
control_rate = 20.0
[vehicle]
preset = "twin_propeller"
[path]
type = "line"
start = [0.0, 0.0]
end = [100.0, 0.0]
[initial]
state = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]
"""


def _load(environment: str):
    return parse_scenario_text(BASE + environment, "env.toml")


def test_no_environment_is_still_water():
    scenario = _load("")
    assert scenario.environment.is_still
    vehicle = scenario.vehicle
    assert (vehicle.current, vehicle.disturbance, vehicle.state_noise) == (None, None, None)
    assert scenario.controller_model is None
    assert scenario.controller_dynamics is vehicle.dynamics


def test_a_constant_current_by_speed_and_direction_or_by_velocity():
    by_speed = _load("[environment.current]\nspeed = 0.5\ndirection = 2.0\n")
    by_velocity = _load("[environment.current]\nvelocity = [0.1, -0.2]\n")
    origin = np.zeros(2)
    np.testing.assert_allclose(by_speed.vehicle.current.velocity(3.0, origin),
                               [0.5 * math.cos(2.0), 0.5 * math.sin(2.0)], rtol=1e-15)
    np.testing.assert_array_equal(by_velocity.vehicle.current.velocity(3.0, origin),
                                  [0.1, -0.2])
    assert by_speed.vehicle.current.is_steady_uniform
    assert by_speed.environment.feedforward == "none" and by_speed.controller_model is None


def test_an_expression_current_of_time_and_position():
    scenario = _load('[environment.current]\ntype = "expression"\n'
                     'vx = "0.2 * sin(0.5 * t)"\nvy = "0.01 * x - 0.02 * y"\n')
    current = scenario.vehicle.current
    t, p = 1.3, np.array([4.0, -2.0])
    np.testing.assert_allclose(current.velocity(t, p),
                               [0.2 * math.sin(0.65), 0.04 + 0.04], rtol=1e-14)
    ground = np.array([1.0, 0.5])
    # dV/dt + (dV/dp) p_dot, analytically: (0.1 cos(0.5 t), 0.01 * 1.0 - 0.02 * 0.5)
    np.testing.assert_allclose(current.rate(t, p, ground),
                               [0.1 * math.cos(0.65), 0.0], atol=1e-8)
    assert not current.is_steady_uniform


def test_sinusoids_and_band_limited_disturbances():
    waves = _load("[environment.disturbance]\ntype = \"sinusoids\"\n"
                  "amplitudes = [[10.0, 0.0, 1.0], [0.0, 5.0, 0.0]]\n"
                  "frequencies = [0.1, 0.25]\nphases = [[0.0, 0.0, 0.5], [0.0, 1.0, 0.0]]\n")
    force = waves.vehicle.disturbance.force(2.0, np.zeros(6))
    np.testing.assert_allclose(force, [10 * math.sin(2 * math.pi * 0.2),
                                       5 * math.sin(2 * math.pi * 0.5 + 1.0),
                                       math.sin(2 * math.pi * 0.2 + 0.5)], rtol=1e-14)
    noise = _load('[environment.disturbance]\ntype = "band-limited"\nframe = "inertial"\n'
                  "std = [4.0, 2.0, 1.0]\ncutoff = 0.5\nseed = 9\ncomponents = 16\n")
    disturbance = noise.vehicle.disturbance
    same = SinusoidalDisturbance.band_limited([4.0, 2.0, 1.0], 0.5, 9, 16, "inertial")
    state = np.array([0, 0, 0.7, 0, 0, 0])
    np.testing.assert_array_equal(disturbance.force(3.0, state), same.force(3.0, state))
    # variance over one period K / cutoff = 32 s is std^2 (earth axes at zero heading)
    t = np.arange(0, 32.0, 0.01)
    samples = np.array([disturbance.force(time, np.zeros(6)) for time in t])
    np.testing.assert_allclose(samples.var(axis=0), [16.0, 4.0, 1.0], rtol=1e-6)


def test_state_noise_is_seeded():
    scenario = _load("[environment.state_noise]\nstd = [0.1, 0.1, 0.01, 0.0, 0.0, 0.0]\n"
                     "seed = 4\n")
    noise = scenario.vehicle.state_noise
    np.testing.assert_array_equal(noise.sample(1.25),
                                  StateNoise([0.1, 0.1, 0.01, 0, 0, 0], 4).sample(1.25))
    state = np.arange(6.0)
    measured = scenario.vehicle.measured_state(1.25, state)
    assert np.all(measured[3:] == state[3:]) and np.any(measured[:3] != state[:3])


def test_feedforward_known_gives_the_controller_the_known_current_model():
    scenario = _load('[environment]\nfeedforward = "known"\n'
                     "[environment.current]\nvelocity = [0.0, 0.3]\n")
    model = scenario.controller_model
    assert isinstance(model, KnownCurrentModel)
    assert model.inner is scenario.vehicle.dynamics
    assert model.current is scenario.vehicle.current
    assert scenario.guidance().dynamics is model  # law C' differentiates this bias
    state = np.array([0.0, 0.0, 0.4, 1.0, 0.1, 0.05])
    nu_c, nu_c_dot = scenario.vehicle.body_current(0.0, state)
    np.testing.assert_allclose(model.bias(state),
                               scenario.vehicle.dynamics.bias_in_current(state, nu_c, nu_c_dot),
                               rtol=1e-14)


CURRENT = "[environment.current]\n"
DISTURBANCE = '[environment.disturbance]\ntype = "sinusoids"\n'
BAND = '[environment.disturbance]\ntype = "band-limited"\nstd = [1.0, 1.0, 1.0]\n'


@pytest.mark.parametrize(("text", "key", "expected"), [
    (CURRENT + "speed = -0.1\ndirection = 0.0\n", "environment.current.speed", r"\[0, inf\]"),
    (CURRENT + 'speed = 0.3\ndirection = "north"\n', "environment.current.direction",
     "a finite number"),
    (CURRENT + "speed = 0.3\n", "environment.current.direction", "required"),
    (CURRENT + "velocity = [0.3]\n", "environment.current.velocity", "2 numbers"),
    (CURRENT + "velocity = [0.3, 0.0]\nspeed = 0.3\n", "environment.current.velocity",
     "not both"),
    (CURRENT, "environment.current.speed", "speed"),
    (CURRENT + 'type = "whirl"\n', "environment.current.type", "'constant'"),
    (CURRENT + "velocity = [0.3, 0.0]\ncolour = 1\n", "environment.current.colour",
     "known key"),
    (CURRENT + 'type = "expression"\nvx = "__import__(\'os\')"\nvy = "0"\n',
     "environment.current.vx", "numpy"),
    (CURRENT + 'type = "expression"\nvx = "0.1 * z"\nvy = "0"\n', "environment.current.vx",
     "'t', 'x', 'y'"),
    (CURRENT + 'type = "expression"\nvx = "0.1"\n', "environment.current.vy", "required"),
    (CURRENT + 'type = "expression"\nvx = "log(x)"\nvy = "0"\n', "environment.current.vx",
     "finite"),
    (DISTURBANCE + "frequencies = [0.1]\n", "environment.disturbance.amplitudes",
     "rows"),
    (DISTURBANCE + "amplitudes = [[1.0, 2.0]]\nfrequencies = [0.1]\n",
     "environment.disturbance.amplitudes", "3 numbers"),
    (DISTURBANCE + "amplitudes = [[1.0, 2.0, 3.0]]\nfrequencies = [0.1, 0.2]\n",
     "environment.disturbance.frequencies", "1 frequencies"),
    (DISTURBANCE + "amplitudes = [[1.0, 2.0, 3.0]]\nfrequencies = [-0.1]\n",
     "environment.disturbance.frequencies", ">= 0"),
    (DISTURBANCE + "amplitudes = [[1.0, 2.0, 3.0]]\nfrequencies = [0.1]\n"
     "phases = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]\n", "environment.disturbance.phases",
     "1 rows"),
    (DISTURBANCE + "amplitudes = [[1.0, 2.0, 3.0]]\nfrequencies = [0.1]\nframe = \"ship\"\n",
     "environment.disturbance.frame", "'body'"),
    ("[environment.disturbance]\nstd = [1.0, 1.0, 1.0]\n", "environment.disturbance.type",
     "required"),
    ('[environment.disturbance]\ntype = "band-limited"\nstd = [1.0, -1.0, 1.0]\n'
     "cutoff = 0.5\nseed = 1\n", "environment.disturbance.std", ">= 0"),
    (BAND + "cutoff = 0.0\nseed = 1\n", "environment.disturbance.cutoff", r"\(0, inf\]"),
    (BAND + "cutoff = 0.5\nseed = -1\n", "environment.disturbance.seed", "an integer"),
    (BAND + "cutoff = 0.5\nseed = 1\ncomponents = 0\n", "environment.disturbance.components",
     "an integer"),
    (BAND + "cutoff = 0.5\nseed = 1\ncomponents = 100000\n",
     "environment.disturbance.components", "4096"),
    ("[environment.state_noise]\nstd = [0.1, 0.1, 0.1, 0.1, 0.1]\nseed = 1\n",
     "environment.state_noise.std", "6 numbers"),
    ("[environment.state_noise]\nstd = [0.1, 0.1, 0.1, 0.1, 0.1, -0.1]\nseed = 1\n",
     "environment.state_noise.std", ">= 0"),
    ("[environment.state_noise]\nstd = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]\nseed = 1.5\n",
     "environment.state_noise.seed", "an integer"),
    ('[environment]\nfeedforward = "magic"\n', "environment.feedforward", "'known'"),
    ('[environment]\nfeedforward = "known"\n', "environment.feedforward", "nothing to feed"),
    ('[environment]\nfeedforward = "known"\n' + CURRENT + 'type = "expression"\n'
     'vx = "0.1 * t"\nvy = "0"\n', "environment.feedforward", "constant current"),
    ("[environment]\ncurent = 1\n", "environment.curent", "known key"),
    ("[environment.estimator]\ngain = 1.0\n", "environment.estimator", "feedforward"),
])
def test_bad_environment_values_name_their_key_path(text, key, expected):
    with pytest.raises(ScenarioError) as caught:
        _load(text)
    message = str(caught.value)
    assert f"env.toml: {key}:" in message, message
    assert pytest.importorskip("re").search(expected, message), message


def test_a_current_on_a_frictionless_rigid_body_is_allowed_and_changes_nothing():
    """crab3's rigid body exchanges no force with the water (docs/currents.md)."""
    text = BASE.replace('"twin_propeller"', '"crab3"')
    still = parse_scenario_text(text, "c.toml").vehicle
    drifting = parse_scenario_text(text + CURRENT + "velocity = [0.2, 0.1]\n", "c.toml").vehicle
    state, forces = np.array([1.0, 2.0, 0.3, 0.4, -0.1, 0.2]), np.array([0.5, -0.2, 0.1])
    np.testing.assert_array_equal(drifting.derivative(0.0, state, forces),
                                  still.derivative(0.0, state, forces))


@pytest.mark.parametrize("key", ["environment.current.direction",
                                 "environment.current.speed", "environment.feedforward"])
def test_sweep_key_paths_reach_the_environment(key):
    data = tomllib.loads(BASE + CURRENT + "speed = 0.3\ndirection = 0.0\n")
    value = {"environment.current.direction": 1.0, "environment.current.speed": 0.2,
             "environment.feedforward": "known"}[key]
    set_key(data, "sweep.parameters[0].key", key, value)
    scenario = parse_scenario(data, "swept")
    speed = 0.2 if key.endswith("speed") else 0.3
    direction = 1.0 if key.endswith("direction") else 0.0
    np.testing.assert_allclose(scenario.vehicle.current.velocity(0.0, np.zeros(2)),
                               [speed * math.cos(direction), speed * math.sin(direction)],
                               rtol=1e-15, atol=1e-17)
    assert isinstance(scenario.controller_model, KnownCurrentModel) == key.endswith(
        "feedforward")


def test_a_swept_environment_on_a_scenario_without_one_creates_the_tables():
    data = tomllib.loads(BASE)
    set_key(data, "k", "environment.current.velocity", [0.0, 0.25])
    current = parse_scenario(data, "swept").vehicle.current
    assert isinstance(current, ConstantCurrent)
    np.testing.assert_array_equal(current.velocity(0.0, np.zeros(2)), [0.0, 0.25])


def test_the_schemas_commented_environment_block_loads_when_uncommented():
    """examples/schema.toml documents every [environment] key; uncommented, it is valid."""
    from importlib import resources

    text = (resources.files("varact") / "scenarios" / "schema.toml").read_text("utf-8")
    lines, inside = [], False
    for line in text.splitlines():
        inside = (inside or line.startswith("# [environment]")) and not line.startswith("[path]")
        if inside and (line.startswith("# [") or line[2:3].isalpha()):
            line = line[2:]
        lines.append(line)
    uncommented = "\n".join(lines).replace('preset = "crab3"', 'preset = "twin_propeller"')
    uncommented = uncommented.replace("f_max = 2.0", "rate_limit = 200.0")
    environment = parse_scenario_text(uncommented, "schema.toml").environment
    keys = {"current", "disturbance", "state_noise"}
    assert all(getattr(environment, key) is not None for key in keys)
    assert environment.feedforward == "none"


def test_feedforward_estimate_builds_a_fresh_observer_per_run():
    """``[environment.estimator]`` are the observer's options, each run gets its own observer."""
    from varact.control import CurrentObserver

    text = ('[environment]\nfeedforward = "estimate"\n[environment.current]\n'
            "velocity = [0.0, 0.3]\n[environment.estimator]\ntime_constant = 2.5\n")
    scenario = _load(text)
    assert scenario.controller_model is None  # the still-water model, corrected by the estimate
    first = scenario.environment.controller_options()["current_observer"]
    second = scenario.environment.controller_options()["current_observer"]
    assert isinstance(first, CurrentObserver) and first is not second
    assert first.time_constant == 2.5
    for bad, found in (("time_constant = -1.0", "time_constant"),
                       ("time_constnt = 1.0", "time_constnt")):
        with pytest.raises(ScenarioError, match=r"environment\.estimator\.\w+: .*"):
            _load(text.replace("time_constant = 2.5", bad))
        with pytest.raises(ScenarioError, match=found):
            _load(text.replace("time_constant = 2.5", bad))


def test_an_expression_current_that_is_constant_runs_as_the_constant_current():
    """Two routes to one current (finite-difference rate of a constant field: exactly 0)."""
    runs = []
    for current in ('velocity = [0.0, 0.3]', 'type = "expression"\nvx = "0.0"\nvy = "0.3"'):
        text = BASE.replace("duration = 2.0", "duration = 5.0")
        scenario = parse_scenario_text(text + CURRENT + current + "\n", "e.toml")
        runs.append(scenario.run("qp").timeseries)
    np.testing.assert_array_equal(runs[0][["x", "y", "theta_m", "u", "v", "r"]].to_numpy(),
                                  runs[1][["x", "y", "theta_m", "u", "v", "r"]].to_numpy())
    assert np.abs(runs[0]["y"]).max() > 1e-2  # the current did push the boat


def test_a_run_in_an_expression_current_travels_between_processes():
    """Campaign workers send results (with their vehicle) back by pickling."""
    import pickle

    scenario = _load(CURRENT + 'type = "expression"\nvx = "0.1 * cos(0.2 * t)"\n'
                     'vy = "0.3 + 0.001 * x"\n')
    copy = pickle.loads(pickle.dumps(scenario.run("qp", duration=1.0)))
    position = np.array([3.0, 1.0])
    np.testing.assert_array_equal(copy.vehicle.current.velocity(2.0, position),
                                  scenario.vehicle.current.velocity(2.0, position))
    np.testing.assert_allclose(copy.vehicle.current.velocity(2.0, position),
                               [0.1 * math.cos(0.4), 0.303], rtol=1e-15)
