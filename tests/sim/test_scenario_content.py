"""Scenario content the loader must refuse: an empty compare list, a malformed ``[expect]``."""

from __future__ import annotations

import subprocess
import sys

import pytest

from varact.errors import ScenarioError
from varact.sim import parse_scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

BASE = """
[scenario]
name = "content"
duration = 2.0
[vehicle]
preset = "crab3"
[path]
type = "circle"
center = [0.0, 0.0]
radius = 10.0
"""


def _parse(extra: str):
    return parse_scenario(tomllib.loads(BASE + extra), "content.toml")


def test_empty_compare_list_is_refused_by_the_command(tmp_path):
    path = tmp_path / "empty-compare.toml"
    path.write_text(BASE + "[allocation]\ncompare = []\n")
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "varact.cli", "compare", str(path), "--out",
                             str(out), "--no-figures"], cwd=tmp_path, capture_output=True,
                            text=True, check=False, timeout=300)
    assert result.returncode == 2, result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    assert str(path) in result.stderr and "allocation.compare" in result.stderr
    assert not out.exists()


BAD_EXPECT = [
    ("wrong-type-flag", 'converges = "yes"\nthreshold = 0.1', "expect.converges"),
    ("wrong-type-number", 'converges = true\nthreshold = "0.1"', "expect.threshold"),
    ("nan-threshold", "converges = true\nthreshold = nan", "expect.threshold"),
    ("inf-tail", "tail = inf", "expect.tail"),
    ("negative-threshold", "converges = true\nthreshold = -0.1", "expect.threshold"),
    ("time-after-the-end", "event_at = 5.0", "expect.event_at"),
    ("unknown-key", "convergs = true", "expect.convergs"),
    ("laws-not-an-array", 'laws = "C"', "expect.laws"),
    ("unknown-law", 'laws = ["C", "D"]', "expect.laws"),
    ("unknown-allocator", 'hold_limits = ["qp", "magic"]', "expect.hold_limits"),
    ("unknown-event", 'expect_event = "explosion"', "expect.expect_event"),
    ("nested-table", "[expect.more]\nx = 1", "expect.more"),
]


@pytest.mark.parametrize(("case", "text", "key"), BAD_EXPECT, ids=[c[0] for c in BAD_EXPECT])
def test_malformed_expect_is_refused_with_the_key_path(case, text, key):
    with pytest.raises(ScenarioError) as info:
        _parse("[expect]\n" + text + "\n")
    assert info.value.key == key and info.value.path == "content.toml"


def test_valid_expect_keeps_its_values():
    scenario = _parse('[expect]\nconverges = true\nthreshold = 0.05\ntail = 1\n'
                      'laws = ["C+orientation", "C"]\nhold_limits = ["qp"]\n'
                      'expect_event = "fault"\nevent_at = 2.0\nmay_diverge = false\n')
    assert scenario.expect == {"converges": True, "may_diverge": False, "threshold": 0.05,
                               "tail": 1.0, "event_at": 2.0, "laws": ["C+orientation", "C"],
                               "hold_limits": ["qp"], "expect_event": "fault"}
