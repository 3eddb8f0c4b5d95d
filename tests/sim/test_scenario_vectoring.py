"""A scenario file can force the vectoring law (``[guidance] law = "vectoring"``)."""

import numpy as np
import pytest

from varact.errors import ValidationError
from varact.sim.scenario import parse_scenario_text

SCENARIO = """
[scenario]
name = "rov-vectoring"
duration = 30.0
control_rate = 20.0

[vehicle]
preset = "vectored_rov"

[path]
type = "line"
start = [0.0, 0.0]
end = [200.0, 0.0]

[guidance]
law = "{law}"
speed = 0.5

[initial]
state = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]

[expect]
laws = ["{law}"]
"""


def test_forced_vectoring_law_runs_and_converges_to_the_line():
    scenario = parse_scenario_text(SCENARIO.format(law="vectoring"))
    result = scenario.run("hqp")
    laws = set(result.timeseries["law"])
    assert laws == {"vectoring"}, laws
    y1 = np.abs(result.timeseries["y1"].to_numpy())
    assert y1[0] > 0.5  # it starts 1 m off the line
    assert y1[-20:].max() < 1e-3  # and holds it, on the vectoring law alone


def test_unknown_law_names_the_key_and_the_choices():
    with pytest.raises(ValidationError, match="law") as error:
        parse_scenario_text(SCENARIO.format(law="vector"))
    assert "vectoring" in str(error.value)
