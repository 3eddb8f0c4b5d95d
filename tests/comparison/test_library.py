"""The scenario library: the issue's scenarios are there, load, and state their expectations."""

from __future__ import annotations

import sys

import pytest

from varact import allocation
from varact.sim.library import EXPECT_KEYS, library_folder, library_scenarios, load_library

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: the issue's ten situations -> the scenario that covers each
REQUIRED = {
    "crab3 nominal, orientation task facing a point": "crab3-face-point",
    "crab3 losing one thruster (step) at t = 20 s": "crab3-step-loss",
    "crab3 efficiency ramp 1 -> 0 over 10 s": "crab3-ramp-loss",
    "crab3 asymmetric limits and 5 % dead zones": "crab3-asymmetric-deadzone",
    "aggressive path that saturates": "crab3-aggressive",
    "two colinear thrusters under C'": "twin-propeller-cprime",
    "the AUV with the report's thruster angles": "auv-report-angles",
    "the AUV losing its lateral authority (C -> C')": "auv-lateral-loss",
    "supply vessel, tunnel thrusters weakening with speed": "supply-vessel-cross-flow",
    "double failure: too little actuation": "crab3-double-failure",
    "a thruster that comes back": "crab3-outage-return",
}


def test_the_library_has_the_issues_scenarios():
    names = library_scenarios()
    assert len(names) >= 10
    missing = {what: name for what, name in REQUIRED.items() if name not in names}
    assert not missing


@pytest.mark.parametrize("name", list(library_scenarios()))
def test_scenario_file_is_named_after_its_scenario_and_states_expectations(name):
    scenario = load_library(name)
    assert scenario.name == name
    assert scenario.description
    assert scenario.expect, "every library scenario says what a correct run shows"
    assert set(scenario.expect) <= set(EXPECT_KEYS)
    assert sorted(scenario.compare) == sorted(allocation.available())
    # short runs: the whole suite must fit in the CI budget
    assert scenario.duration * scenario.control_rate <= 3000


@pytest.mark.parametrize("name", list(library_scenarios()))
def test_expectation_values_have_the_right_types(name):
    expect = load_library(name).expect
    for key in ("converges", "saturates", "pinv_zeta_follows", "pinv_zeta_violates"):
        if key in expect:
            assert isinstance(expect[key], bool), key
    for key in ("threshold", "tail", "settle_by", "orientation_error", "event_at",
                "orientation_dropped_at", "orientation_resumed_at"):
        if key in expect:
            assert isinstance(expect[key], (int, float)) and expect[key] > 0, key
    if expect.get("converges"):
        assert "threshold" in expect
    assert set(expect.get("laws", [])) <= {"C+orientation", "C", "C'", "none"}


def test_the_double_failure_expects_a_cannot_follow_event_not_convergence():
    expect = load_library("crab3-double-failure").expect
    assert expect["expect_event"] == "cannot-follow"
    assert expect["converges"] is False


def test_library_files_are_package_data():
    folder = library_folder()
    assert folder.is_dir() and folder.parent.name == "scenarios"
    root = folder.parents[2]
    pyproject = root / "pyproject.toml"
    if pyproject.exists():  # editable install: the pattern that ships the files is declared
        data = tomllib.loads(pyproject.read_text())
        assert "scenarios/library/*.toml" in data["tool"]["setuptools"]["package-data"]["varact"]


def test_unknown_library_name_is_a_value_error_naming_the_parameter():
    with pytest.raises(ValueError, match=r"^name: .*crab3-face-point"):
        load_library("no-such-scenario")
