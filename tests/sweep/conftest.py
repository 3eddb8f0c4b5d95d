"""Small sweeps for the sweep tests: short runs of crab3 on a line (~0.05 s each)."""

from __future__ import annotations

from pathlib import Path

import pytest

from varact.sim.campaign import TIMING_METRICS

#: a complete scenario (4 s at 20 Hz: ~0.05 s per run) followed by a [sweep] table
SCENARIO = """
[scenario]
name = "tiny-line"
duration = 4.0
control_rate = 20.0

[vehicle]
preset = "crab3"

[[efficiency]]
thruster = 0
type = "step"
time = 2.0
value = 0.5

[path]
type = "line"
start = [0.0, 0.0]
end = [20.0, 0.0]

[guidance]
speed = 1.0

[allocation]
allocator = "qp"

[initial]
state = [0.0, -0.5, 0.0, 0.0, 0.0, 0.0]
"""

GRID = """
[sweep]
name = "tiny"
mode = "grid"
metrics = ["settled", "y1_max", "energy", "saturation_fraction", "stopped",
           "alloc_time_median_us"]

[[sweep.parameters]]
key = "initial.state[1]"
values = [-0.5, 0.8]

[[sweep.parameters]]
key = "efficiency[0].time"
low = 1.0
high = 3.0
num = 2

[[sweep.parameters]]
key = "allocation.allocator"
values = ["qp", "pinv-clip"]
"""


def _comparable(frame):
    drop = [c for c in ("wall_time", *TIMING_METRICS) if c in frame.columns]
    rows = frame.drop(columns=drop).sort_values("key").reset_index(drop=True)
    return rows.astype(object).where(rows.notna(), None).to_dict("records")


@pytest.fixture(scope="module")
def dask_client():
    """A client of a LocalCluster as ``--local-cluster 2`` starts it, shared by the tests of
    a module (it is slow to start, and its workers import varact on their first run; closed
    with the module, so that its worker processes are gone before other tests look for
    their own child processes). The
    scheduler gives up on a task after 2 dead workers (``allowed-failures = 1``, default 3)
    so that a run that kills every worker is given up quickly."""
    dask = pytest.importorskip("dask")
    pytest.importorskip("dask.distributed")
    from varact.sim.executors import dask_client as start

    with dask.config.set({"distributed.scheduler.allowed-failures": 1}), \
            start(local_cluster=2) as client:
        client.wait_for_workers(2)
        yield client


@pytest.fixture
def write_sweep(tmp_path):
    """``write_sweep(sweep=GRID, scenario=SCENARIO, name=...)``: a sweep file in tmp_path."""
    def write(sweep: str = GRID, scenario: str = SCENARIO, name: str = "tiny.toml") -> Path:
        path = tmp_path / name
        path.write_text(sweep + scenario, encoding="utf-8")
        return path
    return write


@pytest.fixture
def comparable():
    """``comparable(frame)``: rows sorted by key, without wall times and timing metrics."""
    return _comparable


@pytest.fixture
def texts():
    """The sweep and scenario texts of the small sweep."""
    return {"grid": GRID, "scenario": SCENARIO}
