"""Campaigns in local processes survive a dead worker: finished results are kept, the lost
runs run again once, and what could not be finished is reported, never a traceback."""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import time

import pytest

from varact.sim.campaign import TIMING_METRICS, parallel_map, run_library
from varact.sim.library import library_scenarios

SPECS = (["crab3-step-loss", "twin-propeller-cprime", "crab3-face-point", "crab3-ramp-loss"],
         ["qp", "pinv-zeta"])


def _double_or_die(item):
    if item == "die":
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.2)
    return 2 * item


def test_an_item_that_kills_its_worker_is_reported_and_the_others_kept():
    items = [1, 2, "die", 3, 4, 5]
    results = parallel_map(_double_or_die, items, workers=2,
                           on_lost=lambda item, lost: ("lost", item, lost.attempts))
    assert results == [2, 4, ("lost", "die", 2), 6, 8, 10]


def _dying_once(marker, scenario: str, allocator: str):
    """``campaign.execute`` whose first attempt at one run kills its worker process at once.

    The worker dies when it starts that run, never while it sends a result back: a worker
    killed half-way through writing its result to the pool's pipe leaves the reading thread
    of :class:`concurrent.futures.ProcessPoolExecutor` waiting for the rest of the message
    for ever (a killer that picks a worker from outside cannot avoid that moment). The
    retried run finds the marker and runs normally. The pool's workers are forked, so they
    run this replacement; pickled by reference, it travels as ``campaign.execute``.
    """
    from varact.sim import campaign

    original = campaign.execute

    def execute(spec):
        if (spec.scenario, spec.allocator) == (scenario, allocator) and not marker.exists():
            marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return original(spec)

    execute.__module__, execute.__qualname__ = campaign.__name__, "execute"
    return execute


def _numbers(campaign):
    return {(run.scenario, run.allocator): {k: v for k, v in run.result.metrics.items()
                                            if k not in TIMING_METRICS}
            for run in campaign.runs}


@pytest.mark.slow
def test_killing_a_worker_keeps_finished_runs_and_retries_the_lost_ones(tmp_path, monkeypatch):
    if multiprocessing.get_start_method() != "fork":
        pytest.skip("the replacement of campaign.execute reaches forked workers only")
    from varact.sim import campaign

    serial = run_library(*SPECS, duration=6.0)
    marker = tmp_path / "killed"
    # the last run of the list: by the time it starts, earlier runs are finished
    monkeypatch.setattr(campaign, "execute", _dying_once(marker, SPECS[0][-1], SPECS[1][-1]))
    parallel = run_library(*SPECS, duration=6.0, workers=2)
    assert marker.exists(), "the worker that was to die never started its run"
    assert int(marker.read_text()) != os.getpid()  # it died in a worker, not here
    assert not parallel.failures
    # the lost runs were run again, the finished ones kept
    assert 1 <= len(parallel.retried) < len(parallel.runs)
    assert all(run.attempts == 2 for run in parallel.retried)
    assert (SPECS[0][-1], SPECS[1][-1]) in {(run.scenario, run.allocator)
                                            for run in parallel.retried}
    # and every number is the serial one (a rerun reproduces the run exactly)
    assert _numbers(parallel) == _numbers(serial)


@pytest.mark.slow
def test_compare_all_with_a_killed_worker_reports_instead_of_a_traceback(tmp_path):
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "library"
    command = [sys.executable, "-m", "varact.cli", "compare", "--all", "--workers", "2",
               "--allocators", "qp", "--duration", "20", "--no-figures", "--out", str(out)]
    process = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    parent = psutil.Process(process.pid)
    deadline = time.monotonic() + 120.0
    killed = None
    while killed is None and time.monotonic() < deadline and process.poll() is None:
        workers = []
        for child in parent.children():
            try:
                if "varact.cli" in " ".join(child.cmdline()):  # forked pool workers
                    workers.append(child)
            except psutil.Error:  # a short-lived helper process that already ended
                pass
        if len(workers) >= 2:  # the pool is up: kill one of its workers at once
            for worker in workers:
                try:
                    worker.send_signal(signal.SIGKILL)
                except psutil.NoSuchProcess:
                    continue
                killed = worker.pid
                break
        if killed is None:
            time.sleep(0.02)
    assert killed is not None, "no running worker process of the campaign was found to kill"
    stdout, stderr = process.communicate(timeout=600)
    assert "Traceback" not in stderr, stderr[-3000:]
    assert process.returncode in (0, 1), stderr[-3000:]
    assert "was started 2 times" in stdout
    summary = (out / "summary.csv").read_text().splitlines()
    assert len(summary) == 1 + len(library_scenarios())  # header + one row per scenario
