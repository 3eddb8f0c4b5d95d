"""The comparison suite's shared runs: every library scenario with every allocator, once.

The campaign runs in two local processes (``varact.sim.campaign``) the first time a test asks
for it; every test of the session then reads the same results.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402

from varact.sim.campaign import Campaign, run_library  # noqa: E402


@pytest.fixture(scope="session")
def library_campaign() -> Campaign:
    """Every (scenario, allocator) run of the library, computed once per session."""
    return run_library(workers=2)


@pytest.fixture(scope="session")
def library_run(library_campaign):
    """``library_run(scenario, allocator)``: the completed result (the test fails if it raised)."""
    def get(scenario: str, allocator: str):
        run = library_campaign.get(scenario, allocator)
        assert run.ok, f"{scenario} / {allocator} raised: {run.error}"
        return run.result
    return get


@pytest.fixture(scope="session")
def figure6_runs():
    """Every Figure 6 case of the report (3 thruster arrangements x 10 paths), run once.

    The properties checked on them (convergence, r settling on lines, the pendulum on circles)
    do not depend on the control rate, so they run at 200 Hz, a fifth of the cost of the
    reproduction's converged 1 kHz; the convergence of the quoted numbers at 1 kHz is checked
    on the hardest case itself (test_figure6_default_rate_has_converged).
    """
    from varact.sim.reproduction import figure6_cases, run_cases

    cases = figure6_cases(control_rate=200.0)
    return cases, run_cases(cases, workers=2)
