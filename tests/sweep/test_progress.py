"""Progress on the terminal: runs done, failed, rate and time left, for sweeps and campaigns."""

from __future__ import annotations

import io
import re

from varact.cli import main
from varact.sim.campaign import make_specs, run_library
from varact.sim.progress import RunProgress


def test_the_bar_counts_runs_and_failures_and_shows_rate_and_time_left():
    stream = io.StringIO()
    with RunProgress(4, "sweep", stream=stream) as bar:
        for ok in (True, False, True):
            bar(ok)
        assert (bar.done, bar.failed) == (3, 1)
    text = stream.getvalue().split("\r")[-1]
    assert "3/4" in text and "failed=1" in text
    assert re.search(r"run/s|s/run", text) and re.search(r"<\d\d:\d\d", text)  # rate, left
    silent = io.StringIO()
    RunProgress(4, stream=silent, enabled=False)(True)
    assert silent.getvalue() == ""


def test_a_library_campaign_reports_each_run_as_it_finishes():
    scenarios, allocators = ["crab3-face-point", "crab3-step-loss"], ["qp", "pinv-clip"]
    seen: list[object] = []
    totals: list[int] = []

    def progress(total):
        totals.append(total)
        return seen.append

    campaign = run_library(scenarios, allocators, duration=0.2, workers=2, progress=progress)
    assert totals == [len(make_specs(scenarios, allocators))] == [4]
    assert sorted((run.scenario, run.allocator) for run in seen) == \
        sorted((run.scenario, run.allocator) for run in campaign.runs)


def test_compare_all_shows_progress(tmp_path, capsys):
    status = main(["compare", "--all", "--allocators", "qp", "--duration", "0.1",
                   "--no-figures", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert status == 0
    runs = len(make_specs(None, ["qp"]))
    assert f"{runs}/{runs}" in err and "compare --all" in err


def test_compare_all_on_a_dask_cluster_counts_every_run(tmp_path, capsys, dask_client):
    status = main(["compare", "--all", "--allocators", "qp", "--duration", "0.1",
                   "--no-figures", "--out", str(tmp_path), "--scheduler",
                   dask_client.scheduler.address])
    err = capsys.readouterr().err
    assert status == 0
    runs = len(make_specs(None, ["qp"]))
    assert f"{runs}/{runs}" in err and "compare --all" in err
