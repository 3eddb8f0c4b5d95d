"""examples/own_loop.py: the controller in a user's real-time loop against its own plant."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

EXAMPLE = pathlib.Path(__file__).resolve().parents[2] / "examples" / "own_loop.py"


def test_own_loop_short_run_follows_the_path_and_reports_timings():
    done = subprocess.run([sys.executable, str(EXAMPLE), "--quick", "--json"],
                          capture_output=True, text=True, check=True, timeout=120)
    report = json.loads(done.stdout)
    assert report["steps"] == 150 and report["rate_hz"] == 50.0
    # the controller's model is 10 % light and ignores drag; it still closes in on the path
    assert report["abs_y1_start_m"] == 1.0
    assert report["abs_y1_end_m"] < 0.5 * report["abs_y1_start_m"]
    assert report["laws"] == ["C+orientation"]
    steps = report["step_us"]
    assert 0 < steps["p50"] <= steps["p90"] <= steps["p99"] <= steps["max"]
    assert 0 <= report["deadline_misses"] <= report["steps"]
    assert report["wall_s"] >= 3.0  # paced at the wall-clock rate (3 s of control)
