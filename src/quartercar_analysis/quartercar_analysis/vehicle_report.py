"""Plots of a half or full car run: body motion and the corners. No ROS imports."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only; no display on CI
import matplotlib.pyplot as plt

from quartercar_analysis.report import _save
from quartercar_analysis.vehicle_offline import VehicleTrajectory

# coordinate -> (title, scale to plotted unit, displacement, rate, acceleration units)
COORDINATES = {
    "body_heave": ("heave", 1e3, "mm", "mm/s", "mm/s²"),
    "body_pitch": ("pitch (+ nose down)", 57.29577951308232, "deg", "deg/s", "deg/s²"),
    "body_roll": ("roll (+ left up)", 57.29577951308232, "deg", "deg/s", "deg/s²"),
}


def plot_body_motion(traj: VehicleTrajectory, directory: str, stem: str = "vehicle") -> str:
    """One row per body coordinate: displacement, rate and acceleration against time."""
    rows = traj.body_coordinates
    fig, axes = plt.subplots(len(rows), 3, figsize=(13, 2.9 * len(rows)), sharex=True, squeeze=False)
    for r, coordinate in enumerate(rows):
        title, scale, unit, rate_unit, accel_unit = COORDINATES[coordinate]
        i = traj.coordinate(coordinate)
        for c, (data, what, u) in enumerate(((traj.body_position, "", unit), (traj.body_velocity, " rate", rate_unit),
                                             (traj.body_acceleration, " acceleration", accel_unit))):
            ax = axes[r][c]
            ax.plot(traj.time_s, data[:, i] * scale, lw=1.2)
            ax.set(ylabel=f"{title}{what} [{u}]")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{traj.model} car: body motion at the centre of gravity")
    return _save(fig, directory, f"{stem}_body.png")


def plot_corners(traj: VehicleTrajectory, directory: str, stem: str = "vehicle") -> str:
    """Road, suspension travel and actuator force per corner."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for i, corner in enumerate(traj.corners):
        axes[0].plot(traj.time_s, traj.road_m[:, i] * 1e3, lw=1.0, label=corner)
        axes[1].plot(traj.time_s, (traj.corner_displacement_m[:, i] - traj.wheel_displacement_m[:, i]) * 1e3,
                     lw=1.0, label=corner)
        axes[2].plot(traj.time_s, traj.force_n[:, i], lw=1.0, label=corner)
    axes[0].set(ylabel="road under the wheel [mm]", title=f"{traj.model} car: the corners")
    axes[1].set(ylabel="suspension travel [mm]")
    axes[2].set(ylabel="actuator force [N]", xlabel="time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=9)
    return _save(fig, directory, f"{stem}_corners.png")
