"""Parameter-sweep plots: a metric against the swept parameter, one line per controller. No ROS imports.

Runs that differ in anything else (road seeds, a second grid axis) fall on the same point: the line
is their mean and the band their min..max, so a seed list reads as a spread, not as a tangle of lines.
Runs without the metric (None: undefined or diverged) are left out of their point; diverged runs
(status "diverged") are named at the foot of their x position instead.
"""
from __future__ import annotations

import math
import os

import matplotlib

matplotlib.use("Agg")  # files only; no display on CI
import matplotlib.pyplot as plt

from quartercar_analysis.report import FIGURE_DPI, line_styles


def _number(value) -> float | None:
    if isinstance(value, bool) or value is None:
        return None if value is None else float(value)
    if isinstance(value, (int, float)) and math.isfinite(value):
        return float(value)
    return None


def aggregate(rows: list[dict], x: str, metric: str, line: str = "controller") -> dict[str, list[tuple]]:
    """{line value: [(x value, mean, min, max, count)]}, x values in first-seen order."""
    points: dict[str, dict] = {}
    for row in rows:
        values = points.setdefault(str(row[line]), {}).setdefault(row[x], [])
        number = _number(row.get(metric))
        if number is not None:
            values.append(number)
    return {name: [(xv, sum(v) / len(v), min(v), max(v), len(v)) for xv, v in by_x.items() if v]
            for name, by_x in points.items()}


def plot_sweep(rows: list[dict], x: str, metric: str, path: str, title: str = "", spread_over=(),
               line: str = "controller") -> str:
    """PNG of metric against x; numeric x on a linear axis, anything else (case names) as categories."""
    lines = aggregate(rows, x, metric, line)
    x_values = list(dict.fromkeys(row[x] for row in rows))
    numeric = all(_number(v) is not None for v in x_values)
    position = (lambda v: float(v)) if numeric else {v: i for i, v in enumerate(x_values)}.__getitem__
    fig, ax = plt.subplots(figsize=(8, 4.8), layout="constrained")
    styles = line_styles(lines)
    for name, points in lines.items():
        label, color, style = styles[name]
        points = sorted(points, key=lambda p: position(p[0]))
        xs = [position(p[0]) for p in points]
        ax.plot(xs, [p[1] for p in points], color=color, ls=style, marker="o", label=label)
        if any(p[4] > 1 for p in points):
            ax.fill_between(xs, [p[2] for p in points], [p[3] for p in points], color=color, alpha=0.2)
    diverged: dict = {}
    for row in rows:
        if row.get("status") == "diverged":
            names = diverged.setdefault(row[x], [])
            if str(row[line]) not in names:
                names.append(str(row[line]))
    for xv, names in diverged.items():
        ax.annotate("diverged:\n" + ", ".join(line_styles(names)[n][0].split()[0] for n in names),
                    (position(xv), 0.02), xycoords=("data", "axes fraction"), ha="center", va="bottom",
                    fontsize=8, color="tab:red")
    if not numeric:
        ax.set_xticks(range(len(x_values)), [str(v) for v in x_values], rotation=15 if len(x_values) > 3 else 0,
                      fontsize=8)
    note = f" (mean, band min..max over {', '.join(spread_over)})" if spread_over else ""
    ax.set(title=(title or f"{metric} against {x}") + note, xlabel=x, ylabel=metric)
    ax.grid(alpha=0.3)
    if lines:  # off the data
        fig.legend(loc="outside right upper", fontsize=9, frameon=False)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=FIGURE_DPI)
    plt.close(fig)
    return path
