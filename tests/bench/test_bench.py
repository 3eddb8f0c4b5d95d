"""`varact bench` runs and reports (timings themselves are not tested, only their shape)."""

from __future__ import annotations

from varact.bench import allocation as bench_allocation
from varact.bench.headline import format_headline, headline


def test_allocation_table_has_every_row():
    selected = list(bench_allocation.cases(((3, 3),), lost=False, dead_zone_n=(), n_targets=4))
    rows = bench_allocation.benchmark(
        [("qp", {}), ("pinv-zeta", {})], solvers=["daqp"], repeat=3, selected=selected
    )
    labels = {(r["allocator"], r["mode"]) for r in rows}
    assert ("qp", "built") in labels and ("qp", "with build") in labels
    assert any(r["allocator"].startswith("baseline lsq_linear") for r in rows)
    assert any(r["allocator"].startswith("baseline daqp") for r in rows)
    assert any("osqp" in r["allocator"] for r in rows)
    assert all(r["median_us"] > 0 and r["p99_us"] >= r["median_us"] for r in rows)
    assert "optimal" in rows[0]["status"]
    table = bench_allocation.format_table(rows)
    assert table.count("\n") == len(rows) + 1


def test_headline_rows_pair_each_allocator_with_the_bare_solve_of_its_qps():
    rows = headline(steps=30, rounds=1)
    by_label = {row.label.split(" (")[0].split(",")[0]: row for row in rows}
    assert {"controller.step", "qp.allocate", "hqp.allocate"} <= set(by_label)
    assert "law C+orientation" in rows[0].label
    for row in rows:
        assert 0 < row.median_us <= row.p99_us
    # the allocators' ratio uses the bare row of the same QPs
    bare = {row.label: row for row in rows if row.label.startswith("bare")}
    assert by_label["qp.allocate"].bare_median_us == \
        bare["bare daqp: Model.update + solve, qp's QP"].median_us
    assert by_label["hqp.allocate"].bare_median_us == \
        bare["bare daqp: Model.update + solve, hqp's QP"].median_us
    parts = [row for row in rows if row.label.strip().startswith("of which")]
    assert len(parts) == 2 and sum(p.median_us for p in parts) <= 1.5 * rows[0].p99_us
    assert format_headline(rows).count("\n") == len(rows) + 1
