"""`varact bench` runs and reports (timings themselves are not tested)."""

from __future__ import annotations

import argparse

from varact import bench


def test_bench_table_has_every_row(tmp_path):
    selected = [c for c in bench.cases(((3, 3),), lost=False, dead_zone_n=(), n_targets=4)]
    rows = bench.benchmark(
        [("qp", {}), ("pinv-zeta", {})], solvers=["daqp"], repeat=3, selected=selected
    )
    labels = {(r["allocator"], r["mode"]) for r in rows}
    assert ("qp", "built") in labels and ("qp", "with build") in labels
    assert any(r["allocator"].startswith("baseline lsq_linear") for r in rows)
    assert any("osqp" in r["allocator"] for r in rows)
    assert all(r["median_us"] > 0 and r["p99_us"] >= r["median_us"] for r in rows)
    assert "optimal" in rows[0]["status"]
    table = bench.format_table(rows)
    assert table.count("\n") == len(rows) + 1


def test_bench_command_parser():
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    bench.add_parser(sub)
    args = parser.parse_args(["bench", "--quick", "--repeat", "5"])
    assert args.quick and args.repeat == 5 and callable(bench.run)
