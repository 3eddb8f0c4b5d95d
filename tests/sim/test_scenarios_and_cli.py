import json
import subprocess
import sys
from pathlib import Path

import pytest

from varact.commands._common import bundled_scenarios
from varact.errors import ScenarioError
from varact.sim import METRIC_NAMES, load_scenario, parse_scenario

EXAMPLES = sorted(bundled_scenarios())
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def varact(*args, cwd):
    return subprocess.run([sys.executable, "-m", "varact.cli", *args], cwd=cwd,
                          capture_output=True, text=True, check=False, timeout=600)


def test_examples_folder_holds_the_bundled_scenarios():
    examples = Path(__file__).parents[2] / "examples"
    assert len(list(examples.glob("*.toml"))) >= 7
    # the documented template of every key ships beside the examples but is not a scenario
    assert {p.stem for p in examples.glob("*.toml")} == set(EXAMPLES) | {"schema"}


@pytest.mark.parametrize("name", EXAMPLES)
def test_every_example_loads(name):
    scenario = load_scenario(bundled_scenarios()[name])
    assert scenario.name and scenario.duration > 0
    assert scenario.vehicle.n_thrusters >= 2


@pytest.mark.parametrize("name", EXAMPLES)
def test_run_command_end_to_end(name, tmp_path):
    out = tmp_path / "out"
    result = varact("run", name, "--out", str(out), "--duration", "3", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "settling time" in result.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(METRIC_NAMES) <= set(metrics["metrics"])
    assert (out / "timeseries.csv").stat().st_size > 1000
    pngs = list(out.glob("*.png"))
    assert {"trajectory", "tracking", "allocation_times"} <= {p.stem for p in pngs}
    for png in pngs:
        data = png.read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 5000
    assert not list(out.glob(".*"))  # no temporary files left


def test_compare_command_side_by_side(tmp_path):
    out = tmp_path / "cmp"
    result = varact("compare", "crab3-loss", "--allocators", "pinv-zeta,qp", "--out", str(out),
                    "--duration", "22", "--no-figures", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    header = next(line for line in result.stdout.splitlines() if line.startswith("metric"))
    assert "pinv-zeta" in header and "qp" in header
    data = json.loads((out / "metrics.json").read_text())
    assert set(data["runs"]) == {"pinv-zeta", "qp"}
    markdown = (out / "metrics.md").read_text()
    assert "| metric | unit | pinv-zeta | qp |" in markdown
    # the markdown table carries the same numbers as the JSON
    row = next(line for line in markdown.splitlines() if line.startswith("| limit violations"))
    assert row.split("|")[3].strip() == str(data["runs"]["pinv-zeta"]["limit_violations"])
    assert (out / "timeseries-qp.csv").exists()


def test_list_and_unknown_allocator(tmp_path):
    listing = varact("list", cwd=tmp_path)
    assert listing.returncode == 0
    assert "daqp" in listing.stdout and "crab3-loss" in listing.stdout
    bad = varact("run", "crab3-loss", "--allocator", "nope", "--out", str(tmp_path / "x"),
                 cwd=tmp_path)
    assert bad.returncode == 2 and "known allocators" in bad.stderr
    assert not (tmp_path / "x").exists()


GOOD = """
[scenario]
name = "t"
duration = 1.0
[vehicle]
preset = "crab3"
[path]
type = "circle"
center = [0.0, 0.0]
radius = 10.0
"""

BAD_CASES = [
    ("unknown-key", GOOD.replace("duration = 1.0", "duration = 1.0\nspeed = 2"),
     "scenario.speed"),
    ("wrong-type", GOOD.replace("duration = 1.0", 'duration = "long"'), "scenario.duration"),
    ("out-of-range", GOOD.replace("duration = 1.0", "duration = -3.0"), "scenario.duration"),
    ("missing-section", GOOD.replace('[vehicle]\npreset = "crab3"\n', ""), "vehicle"),
    ("unknown-preset", GOOD.replace('"crab3"', '"submarine"'), "vehicle.preset"),
    ("bad-path-type", GOOD.replace('"circle"', '"ellipse"'), "path.type"),
    ("bad-radius", GOOD.replace("radius = 10.0", "radius = 0.0"), "path.radius"),
    ("bad-allocator", GOOD + '[allocation]\nallocator = "magic"\n', "allocation.allocator"),
    ("bad-option", GOOD + '[allocation]\nallocator = "qp"\n[allocation.options]\nwarp = 9\n',
     "allocation.options"),
    ("bad-efficiency", GOOD + "[[efficiency]]\nthruster = 7\ntype = \"step\"\ntime = 1.0\n"
     "value = 0.0\n", "efficiency[0].thruster"),
    ("efficiency-value", GOOD + "[[efficiency]]\nthruster = 0\ntype = \"step\"\ntime = 1.0\n"
     "value = 1.5\n", "efficiency[0].value"),
    ("bad-thruster", GOOD.replace('preset = "crab3"', 'name = "x"\n[[vehicle.thrusters]]\n'
     "x = 0.0\ny = 0.0\nangle = 0.0\nf_min = 1.0\nf_max = 2.0\n[vehicle.dynamics]\n"
     'model = "rigid_body"\nmass = 1.0\ninertia = 1.0'), "vehicle.thrusters[0].f_min"),
    ("theta-a", GOOD + "[guidance]\ntheta_a = 2.0\n", "guidance.theta_a"),
    ("initial-state", GOOD + "[initial]\nstate = [0.0, 1.0]\n", "initial.state"),
    ("not-toml", "[scenario\nname=", "<syntax>"),
]


@pytest.mark.parametrize(("case", "text", "key"), BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_scenario_files_exit_2_name_the_key_and_write_nothing(case, text, key, tmp_path):
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    out = tmp_path / "out"
    result = varact("run", str(path), "--out", str(out), cwd=tmp_path)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert str(path) in result.stderr and key in result.stderr
    assert "expected" in result.stderr
    assert not out.exists()


def test_good_scenario_parses_with_defaults():
    import tomllib

    scenario = parse_scenario(tomllib.loads(GOOD))
    assert scenario.allocator == "qp" and scenario.control_rate == 100.0
    assert scenario.guidance_options["theta_a"] == pytest.approx(1.5707963267948966)


def test_scenario_error_is_a_value_error_with_the_file():
    with pytest.raises(ValueError) as info:
        parse_scenario({"scenario": {"name": "x"}}, "f.toml")
    assert isinstance(info.value, ScenarioError) and info.value.key == "scenario.duration"
