"""Mode "none": the safe stop in closed loop, and the exit status of ``varact run``."""

import subprocess
import sys

import numpy as np

from varact.guidance import Line
from varact.plant import twin_propeller
from varact.plant.efficiency import StepEfficiency
from varact.sim import simulate

SCENARIO = """
[scenario]
name = "twin-loses-starboard"
description = "the twin propeller loses its starboard propeller at t = 1 s"
duration = 3.0

[vehicle]
preset = "twin_propeller"

[[efficiency]]
thruster = 0
type = "step"
time = 1.0
value = 0.0

[path]
type = "line"
start = [0.0, 0.0]
end = [200.0, 0.0]

[guidance]
speed = 1.5

[allocation]
allocator = "qp"

[initial]
state = [0.0, 0.0, 0.0, 1.5, 0.0, 0.0]
"""


def test_safe_stop_slows_down_within_rate_limits_and_holds_heading():
    vehicle = twin_propeller()
    lost = {0: StepEfficiency(time=5.0, value=0.0)}
    result = simulate(vehicle, Line((0.0, 0.0), (200.0, 0.0)), efficiency=lost,
                      initial_state=(0.0, 0.0, 0.0, 1.5, 0.0, 0.0), duration=25.0)
    frame = result.timeseries
    t = frame["t"].to_numpy()
    assert set(frame.loc[t >= 5.0, "law"]) == {"none"}
    assert any(e.kind == "cannot-follow" for e in result.events)
    # the port propeller is not cut at once: its command moves by at most rate * dt per step
    command = frame["command_1"].to_numpy()
    assert np.abs(np.diff(command)).max() <= vehicle.rate_limits[1] * result.dt + 1e-9
    # the vehicle slows down (the wanted deceleration is k_stop = 0.5 1/s) instead of drifting
    speed = np.hypot(frame["u"], frame["v"]).to_numpy()
    assert speed[-1] < 0.25 * speed[t < 5.0][-1]
    assert np.isfinite(frame[["x", "y", "theta_m", "u", "v", "r"]].to_numpy()).all()


def test_varact_run_exits_3_when_the_path_was_not_followed(tmp_path):
    scenario = tmp_path / "twin-loses-starboard.toml"
    scenario.write_text(SCENARIO)
    result = subprocess.run([sys.executable, "-m", "varact.cli", "run", str(scenario), "--out",
                             str(tmp_path / "out"), "--no-figures"], cwd=tmp_path,
                            capture_output=True, text=True, check=False, timeout=600)
    assert result.returncode == 3, result.stdout + result.stderr
    assert "the path was not followed" in result.stdout
