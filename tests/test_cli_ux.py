"""The command line a new user meets: refused mistakes, suggestions, listings, help texts.

Every refusal here must happen before any simulation runs (the calls return at once).
"""

import argparse

import pytest

from varact.cli import build_parser, main

LIBRARY = ("auv-lateral-loss", "auv-report-angles", "crab3-aggressive",
           "crab3-asymmetric-deadzone", "crab3-double-failure", "crab3-face-point",
           "crab3-outage-return", "crab3-ramp-loss", "crab3-step-loss",
           "supply-vessel-cross-flow", "twin-propeller-cprime")


def _exit(argv, capsys):
    """Exit status and stderr of ``varact argv`` (argparse errors exit via SystemExit)."""
    try:
        status = main(argv)
    except SystemExit as stop:
        status = stop.code
    return status, capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    ["run", "crab3-loss", "--duration", "0"],
    ["run", "crab3-loss", "--duration", "-1"],
    ["compare", "crab3-loss", "--duration", "0"],
    ["demo", "--duration", "0"],
    ["run", "crab3-loss", "--duration", "nan"],
])
def test_zero_negative_or_nan_duration_is_refused(argv, capsys, tmp_path):
    status, err = _exit(argv + ["--out", str(tmp_path / "out")], capsys)
    assert status == 2
    assert "--duration" in err and "> 0" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", [["compare", "crab3-loss"], ["demo"], ["bench"]])
@pytest.mark.parametrize("value", ["", ",", "qp,,hqp"])
def test_empty_allocator_names_are_refused(command, value, capsys):
    status, err = _exit(command + ["--allocators", value], capsys)
    assert status == 2
    assert "--allocators" in err and "empty name" in err


@pytest.mark.parametrize("command", [["compare", "crab3-loss"], ["demo"], ["bench"]])
@pytest.mark.parametrize("argv, expected", [
    (["--allocators", "qp,hqp"], ["qp", "hqp"]),
    (["--allocators", "qp", "hqp"], ["qp", "hqp"]),
    (["--allocators", "qp, hqp", "wls"], ["qp", "hqp", "wls"]),
])
def test_one_list_syntax_for_allocators_in_every_command(command, argv, expected):
    args = build_parser().parse_args(command + argv)
    assert list(args.allocators) == expected


@pytest.mark.parametrize("command", [["compare", "crab3-loss"], ["demo"], ["bench"]])
def test_misspelt_allocator_gets_a_suggestion(command, capsys):
    status, err = _exit(command + ["--allocators", "qp,hqpp"], capsys)
    assert status == 2
    assert "'hqpp'" in err and "Did you mean 'hqp'" in err


def test_misspelt_single_allocator_gets_a_suggestion(capsys):
    status, err = _exit(["run", "crab3-loss", "--allocator", "pinv-zata"], capsys)
    assert status == 2
    assert "--allocator" in err and "Did you mean 'pinv-zeta'" in err


def test_misspelt_scenario_gets_a_suggestion(capsys):
    status, err = _exit(["run", "crab3-los"], capsys)
    assert status == 2
    assert "Did you mean 'crab3-loss'" in err


def test_list_shows_the_library_and_not_the_schema(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    listed = {line.split()[0] for line in out.splitlines() if line.startswith("  ")}
    assert set(LIBRARY) <= listed
    assert {"crab3-loss", "crab3-nominal", "auv"} <= listed
    assert "schema" not in listed


@pytest.mark.parametrize("name", LIBRARY)
def test_every_library_scenario_resolves_by_name(name):
    from varact.commands._common import resolve_scenario

    assert resolve_scenario(name).name == name


def test_schema_is_not_a_scenario_name(capsys):
    status, err = _exit(["run", "schema"], capsys)
    assert status == 2


def test_a_library_scenario_runs_by_name(capsys, tmp_path):
    status = main(["run", "crab3-face-point", "--duration", "0.5", "--no-figures",
                   "--out", str(tmp_path / "run")])
    assert status == 0
    assert (tmp_path / "run" / "metrics.json").exists()


def _scenario_with(tmp_path, old, new):
    from varact.commands._common import bundled_scenarios

    text = bundled_scenarios()["crab3-loss"].read_text()
    assert old in text
    path = tmp_path / "typo.toml"
    path.write_text(text.replace(old, new))
    return path


def test_misspelt_required_key_names_the_unknown_key(tmp_path, capsys):
    path = _scenario_with(tmp_path, "radius = 10.0", "raduis = 10.0")
    status, err = _exit(["run", str(path)], capsys)
    assert status == 2
    assert "'raduis'" in err and "radius" in err


def test_misspelt_optional_key_gets_a_suggestion(tmp_path, capsys):
    path = _scenario_with(tmp_path, "speed = 1.0", "sped = 1.0")
    status, err = _exit(["run", str(path)], capsys)
    assert status == 2
    assert "'sped'" in err and "Did you mean 'speed'" in err


def _subparsers(parser):
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action.choices


@pytest.mark.parametrize("name", ["run", "compare", "list", "demo"])
def test_help_texts_are_whole_sentences_without_markup(name):
    parser = _subparsers(build_parser())[name]
    description = parser.description or ""
    assert description.rstrip().endswith((".", ")", ".)")), description[-60:]
    assert "``" not in description and ":func:" not in description
    for action in parser._actions:
        if action.help and action.help is not argparse.SUPPRESS:
            assert "``" not in action.help


def test_demo_help_tells_the_whole_story(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    out = capsys.readouterr().out
    for words in ("T1", "pinv-zeta", "hqp", "comparison.png", "varact-demo"):
        assert words in out


def test_a_scenario_swallowed_by_the_allocator_list_is_explained(capsys):
    status, err = _exit(["compare", "--allocators", "qp", "hqp", "crab3-loss"], capsys)
    assert status == 2
    assert "'crab3-loss' is a scenario" in err
