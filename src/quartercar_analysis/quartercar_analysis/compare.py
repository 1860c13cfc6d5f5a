"""Side-by-side metrics and overlaid time series of several recorded runs. No ROS imports."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from quartercar_analysis.recording_metrics import RunData, metrics_of


def _lowest(per_key: dict | None) -> tuple[float | None, str | None]:
    """The smallest value of a per-topic metric and its topic (None, None: nothing can be told)."""
    known = {k: v for k, v in (per_key or {}).items() if isinstance(v, (int, float))}
    if not known:
        return None, None
    key = min(known, key=known.get)
    return known[key], key


def summarised(metrics: dict) -> dict:
    """The metrics with one value each, for a table cell: a per-topic metric (recorded_fraction) becomes its
    minimum and, beside it, the topic it belongs to."""
    out = {}
    for key, value in metrics.items():
        if isinstance(value, dict):
            out[f"{key}_min"], out[f"{key}_min_topic"] = _lowest(value)
        else:
            out[key] = value
    return out


def metric_differences(runs: list[RunData], table_cells: bool = False) -> tuple[list[str], dict[str, list]]:
    """(labels, {metric: [value of each run]}) plus, per later run, its difference to the first.

    table_cells: every value one number, string or None (summarised), for a printed table; otherwise a
    per-topic metric stays a dict per run (JSON)."""
    labels = [os.path.basename(r.path) for r in runs]
    values = [summarised(metrics_of(r)) if table_cells else metrics_of(r) for r in runs]
    table: dict[str, list] = {}
    for key in values[0]:
        row = [v.get(key) for v in values]
        base = row[0]
        diffs = [(x - base) if isinstance(x, (int, float)) and isinstance(base, (int, float))
                 and not isinstance(x, bool) and not isinstance(base, bool) else None for x in row[1:]]
        table[key] = row + diffs
    return labels, table


def plot_overlay(runs: list[RunData], path: str) -> str:
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for run in runs:
        t = run.trajectory
        label = os.path.basename(run.path)
        axes[0].plot(t.time_s, t.body_displacement_m * 1e3, label=label)
        axes[1].plot(t.time_s, t.force_n, label=label)
        axes[2].plot(t.time_s, (t.body_displacement_m - t.wheel_displacement_m) * 1e3, label=label)
    axes[0].plot(runs[0].trajectory.time_s, runs[0].trajectory.road_m * 1e3, color="black", alpha=0.4,
                 lw=1, label="road x3 (first run)")
    axes[0].set(ylabel="body x1 [mm]", title="Run comparison")
    axes[1].set(ylabel="actuator force F [N]")
    axes[2].set(ylabel="travel x1 − x2 [mm]", xlabel="time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
