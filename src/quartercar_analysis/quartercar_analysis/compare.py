"""Side-by-side metrics and overlaid time series of several recorded runs. No ROS imports."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from quartercar_analysis.recording_metrics import RunData, metrics_of


def metric_differences(runs: list[RunData]) -> tuple[list[str], dict[str, list]]:
    """(labels, {metric: [value of each run]}) plus, per later run, its difference to the first."""
    labels = [os.path.basename(r.path) for r in runs]
    values = [metrics_of(r) for r in runs]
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
