"""Sweep files: key paths, grids, seeded random samples, and checks before anything runs."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from varact.errors import ScenarioError, ValidationError
from varact.sim.keypath import parse_key_path, set_key
from varact.sim.library import library_scenarios
from varact.sim.scenario import parse_scenario
from varact.sim.sweep import (
    library_sweeps,
    load_sweep,
    parse_sweep,
    resolve_runs,
    run_key,
)
from varact.sim.sweep_runner import run_sweep

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def test_key_paths_reach_tables_arrays_of_tables_and_vectors():
    assert parse_key_path("k", "efficiency[0].time") == ["efficiency", 0, "time"]
    data = {"efficiency": [{"time": 1.0}, {"time": 2.0}], "initial": {"state": [0.0] * 6}}
    set_key(data, "k", "efficiency[1].time", 7.5)
    set_key(data, "k", "initial.state[1]", -3.0)
    set_key(data, "k", "allocation.options.solver", "daqp")  # missing tables are created
    assert data["efficiency"] == [{"time": 1.0}, {"time": 7.5}]
    assert data["initial"]["state"] == [0.0, -3.0, 0.0, 0.0, 0.0, 0.0]
    assert data["allocation"] == {"options": {"solver": "daqp"}}


@pytest.mark.parametrize(("path", "words"), [
    ("efficiency[2].time", "has 2 items"),
    ("initial.state[1].x", "is a value"),
    ("initial[0]", "is a table"),
    ("guidance..speed", "key path"),
    ("guidance.speed[x]", "key path"),
])
def test_a_key_path_that_cannot_be_set_names_itself(path, words):
    data = {"efficiency": [{"time": 1.0}, {"time": 2.0}], "initial": {"state": [0.0] * 6}}
    with pytest.raises(ValidationError, match=r"^sweep\.parameters\[0\]\.key") as caught:
        set_key(data, "sweep.parameters[0].key", path, 1.0)
    assert words in str(caught.value) and path in str(caught.value)


def test_a_grid_is_the_product_of_the_parameters_and_each_run_has_its_values(
        write_sweep, texts):
    runs = resolve_runs(load_sweep(write_sweep()))
    assert len(runs) == 2 * 2 * 2
    combos = {(r.values["initial.state[1]"], r.values["efficiency[0].time"],
               r.values["allocation.allocator"]) for r in runs}
    assert combos == {(y, t, a) for y in (-0.5, 0.8) for t in (1.0, 3.0)
                      for a in ("qp", "pinv-clip")}
    for run in runs:
        scenario = parse_scenario(run.scenario)
        assert scenario.initial_state[1] == run.values["initial.state[1]"]
        assert scenario.allocator == run.allocator == run.values["allocation.allocator"]
    assert len({run.key for run in runs}) == len(runs)
    # the key is the resolved scenario's: the same scenario text gives the same key
    base = tomllib.loads(texts["scenario"])
    assert run_key(base, None) == run_key(tomllib.loads(texts["scenario"]), None)
    assert run_key(base, None) != run_key(base, 5.0)


def test_the_swept_fault_time_is_when_the_fault_happens(write_sweep):
    runs = resolve_runs(load_sweep(write_sweep()))
    for run in runs[:4:3]:
        result = parse_scenario(run.scenario).run(progress=False)
        assert result.fault_times == [run.values["efficiency[0].time"]]


RANDOM = """
[sweep]
mode = "random"
runs = 40
seed = {seed}
metrics = ["y1_max"]

[[sweep.parameters]]
key = "guidance.speed"
low = 0.2
high = 2.0
log = true

[[sweep.parameters]]
key = "efficiency[0].value"
low = 0.0
high = 0.5

[[sweep.parameters]]
key = "path.at_end"
choices = ["stop", "hold"]

[[sweep.parameters]]
key = "allocation.allocator"
values = ["qp", "wls"]
"""


def _draws(write_sweep, seed):
    runs = resolve_runs(load_sweep(write_sweep(RANDOM.format(seed=seed), name=f"r{seed}.toml")))
    return runs, [tuple(run.values.values()) for run in runs]


def test_a_random_sample_is_seeded_in_range_and_crossed_with_listed_values(write_sweep):
    runs, first = _draws(write_sweep, 3)
    _, again = _draws(write_sweep, 3)
    _, other = _draws(write_sweep, 4)
    assert first == again and first != other
    assert len(runs) == 40 * 2
    speeds = np.array([run.values["guidance.speed"] for run in runs[::2]])
    values = np.array([run.values["efficiency[0].value"] for run in runs[::2]])
    assert np.all((speeds >= 0.2) & (speeds <= 2.0)) and np.all((values >= 0) & (values <= 0.5))
    # log-uniform: log(speed) is spread over [log 0.2, log 2], about half below the middle
    below = np.mean(np.log(speeds) < (math.log(0.2) + math.log(2.0)) / 2)
    assert 0.25 < below < 0.75
    assert {run.values["path.at_end"] for run in runs} == {"stop", "hold"}
    # each draw runs with every listed allocator, on the same values
    for a, b in zip(runs[::2], runs[1::2], strict=True):
        assert (a.allocator, b.allocator) == ("qp", "wls")
        assert {k: v for k, v in a.values.items() if k != "allocation.allocator"} == \
            {k: v for k, v in b.values.items() if k != "allocation.allocator"}


BAD_KEY = """
[sweep]
metrics = ["y1_max"]
[[sweep.parameters]]
key = "guidance.speed"
values = [0.5, 1.0]
[[sweep.parameters]]
key = "{key}"
values = [{value}]
"""


@pytest.mark.parametrize(("key", "value"), [
    ("guidance.sped", "1.0"),              # a key the scenario loader does not know
    ("efficiency[1].time", "1.0"),         # no second [[efficiency]]
    ("initial.state[7]", "1.0"),           # a 6-vector
    ("allocation.allocator", '"nope"'),    # a value the loader rejects
    ("allocation.options.no_such", "1"),   # an option qp does not take
])
def test_a_bad_key_path_fails_before_anything_runs_naming_it(write_sweep, tmp_path, key,
                                                              value):
    sweep = load_sweep(write_sweep(BAD_KEY.format(key=key, value=value)))
    store = tmp_path / "out" / "runs.parquet"
    with pytest.raises(ValidationError) as caught:
        run_sweep(sweep, store)
    assert key.split("[")[0].split(".")[-1] in str(caught.value)
    assert key in str(caught.value) or isinstance(caught.value, ScenarioError)
    assert not store.exists()


@pytest.mark.parametrize(("table", "key"), [
    ('mode = "random"\nmetrics = ["y1_max"]', "sweep.runs"),
    ('runs = 3\nmetrics = ["y1_max"]', "sweep.runs"),
    ('metrics = ["y1_maxx"]', "sweep.metrics"),
    ('metrics = ["command_step_after_fault"]', "sweep.metrics"),
    ('metrics = ["y1_max"]\nmode = "grdi"', "sweep.mode"),
    ('metrics = ["y1_max"]\nstore = "x"', "sweep.store"),
    ('metrics = ["y1_max"]\nscenario = "no-such-scenario"', "sweep.scenario"),
])
def test_a_bad_sweep_table_names_its_key(write_sweep, table, key):
    text = f"[sweep]\n{table}\n[[sweep.parameters]]\nkey = 'guidance.speed'\nvalues = [1.0]\n"
    with pytest.raises(ScenarioError, match=rf"tiny\.toml: {key.replace('.', '[.]')}"):
        load_sweep(write_sweep(text))


@pytest.mark.parametrize(("parameter", "key"), [
    ("values = [1.0]\nlow = 0.0\nhigh = 1.0", "values"),
    ("low = 1.0\nhigh = 0.5\nnum = 2", "high"),
    ("low = 0.0\nhigh = 1.0", "num"),
    ("choices = [1.0, 2.0]", "choices"),
    ("values = []", "values"),
    ("low = 0.0\nhigh = 1.0\nnum = 3\nlog = true", "low"),
    ("low = 0.5\nhigh = 1.0\nnum = 3 # random", "num"),
])
def test_a_bad_parameter_names_its_key(write_sweep, parameter, key):
    mode = 'mode = "random"\nruns = 2\n' if "random" in parameter else ""
    parameter = parameter.replace("# random", "")
    text = f"[sweep]\n{mode}[[sweep.parameters]]\nkey = 'guidance.speed'\n{parameter}\n"
    with pytest.raises(ScenarioError, match=rf"sweep\.parameters\[0\]\.{key}"):
        load_sweep(write_sweep(text))


def test_the_library_sweeps_resolve_and_stay_out_of_the_scenario_list():
    sweeps = library_sweeps()
    assert "crab3-fault-time" in sweeps
    assert not set(sweeps) & set(library_scenarios())
    for path in sweeps.values():
        sweep = load_sweep(path)
        runs = resolve_runs(sweep)
        assert len(runs) >= 10
        assert {run.allocator for run in runs} >= {"qp", "wls"}


def test_a_sweep_of_a_scenario_file_beside_it(tmp_path, texts):
    (tmp_path / "base.toml").write_text(texts["scenario"], encoding="utf-8")
    sweep_text = texts["grid"].replace('name = "tiny"', 'name = "tiny"\nscenario = "base.toml"')
    (tmp_path / "s.toml").write_text(sweep_text, encoding="utf-8")
    runs = resolve_runs(load_sweep(tmp_path / "s.toml"))
    assert len(runs) == 8 and runs[0].name == "tiny-line"
    both = sweep_text + texts["scenario"]
    with pytest.raises(ScenarioError, match="sweep.scenario"):
        parse_sweep(tomllib.loads(both), str(tmp_path / "s.toml"))
