"""A run's output folder: complete or absent, never mixed with an earlier run, checked first.

- ``varact run`` killed with SIGKILL while it writes leaves nothing under the ``--out`` name;
  the next run removes the dead run's temporary folder and writes a complete set.
- A non-empty ``--out`` is refused unless ``--force`` (which replaces it); a file, an invalid
  or an unwritable ``--out`` is refused before anything is simulated.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from varact.errors import ValidationError


def _command(*args):
    return [sys.executable, "-m", "varact.cli", *args]


def _varact(*args, cwd):
    return subprocess.run(_command(*args), cwd=cwd, capture_output=True, text=True,
                          check=False, timeout=600)


def _in_process(*args, cwd, capsys, monkeypatch):
    from varact.cli import main

    monkeypatch.chdir(cwd)
    code = main(list(args))
    captured = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, captured.out, captured.err)


def _wait_for(predicate, timeout=300.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return False


@pytest.mark.slow
def test_sigkill_while_writing_leaves_no_partial_output_and_the_next_run_cleans_up(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    out = runs / "out"
    arguments = ("run", "crab3-loss", "--out", str(out), "--duration", "5")
    process = subprocess.Popen(_command(*arguments), cwd=tmp_path, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE)
    try:
        # the first file of the run is written: the rest (time series, figures) is not yet
        assert _wait_for(lambda: any(runs.rglob("metrics.json")) or process.poll() is not None)
        process.send_signal(signal.SIGKILL)
    finally:
        process.wait(timeout=60)
    assert process.returncode == -signal.SIGKILL, "the run ended before it could be killed"
    # nothing incomplete under the target's name
    assert not out.exists(), sorted(p.name for p in out.iterdir())
    leftovers = [p.name for p in runs.iterdir()]
    assert leftovers and all(name.startswith(".out.partial-") for name in leftovers)
    # the next run removes the dead run's temporary folder and writes a complete set
    again = _varact(*arguments, cwd=tmp_path)
    assert again.returncode == 0, again.stderr[-2000:]
    assert [p.name for p in runs.iterdir()] == ["out"]
    names = {p.name for p in out.iterdir()}
    assert {"metrics.json", "events.json", "timeseries.csv", "trajectory.png"} <= names
    assert not [name for name in names if name.startswith(".")]


def test_non_empty_out_is_refused_before_running_and_force_replaces_it(tmp_path, capsys,
                                                                       monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "stale.csv").write_text("from an earlier run\n")
    refused = _in_process("run", "crab3-loss", "--out", str(out), "--duration", "2",
                          "--no-figures", cwd=tmp_path, capsys=capsys, monkeypatch=monkeypatch)
    assert refused.returncode == 2
    assert "--out" in refused.stderr and "--force" in refused.stderr
    assert "settling time" not in refused.stdout  # nothing was simulated
    assert [p.name for p in out.iterdir()] == ["stale.csv"]
    forced = _in_process("run", "crab3-loss", "--out", str(out), "--duration", "2",
                         "--no-figures", "--force", cwd=tmp_path, capsys=capsys,
                         monkeypatch=monkeypatch)
    assert forced.returncode == 0, forced.stderr[-2000:]
    assert sorted(p.name for p in out.iterdir()) == ["events.json", "metrics.json",
                                                      "timeseries.csv"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


@pytest.mark.parametrize("case", ["a-file", "under-a-file", "unwritable"])
def test_invalid_or_unwritable_out_is_refused_before_simulating(case, tmp_path, capsys,
                                                                monkeypatch):
    (tmp_path / "plain").write_text("x")
    out = {"a-file": tmp_path / "plain", "under-a-file": tmp_path / "plain" / "sub",
           "unwritable": Path("/proc/varact-cannot-write-here")}[case]
    for command in (("run", "crab3-loss"), ("compare", "crab3-loss", "--allocators", "qp")):
        result = _in_process(*command, "--out", str(out), "--duration", "30", "--no-figures",
                             cwd=tmp_path, capsys=capsys, monkeypatch=monkeypatch)
        assert result.returncode == 2, (command, result.stderr[-2000:])
        assert "Traceback" not in result.stderr and "--out" in result.stderr
        assert "settling time" not in result.stdout  # refused before the simulation
    assert (tmp_path / "plain").read_text() == "x"


def test_run_folder_discards_on_error_and_cleans_only_dead_temporaries(tmp_path):
    from varact.sim.output import RunFolder, clean_stale_temporaries

    target = tmp_path / "out"
    with pytest.raises(RuntimeError), RunFolder(target) as staging:
        (staging / "half.csv").write_text("1")
        raise RuntimeError("the run failed")
    assert list(tmp_path.iterdir()) == []
    # a temporary folder of a process that is gone, and one of a live process (this one)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    stale = tmp_path / f".out.partial-{dead}-abc"
    live = tmp_path / f".out.partial-{os.getpid()}-xyz"
    stale.mkdir()
    live.mkdir()
    removed = clean_stale_temporaries(tmp_path)
    assert removed == [stale] and live.exists() and not stale.exists()
    with pytest.raises(ValidationError, match="--force"):
        target.mkdir()
        (target / "x").write_text("1")
        RunFolder(target)
