"""Absurd magnitudes are refused before a run allocates or integrates anything.

Through the command line (the loader) each case exits with status 2 within a time bound,
naming the key and the limit; through :func:`varact.sim.simulate` (the API boundary) each is a
ValidationError naming the parameter. The memory estimate the limit rests on is checked
against the memory a run really takes per control step (tracemalloc).
"""

from __future__ import annotations

import subprocess
import sys
import tracemalloc

import pytest

from varact.errors import ValidationError
from varact.guidance import Circle
from varact.plant import crab3
from varact.sim import simulate

SCENARIO = """
[scenario]
name = "absurd"
duration = {duration}
control_rate = {control_rate}
{step}
[vehicle]
preset = "crab3"
[path]
type = "circle"
center = [0.0, 0.0]
radius = 10.0
[guidance]
speed = {speed}
[initial]
state = [{x}, -12.0, 0.0, 0.0, 0.0, 0.0]
"""
DEFAULTS = {"duration": 1.0, "control_rate": 100.0, "step": "", "speed": 1.0, "x": 0.0}

CASES = [
    ("duration-1e12", {"duration": 1e12}, "scenario.duration", "10,000,000"),
    ("duration-1e308", {"duration": 1e308}, "scenario.duration", "MAX_MAGNITUDE = 1e+12"),
    ("rate-1e-300", {"control_rate": 1e-300}, "scenario.control_rate", "at least one"),
    ("rate-1e9", {"duration": 60.0, "control_rate": 1e9}, "scenario.duration", "10,000,000"),
    ("step-1e-300", {"step": "integration_step = 1e-300"}, "scenario.integration_step",
     "100,000,000"),
    ("start-1e300", {"x": 1e300}, "initial.state", "MAX_MAGNITUDE = 1e+12"),
    ("start-1e10", {"x": 1e10}, "initial.state", "MAX_POSITION = 1e+08"),
    ("speed-5e-324", {"speed": 5e-324}, "guidance.speed", "1e-06"),
]


#: cases that hang the unfixed loader run in a subprocess with a timeout; the others in-process
HANGS = {"step-1e-300"}


@pytest.mark.parametrize(("case", "values", "key", "limit"), CASES, ids=[c[0] for c in CASES])
def test_absurd_scenario_is_refused_fast_naming_the_limit(case, values, key, limit, tmp_path,
                                                          capsys, monkeypatch):
    path = tmp_path / f"{case}.toml"
    path.write_text(SCENARIO.format(**{**DEFAULTS, **values}))
    out = tmp_path / "out"
    arguments = ["run", str(path), "--out", str(out), "--no-figures"]
    if case in HANGS:
        try:
            result = subprocess.run([sys.executable, "-m", "varact.cli", *arguments],
                                    cwd=tmp_path, capture_output=True, text=True, check=False,
                                    timeout=120)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{case}: not refused within 120 s")
        code, stderr = result.returncode, result.stderr
    else:
        from varact.cli import main

        monkeypatch.chdir(tmp_path)
        code = main(arguments)
        stderr = capsys.readouterr().err
    assert code == 2, stderr[-2000:]
    assert "Traceback" not in stderr
    assert str(path) in stderr and key in stderr and limit in stderr
    assert not out.exists()


API_CASES = [
    ({"duration": 1e12}, "duration"),
    ({"duration": 1e308}, "duration"),
    ({"control_rate": 1e-300}, "control_rate"),
    ({"control_rate": 1e9}, "duration"),
    ({"initial_state": (1e300, 0.0, 0.0, 0.0, 0.0, 0.0)}, "initial_state"),
]


@pytest.mark.parametrize(("kwargs", "parameter"), API_CASES,
                         ids=[next(iter(c[0])) + "=" + str(next(iter(c[0].values())))[:10]
                              for c in API_CASES])
def test_simulate_refuses_absurd_magnitudes_before_allocating(kwargs, parameter):
    with pytest.raises(ValidationError) as info:
        simulate(crab3(), Circle((0.0, 0.0), 10.0), **kwargs)
    assert info.value.name == parameter


def test_a_run_at_the_limit_is_accepted_by_the_budget():
    from varact.sim.budget import MAX_CONTROL_STEPS, check_run_budget

    budget = check_run_budget(MAX_CONTROL_STEPS / 100.0 / 10, 100.0, 10, 1)
    assert budget.control_steps == MAX_CONTROL_STEPS // 10
    assert budget.integration_steps == MAX_CONTROL_STEPS
    with pytest.raises(ValidationError, match="MAX_INTEGRATION_STEPS"):
        check_run_budget(MAX_CONTROL_STEPS / 100.0, 100.0, 11, 1)


@pytest.mark.slow
def test_memory_estimate_bounds_the_memory_a_run_takes_per_step():
    from varact.sim.budget import check_run_budget
    from varact.sim.library import library_scenarios
    from varact.sim.scenario import load_scenario

    scenario = load_scenario(library_scenarios()["crab3-step-loss"])
    peaks = []
    for duration in (2.0, 12.0):
        tracemalloc.start()
        try:
            scenario.run("pinv-zeta", duration=duration, progress=False)
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
    steps = 10.0 * scenario.control_rate
    measured = (peaks[1] - peaks[0]) / steps  # bytes per control step
    estimated = check_run_budget(1.0, scenario.control_rate, 1,
                                 scenario.vehicle.n_thrusters).memory_bytes / scenario.control_rate
    assert measured < estimated < 3.0 * measured, (measured, estimated)


MAGNITUDE_CASES = [
    ("radius = 10.0", "radius = 1e308", "path.radius"),
    ("radius = 10.0", "radius = 5e-324", "path.radius"),
    ("speed = {speed}", "speed = 1.0\nk_s = 1e308", "guidance.k_s"),
    ("center = [0.0, 0.0]", "center = [1e300, 0.0]", "path.center"),
]


@pytest.mark.parametrize(("old", "new", "key"), MAGNITUDE_CASES,
                         ids=[c[1].split("\n")[-1] for c in MAGNITUDE_CASES])
def test_numbers_beyond_any_marine_robot_are_refused_by_the_loader(old, new, key, tmp_path):
    from varact.errors import ScenarioError
    from varact.sim import load_scenario

    path = tmp_path / "magnitude.toml"
    path.write_text(SCENARIO.replace(old, new).format(**DEFAULTS))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == key
