"""The guidance table of ``varact bench``: one pair of rows per law, run in the law it names."""

import math

from varact.bench.guidance import format_guidance, guidance_benchmark


def test_each_case_runs_in_its_law_and_every_time_is_positive():
    rows = guidance_benchmark(steps=30, rounds=1)
    labels = [row.label for row in rows]
    assert len(rows) == 9
    assert "[C+orientation]" in labels[0] and "[C']" in labels[2] and "[vectoring]" in labels[4]
    assert "weakening" in labels[6] and "[C+orientation]" in labels[6]
    assert labels[-1].startswith("LawSelector.select")
    for row in rows:
        assert 0.0 < row.median_us <= row.p99_us
        assert math.isnan(row.cpu_median_us) or row.cpu_median_us > 0.0
    # the guidance part of a step is part of that step
    for guidance, step in zip(rows[0:8:2], rows[1:8:2], strict=True):
        assert guidance.median_us < step.median_us
    assert format_guidance(rows).count("\n") == len(rows) + 1
