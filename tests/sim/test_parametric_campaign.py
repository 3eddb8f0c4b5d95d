"""A scenario on a parametric path (expressions of t) travels between processes.

Campaign workers send their results back by pickling, and a result holds its path; the
compiled expressions used to be local functions, which do not pickle, so a parallel campaign
with such a scenario crashed instead of returning its runs.
"""

from __future__ import annotations

import pickle

import numpy as np

from varact.guidance.paths._expression import compile_expression
from varact.sim.campaign import run_library

SCENARIO = """
[scenario]
name = "figure-eight"
duration = 4.0
control_rate = 20.0
[vehicle]
preset = "crab3"
[path]
type = "parametric"
x = "10 * sin(t)"
y = "5 * sin(2 * t)"
t_range = [0.0, 6.283185307179586]
closed = true
[allocation]
allocator = "qp"
[initial]
state = [0.0, 0.5, 0.0, 0.0, 0.0, 0.0]
"""


def test_a_compiled_expression_pickles_as_its_text_and_evaluates_alike():
    t = np.linspace(-3.0, 3.0, 11)
    cases = (("5 + 14*cos(t)", 5 + 14 * np.cos(t)),
             ("t**2 - sqrt(abs(t))", t**2 - np.sqrt(np.abs(t))),
             ("2", np.full_like(t, 2.0)))
    for text, expected in cases:
        function = compile_expression("x", text)
        copy = pickle.loads(pickle.dumps(function))
        np.testing.assert_array_equal(function(t), expected)
        np.testing.assert_array_equal(copy(t), expected)
    several = compile_expression("vx", "0.1 * x + t * y", ("t", "x", "y"))
    copy = pickle.loads(pickle.dumps(several))
    assert float(copy(2.0, 3.0, 4.0)) == 0.1 * 3.0 + 2.0 * 4.0


def test_a_parametric_scenario_runs_in_a_two_process_campaign(tmp_path):
    path = tmp_path / "figure-eight.toml"
    path.write_text(SCENARIO)
    serial = run_library([path], ["qp", "hqp"], workers=1)
    parallel = run_library([path], ["qp", "hqp"], workers=2)  # two runs, two processes
    assert len(serial.runs) == len(parallel.runs) == 2
    for a, b in zip(serial.runs, parallel.runs, strict=True):
        assert a.error is None and b.error is None, (a.error, b.error)
        np.testing.assert_array_equal(a.result.timeseries[["x", "y", "theta_m"]].to_numpy(),
                                      b.result.timeseries[["x", "y", "theta_m"]].to_numpy())
