"""``varact sweep``: the store, the figures, resuming and early errors from the command line."""

from __future__ import annotations

from varact.cli import main
from varact.sim.store import load_store


def test_the_command_writes_the_store_and_figures_and_resumes(write_sweep, texts, tmp_path,
                                                             capsys):
    grid = texts["grid"]
    metrics = grid[grid.index("metrics"):grid.index("]", grid.index("metrics")) + 1]
    path = write_sweep(grid.replace(metrics, 'metrics = ["energy", "stopped"]'))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "2"]) == 0
    first = capsys.readouterr()
    assert "8 runs: 0 already stored, 8 run now (0 failed)" in first.out
    assert "8/8" in first.err  # the progress bar
    frame = load_store(out)
    assert len(frame) == 8 and set(frame["status"]) == {"ok"}
    assert sorted(p.name for p in out.iterdir()) == ["runs.parquet", "sweep-energy-map.png",
                                                     "sweep-energy.png"]
    assert main(["sweep", str(path), "--out", str(out), "--no-figures"]) == 0
    assert "8 already stored, 0 run now" in capsys.readouterr().out
    assert main(["sweep", str(path), "--out", str(out), "--force", "--no-figures",
                 "--no-progress"]) == 0
    again = capsys.readouterr()
    assert "0 already stored, 8 run now" in again.out and again.err == ""


def test_dry_run_lists_checked_runs_and_a_bad_key_exits_2(write_sweep, texts, tmp_path,
                                                           capsys):
    assert main(["sweep", str(write_sweep()), "--dry-run"]) == 0
    assert "8 runs, all valid" in capsys.readouterr().out
    bad = write_sweep(texts["grid"].replace('"initial.state[1]"', '"initial.stat[1]"'),
                      name="bad.toml")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "bad")]) == 2
    assert "initial.stat" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
    assert main(["sweep", "no-such-sweep"]) == 2
    assert "crab3-fault-time" in capsys.readouterr().err
    assert main(["sweep", str(write_sweep()), "--workers", "2", "--local-cluster", "2"]) == 2
    assert "workers" in capsys.readouterr().err


def test_a_terminated_campaign_keeps_its_finished_runs_and_finishes_on_the_next_call(
        write_sweep, texts, tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    import pyarrow.parquet as pq

    # 8 runs of 12 s at 20 Hz (~0.2 s each): SIGTERM (a batch system's pre-emption) after two
    path = write_sweep(texts["grid"], texts["scenario"].replace("duration = 4.0",
                                                                "duration = 12.0"))
    out = tmp_path / "out"
    store = out / "runs.parquet"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    process = subprocess.Popen([sys.executable, "-m", "varact.cli", "sweep", str(path), "--out",
                                str(out), "--no-figures", "--no-progress"], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if store.exists() and pq.read_metadata(store).num_rows >= 2:
            break
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    stdout, _ = process.communicate(timeout=120)
    kept = load_store(store)
    assert process.returncode == 130, stdout
    assert "interrupted" in stdout
    assert 2 <= len(kept) < 8 and set(kept["status"]) == {"ok"}
    assert main(["sweep", str(path), "--out", str(out), "--no-figures", "--no-progress"]) == 0
    assert sorted(load_store(store)["run"]) == list(range(8))


def test_the_same_command_on_a_running_cluster_stores_the_serial_rows(
        write_sweep, tmp_path, comparable, dask_client, capsys):
    path = write_sweep()
    address = dask_client.scheduler.address  # as printed by a jobqueue or dask ssh cluster
    assert main(["sweep", str(path), "--out", str(tmp_path / "dask"), "--scheduler", address,
                 "--no-figures"]) == 0
    assert "8/8" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(tmp_path / "serial"), "--no-figures",
                 "--no-progress"]) == 0
    assert comparable(load_store(tmp_path / "dask")) == comparable(load_store(tmp_path / "serial"))
