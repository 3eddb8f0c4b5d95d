"""The campaign summary: one table (scenario x allocator x metric) as markdown and CSV.

Both files are written from the same :func:`summary_frame`, whose numbers are rounded once
(to :data:`SIGNIFICANT_DIGITS` significant digits), so the markdown and the CSV carry exactly
the same numbers. Booleans are written ``yes`` / ``no``; "not applicable" (``None``: no fault,
no orientation task, never settled) is ``-`` in markdown and an empty cell in CSV.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from varact.sim.campaign import Campaign
from varact.sim.output import write_csv, write_text

__all__ = [
    "SIGNIFICANT_DIGITS",
    "SUMMARY_METRICS",
    "round_significant",
    "scenario_figure",
    "summary_frame",
    "summary_markdown",
    "write_summary",
]

#: digits kept in the summary numbers
SIGNIFICANT_DIGITS = 4

#: metric key -> column header (with its unit), in table order
SUMMARY_METRICS: dict[str, str] = {
    "settled": "settled",
    "settling_time": "settling time [s]",
    "y1_rms_after_settling": "y1 RMS after settling [m]",
    "y1_max_after_settling": "y1 max after settling [m]",
    "orientation_error_rms": "orientation error RMS [rad]",
    "saturation_fraction": "time saturated [fraction]",
    "limit_violations": "limit violations [count]",
    "limit_violation_max": "largest limit excess [N]",
    "rate_violations": "rate violations [count]",
    "dead_zone_violations": "dead-zone violations [count]",
    "max_command_step_after_faults": "largest step after faults [N]",
    "energy": "energy proxy [N^1.5 s]",
    "law_switches": "law switches [count]",
    "alloc_time_median_us": "allocation time median [us]",
    "diverged": "diverged",
}


def round_significant(value: float, digits: int = SIGNIFICANT_DIGITS) -> float:
    """``value`` rounded to ``digits`` significant digits (0, inf and NaN unchanged)."""
    if value == 0 or not math.isfinite(value):
        return float(value)
    return float(f"{value:.{digits}g}")


def _cell(value: Any) -> Any:
    if value is None:
        return None
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return None if math.isnan(value) else round_significant(value)
    return str(value)


def summary_frame(campaign: Campaign,
                  metrics: Mapping[str, str] | None = None) -> pd.DataFrame:
    """One row per (scenario, allocator) run, one column per metric, numbers rounded.

    Columns: ``scenario``, ``allocator``, the headers of ``metrics`` (default
    :data:`SUMMARY_METRICS`) and ``events`` (the run's fault / switch / cannot-follow /
    fallback / divergence events as ``kind@time``) or the error of a run that raised.
    """
    metrics = SUMMARY_METRICS if metrics is None else metrics
    rows = []
    for run in campaign.runs:
        row: dict[str, Any] = {"scenario": run.scenario, "allocator": run.allocator}
        if run.result is None:
            row.update(dict.fromkeys(metrics.values()))
            row["events"] = "error: " + (run.error or "").splitlines()[-1]
        else:
            for key, header in metrics.items():
                row[header] = _cell(run.result.metrics.get(key))
            row["events"] = " ".join(
                f"{event.kind}@{event.time:g}" for event in run.result.events
                if event.kind in ("law-switch", "cannot-follow", "fallback", "diverged"))
        rows.append(row)
    columns = ["scenario", "allocator", *metrics.values(), "events"]
    return pd.DataFrame(rows, columns=columns, dtype=object)


def _markdown_cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float):
        return repr(value)
    return str(value).replace("|", "\\|") or "-"


def summary_markdown(frame: pd.DataFrame, title: str = "Allocator comparison") -> str:
    """The summary frame as a GitHub-flavoured markdown table (same numbers as the CSV)."""
    header = list(frame.columns)
    lines = [f"# {title}", "", "| " + " | ".join(header) + " |",
             "|" + "|".join("---" if i < 2 or h == "events" else "---:"
                            for i, h in enumerate(header)) + "|"]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(_markdown_cell(value) for value in row) + " |")
    return "\n".join(lines) + "\n"


def scenario_figure(campaign: Campaign, scenario: str):
    """Figure of one scenario: every allocator's track (left) and tracking errors (right)."""
    import matplotlib.pyplot as plt

    from varact.viz import plot_tracking, plot_trajectory

    results = campaign.results(scenario)
    fig, axes = plt.subplot_mosaic([["track", "y1"], ["track", "psi"], ["track", "nu"]],
                                   figsize=(14.0, 7.0), layout="constrained",
                                   width_ratios=[1.0, 1.2])
    axes["psi"].sharex(axes["y1"])
    axes["nu"].sharex(axes["y1"])
    plot_trajectory(results, ax=axes["track"], poses=4, title="track")
    plot_tracking(results, axes=[axes["y1"], axes["psi"], axes["nu"]], title="")
    description = campaign.descriptions.get(scenario, "")
    fig.suptitle(f"{scenario}: {description}" if description else scenario)
    return fig


def write_summary(campaign: Campaign, out: str | os.PathLike[str],
                  figures: bool = True) -> list[Path]:
    """Write ``summary.md``, ``summary.csv`` and (optionally) ``figures/<scenario>.png``.

    Returns the written paths.
    """
    folder = Path(out)
    frame = summary_frame(campaign)
    written = [write_text(folder / "summary.md", summary_markdown(frame)),
               write_csv(folder / "summary.csv", frame)]
    if figures:
        from varact.viz import save_figure

        for scenario in campaign.scenarios:
            if campaign.results(scenario):
                written.append(save_figure(scenario_figure(campaign, scenario),
                                           folder / "figures" / f"{scenario}.png"))
    return written
