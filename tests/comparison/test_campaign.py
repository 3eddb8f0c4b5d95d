"""Campaigns: local processes give the serial numbers; bad input is a clear error."""

from __future__ import annotations

import sys

import pytest

from varact.sim.campaign import (
    TIMING_METRICS,
    RunSpec,
    execute,
    make_specs,
    parallel_map,
    run_library,
)

SMALL = (["crab3-step-loss", "twin-propeller-cprime"], ["qp", "pinv-zeta"])


def _numbers(campaign):
    return {(run.scenario, run.allocator): {key: value for key, value in run.result.metrics.items()
                                            if key not in TIMING_METRICS}
            for run in campaign.runs}


def test_two_local_processes_give_the_serial_metrics():
    serial = run_library(*SMALL, duration=21.0)
    parallel = run_library(*SMALL, duration=21.0, workers=2)
    assert [(r.scenario, r.allocator) for r in parallel.runs] == \
        [(r.scenario, r.allocator) for r in serial.runs]
    assert not serial.failures and not parallel.failures
    assert _numbers(parallel) == _numbers(serial)
    # the runs are not trivial: the fault at 20 s is inside them
    assert serial.get("crab3-step-loss", "qp").result.fault_times == [20.0]


def test_a_run_that_raises_is_recorded_not_fatal():
    run = execute(RunSpec("bad", "[scenario]\nname = 1\n", "inline.toml", "qp"))
    assert not run.ok and run.result is None
    assert "ScenarioError" in run.error and "inline.toml" in run.error


@pytest.mark.parametrize(("kwargs", "parameter"), [
    ({"workers": 0}, "workers"),
    ({"workers": 2.0}, "workers"),
    ({"workers": 2, "scheduler": "tcp://127.0.0.1:1"}, "workers"),
    ({"scheduler": 42}, "scheduler"),
    ({"duration": -1.0}, "duration"),
])
def test_bad_campaign_options_name_the_parameter(kwargs, parameter):
    with pytest.raises(ValueError, match=rf"^{parameter}"):
        run_library(["crab3-face-point"], ["qp"], **kwargs)


@pytest.mark.parametrize(("scenarios", "allocators", "parameter"), [
    (["no-such-scenario"], ["qp"], "scenarios"),
    ("crab3-face-point", ["qp"], "scenarios"),
    ([], ["qp"], "scenarios"),
    (["crab3-face-point"], ["no-such-allocator"], "allocators"),
    (["crab3-face-point"], "qp", "allocators"),
    (["crab3-face-point"], [], "allocators"),
])
def test_bad_scenarios_or_allocators_name_the_parameter(scenarios, allocators, parameter):
    with pytest.raises(ValueError, match=rf"^{parameter}"):
        make_specs(scenarios, allocators)


def test_unknown_run_lookup_names_the_parameter():
    campaign = run_library(["crab3-face-point"], ["qp"], duration=0.1)
    with pytest.raises(ValueError, match="^allocator"):
        campaign.get("crab3-face-point", "hqp")
    with pytest.raises(ValueError, match="^scenario"):
        campaign.get("nope", "qp")


def test_dask_missing_gives_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(ImportError, match=r"varact\[dask\]"):
        parallel_map(abs, [1, -2], scheduler="tcp://127.0.0.1:8786")


def _square(x: float) -> float:
    return x * x


def test_dask_cluster_runs_the_specs_in_order():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) \
            as cluster:
        assert parallel_map(_square, [3, 1, 2], scheduler=cluster.scheduler_address) \
            == [9, 1, 4]
        with distributed.Client(cluster) as client:
            campaign = run_library(["crab3-face-point"], ["qp"], duration=0.5,
                                   scheduler=client)
    serial = run_library(["crab3-face-point"], ["qp"], duration=0.5)
    assert _numbers(campaign) == _numbers(serial)
