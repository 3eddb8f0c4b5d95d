"""Tables of metrics for the terminal and for markdown, side by side per run."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["DEFAULT_TABLE_METRICS", "metrics_table"]

#: metric key -> (label, unit) shown by default, in this order
DEFAULT_TABLE_METRICS: dict[str, tuple[str, str]] = {
    "settling_time": ("settling time", "s"),
    "y1_rms_after_settling": ("y1 RMS after settling", "m"),
    "y1_max_after_settling": ("y1 max after settling", "m"),
    "path_residual_rms": ("path-task residual RMS", "task units"),
    "orientation_error_rms": ("orientation error RMS", "rad"),
    "saturation_fraction": ("time saturated", "fraction"),
    "limit_violations": ("limit violations", "count"),
    "limit_violation_max": ("largest limit excess", "N"),
    "dead_zone_violations": ("dead-zone violations", "count"),
    "dead_zone_zeroed": ("commands zeroed by a dead zone", "count"),
    "rate_violations": ("rate violations", "count"),
    "max_command_step": ("largest command step", "N"),
    "max_command_step_after_faults": ("largest step after faults", "N"),
    "energy": ("energy proxy sum|f|^1.5 dt", "N^1.5 s"),
    "alloc_time_median_us": ("allocation time median", "us"),
    "alloc_time_p99_us": ("allocation time p99", "us"),
    "alloc_fallbacks": ("allocation fallbacks", "count"),
    "diverged": ("diverged", "yes/no"),
}


def _format(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value == 0:
            return "0"
        magnitude = abs(value)
        if magnitude >= 1e5 or magnitude < 1e-3:
            return f"{value:.3e}"
        return f"{value:.4g}"
    return str(value)


def metrics_table(
    runs: Mapping[str, Mapping[str, Any]],
    metrics: Mapping[str, tuple[str, str]] | Sequence[str] | None = None,
    markdown: bool = False,
) -> str:
    """Format metrics of several runs side by side, one column per run.

    Parameters
    ----------
    runs
        Run label (e.g. allocator name) -> its metrics dict.
    metrics
        Which metrics (key -> (label, unit)), default :data:`DEFAULT_TABLE_METRICS`.
    markdown
        A GitHub-flavoured markdown table instead of aligned plain text.
    """
    if metrics is None:
        metrics = DEFAULT_TABLE_METRICS
    elif not isinstance(metrics, Mapping):
        metrics = {key: DEFAULT_TABLE_METRICS.get(key, (key, "")) for key in metrics}
    labels = list(runs)
    header = ["metric", "unit", *labels]
    rows = [[label, unit, *[_format(runs[run].get(key)) for run in labels]]
            for key, (label, unit) in metrics.items()]
    if markdown:
        lines = ["| " + " | ".join(header) + " |",
                 "|" + "|".join(["---", "---"] + ["---:"] * len(labels)) + "|"]
        lines += ["| " + " | ".join(row) + " |" for row in rows]
        return "\n".join(lines) + "\n"
    widths = [max(len(str(row[i])) for row in [header, *rows]) for i in range(len(header))]
    def line(row: list[str]) -> str:
        cells = [row[0].ljust(widths[0]), row[1].ljust(widths[1])]
        cells += [row[i].rjust(widths[i]) for i in range(2, len(row))]
        return "  ".join(cells).rstrip()
    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(header), rule, *[line(row) for row in rows]]) + "\n"
