"""The closed-loop table: its rows, and the replayed loop that times the loop alone."""

from __future__ import annotations

from varact.bench.closed_loop import (
    closed_loop_benchmark,
    format_closed_loop,
    loop_without_controller,
)


def test_the_replayed_loop_reproduces_the_recorded_run():
    # the loop alone is timed on the controller outputs of a real run: the same states come
    # out only if the replay drives exactly the same loop
    alone = loop_without_controller("pinv-zeta", "rk2", duration=2.0, repeats=1)
    assert alone["same_states"]
    assert 0 < alone["loop_us"] and 0 < alone["step_median_us"]


def test_closed_loop_rows_and_table():
    rows = closed_loop_benchmark([("pinv-zeta", "rk2"), ("qp", "rk4")], duration=1.0,
                                 repeats=1)
    assert [(r["allocator"], r["method"]) for r in rows] == [("pinv-zeta", "rk2"), ("qp", "rk4")]
    for row in rows:
        assert row["steps"] == 100 and row["wall_median_s"] <= row["wall_max_s"]
        assert row["target_s"] is not None and row["loop_target_us"] is not None
        assert 0 < row["loop_us"] and 0 < row["alloc_median_us"]
    assert format_closed_loop(rows).count("\n") == len(rows) + 1
