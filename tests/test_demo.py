"""``varact demo``: a run where the allocators really differ after the fault, told briefly."""

import pytest

from varact.cli import main
from varact.commands.demo import DEMO_ALLOCATORS, DEMO_FIGURES


@pytest.mark.slow
def test_demo_tells_its_story_in_a_few_lines_and_writes_its_files(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    assert len(printed) <= 8  # a headline, not the table
    rows = {}
    for line in printed:
        words = line.split()
        if words and words[0] in DEMO_ALLOCATORS:
            # name, |y1| max [mm], heading error max [rad], commands beyond the limits
            rows[words[0]] = (1e-3 * float(words[1]), float(words[2]), int(words[3]))
    assert set(rows) == set(DEMO_ALLOCATORS)
    # after the fault the reference pseudo-inverse loses the path (metres) and asks for
    # forces beyond the limits; the QPs hold the path to a millimetre within the limits,
    # letting the heading give way (heading error above a radian)
    assert rows["pinv-zeta"][0] > 0.5 and rows["pinv-zeta"][2] > 0
    assert rows["pinv-clip"][0] > 0.5 and rows["pinv-clip"][2] == 0
    for name in ("qp", "hqp"):
        y1_max, heading_error, violations = rows[name]
        assert y1_max < 2e-3 and violations == 0 and heading_error > 1.0
    assert rows["hqp"][0] <= rows["qp"][0]  # strict priority: the path task first
    for name in DEMO_FIGURES:
        assert (out / f"{name}.png").stat().st_size > 10_000
    table = (out / "metrics.md").read_text()
    assert all(name in table for name in DEMO_ALLOCATORS)
    assert all((out / f"timeseries-{name}.csv").exists() for name in DEMO_ALLOCATORS)
    assert "comparison.png" in printed[-1]
