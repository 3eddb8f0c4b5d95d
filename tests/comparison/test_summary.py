"""The summary table: markdown and CSV carry the same numbers; one figure per scenario."""

from __future__ import annotations

import csv
import math

import pytest

from varact.cli import main
from varact.sim.summary import (
    SUMMARY_METRICS,
    round_significant,
    summary_frame,
    summary_markdown,
    write_summary,
)


def _markdown_rows(text: str) -> tuple[list[str], list[list[str]]]:
    lines = [line for line in text.splitlines() if line.startswith("|")]
    def cells(line: str) -> list[str]:
        return [cell.strip() for cell in line.strip().strip("|").split(" | ")]
    return cells(lines[0]), [cells(line) for line in lines[2:]]


def _csv_rows(path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="", encoding="utf-8") as stream:
        rows = list(csv.reader(stream))
    return rows[0], rows[1:]


def _same(md: str, cell: str) -> bool:
    if md == "-":
        return cell == ""
    try:
        return float(md) == float(cell)
    except ValueError:
        return md == cell


def _assert_same_numbers(folder):
    md_header, md_rows = _markdown_rows((folder / "summary.md").read_text())
    csv_header, csv_rows = _csv_rows(folder / "summary.csv")
    assert md_header == csv_header
    assert len(md_rows) == len(csv_rows) > 0
    numbers = 0
    for md_row, csv_row in zip(md_rows, csv_rows, strict=True):
        assert len(md_row) == len(csv_row) == len(md_header)
        for header, md, cell in zip(md_header, md_row, csv_row, strict=True):
            assert _same(md, cell), (header, md, cell)
            numbers += md not in ("-", "yes", "no") and header not in (
                "scenario", "allocator", "events")
    assert numbers > 0
    return md_header, md_rows


def test_summary_of_the_library_md_and_csv_same_numbers_and_one_figure_each(library_campaign,
                                                                           tmp_path):
    written = write_summary(library_campaign, tmp_path, figures=True)
    header, rows = _assert_same_numbers(tmp_path)
    assert len(rows) == len(library_campaign.runs)
    assert header[:2] == ["scenario", "allocator"]
    assert set(SUMMARY_METRICS.values()) <= set(header)
    figures = sorted(p.name for p in (tmp_path / "figures").iterdir())
    assert figures == sorted(f"{name}.png" for name in library_campaign.scenarios)
    assert all(p.stat().st_size > 10_000 for p in written if p.suffix == ".png")


def test_summary_numbers_are_the_metrics_rounded(library_campaign):
    frame = summary_frame(library_campaign)
    row = frame[(frame.scenario == "crab3-aggressive") & (frame.allocator == "pinv-zeta")]
    metrics = library_campaign.get("crab3-aggressive", "pinv-zeta").result.metrics
    assert row["limit violations [count]"].item() == metrics["limit_violations"] > 0
    assert row["y1 max after settling [m]"].item() == pytest.approx(
        metrics["y1_max_after_settling"], rel=1e-3)
    assert row["settled"].item() == ("yes" if metrics["settled"] else "no")


def test_a_failed_run_is_a_row_with_its_error(library_campaign):
    from varact.sim.campaign import Campaign, CampaignRun

    broken = Campaign([CampaignRun("x", "qp", None, "Traceback\nRuntimeError: boom")])
    frame = summary_frame(broken)
    assert frame["events"].item() == "error: RuntimeError: boom"
    assert "| x | qp | -" in summary_markdown(frame)


@pytest.mark.parametrize(("value", "expected"), [(0.0, 0.0), (123456.0, 123500.0),
                                                 (-0.000123456, -0.0001235),
                                                 (math.inf, math.inf)])
def test_round_significant(value, expected):
    assert round_significant(value) == expected


def test_compare_all_command_writes_the_summary(tmp_path, capsys):
    status = main(["compare", "--all", "--allocators", "qp,pinv-zeta", "--duration", "1",
                   "--no-figures", "--out", str(tmp_path), "--workers", "2"])
    assert status == 0
    printed = capsys.readouterr().out
    assert "| crab3-double-failure | pinv-zeta |" in printed
    _, rows = _assert_same_numbers(tmp_path)
    assert {row[1] for row in rows} == {"qp", "pinv-zeta"}
    assert len(rows) == 2 * len({row[0] for row in rows}) >= 20


def test_compare_needs_a_scenario_or_all(capsys):
    assert main(["compare"]) == 2
    assert "--all" in capsys.readouterr().err
    assert main(["compare", "crab3-nominal", "--all"]) == 2
    assert main(["compare", "crab3-nominal", "--workers", "2"]) == 2
