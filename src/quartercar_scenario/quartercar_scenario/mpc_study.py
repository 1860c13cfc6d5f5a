"""The MPC study: the constrained MPC and its road preview against passive, skyhook and the LQR (offline engine).

Three parts, each written to the output directory as a Markdown table and a CSV (and a plot):

- `random_roads`: ISO 8608 classes A-D at 10 and 20 m/s, one realization (seed 1), for passive, skyhook, the LQR,
  the MPC and the MPC with 0.2 s of preview: Wk rms, rms dynamic tire load, max travel, rms force, compute p99 and
  the LQR cost. The LQR runs at the MPC's weights (its tire weight), so "LQR" and "MPC" minimize the same cost.
- `preview_gain`: the MPC against its preview time on class C at 10 m/s and class D at 20 m/s: the cost and the Wk
  rms relative to no preview.
- `constrained`: the nonlinear corner (stops at +-50 mm, tire lift-off) with a 2 kN force limit, class D at 20 m/s:
  the clipped LQR against the MPC with and without preview: stop contacts, airborne time, Wk rms. Only with a plant
  that declares the stops (bump_stop_clearance); otherwise the table says so.

    python -m quartercar_scenario.mpc_study [--out report/mpc] [--duration 10]
"""
from __future__ import annotations

import argparse
import csv
import os

import quartercar
from quartercar_controller.mpc import MpcParameters
from quartercar_scenario.scenario import node_specs
from quartercar_scenario.tables import markdown_table

CLASSES = ("A", "B", "C", "D")
SPEEDS = (10.0, 20.0)
SAME_WEIGHTS = {"tire_deflection_weight": MpcParameters().tire_deflection_weight}
CONTROLLERS = {"passive": ("passive", {}), "skyhook": ("skyhook", {}), "LQR": ("lqr", SAME_WEIGHTS),
               "MPC": ("mpc", {}), "MPC, preview 0.2 s": ("mpc", {"preview_time": 0.2})}
PREVIEW_TIMES = (0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.8)
PREVIEW_ROADS = {"class C, 10 m/s": ("C", 10.0), "class D, 20 m/s": ("D", 20.0)}
CORNER = {"tire_lift_off": True, "bump_stop_clearance": 0.05, "rebound_stop_clearance": 0.05}
CONSTRAINED = {"road_class": "D", "vehicle_speed": 20.0, "output_limit": 2000.0, **SAME_WEIGHTS}
CONSTRAINED_CONTROLLERS = {"LQR, clipped at 2 kN": ("lqr", {}), "MPC": ("mpc", {}),
                           "MPC, preview 0.2 s": ("mpc", {"preview_time": 0.2})}
COLUMNS = {"weighted_rms_body_accel_mps2": "Wk rms m/s2", "rms_dynamic_tire_load_pct": "rms tire load %",
           "max_suspension_travel_m": "max travel m", "rms_force_n": "rms F N",
           "controller_compute_p99_us": "compute p99 us", "control_cost": "LQR cost"}
CORNER_COLUMNS = {"bump_stop_contacts": "bump stop contacts", "rebound_stop_contacts": "rebound stop contacts",
                  "airborne_time_s": "airborne s",
                  "weighted_rms_body_accel_mps2": "Wk rms m/s2", "max_suspension_travel_m": "max travel m",
                  "rms_force_n": "rms F N", "controller_compute_p99_us": "compute p99 us"}


def metrics(controller: str, sets: dict, duration: float) -> dict:
    return quartercar.simulate("iso8608", controller, duration, {"seed": 1, **sets}, engine="offline").metrics


def random_roads(duration: float) -> list[dict]:
    rows = []
    for road_class in CLASSES:
        for speed in SPEEDS:
            for name, (controller, sets) in CONTROLLERS.items():
                m = metrics(controller, {"road_class": road_class, "vehicle_speed": speed, **sets}, duration)
                rows.append({"road": f"{road_class}, {speed:g} m/s", "controller": name,
                             **{COLUMNS[k]: m.get(k) for k in COLUMNS}})
    return rows


def preview_gain(duration: float) -> list[dict]:
    rows = []
    for road, (road_class, speed) in PREVIEW_ROADS.items():
        base = None
        for seconds in PREVIEW_TIMES:
            m = metrics("mpc", {"road_class": road_class, "vehicle_speed": speed, "preview_time": seconds}, duration)
            base = base or m
            rows.append({"road": road, "preview s": seconds, "LQR cost": m["control_cost"],
                         "cost change %": 100.0 * (m["control_cost"] / base["control_cost"] - 1.0),
                         "Wk rms m/s2": m["weighted_rms_body_accel_mps2"],
                         "Wk change %": 100.0 * (m["weighted_rms_body_accel_mps2"]
                                                 / base["weighted_rms_body_accel_mps2"] - 1.0),
                         "max travel m": m["max_suspension_travel_m"]})
    return rows


def constrained(duration: float) -> list[dict]:
    if not set(CORNER) <= set(node_specs()["plant"]):
        return [{"controller": "(not run: the plant here has no stops; the nonlinear corner's settings "
                               f"{', '.join(CORNER)} are missing)"}]
    rows = []
    for name, (controller, sets) in CONSTRAINED_CONTROLLERS.items():
        m = metrics(controller, {**CONSTRAINED, **CORNER, **sets}, duration)
        rows.append({"controller": name, **{header: m.get(key) for key, header in CORNER_COLUMNS.items()}})
    return rows


def plot_preview_gain(rows: list[dict], path: str) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    for road in PREVIEW_ROADS:
        mine = [r for r in rows if r["road"] == road]
        for ax, key in zip(axes, ("cost change %", "Wk change %")):
            ax.plot([r["preview s"] for r in mine], [r[key] for r in mine], marker="o", label=road)
    for ax, title in zip(axes, ("LQR cost (what the MPC minimizes)", "Wk rms body acceleration")):
        ax.set(title=title, xlabel="preview time [s]", ylabel="% change from no preview")
        ax.axhline(0.0, color="black", lw=0.8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write(rows: list[dict], out: str, name: str) -> str:
    headers = list(dict.fromkeys(k for row in rows for k in row))
    with open(os.path.join(out, f"{name}.csv"), "w", newline="") as stream:
        writer = csv.DictWriter(stream, headers)
        writer.writeheader()
        writer.writerows(rows)
    text = markdown_table(rows, headers)
    with open(os.path.join(out, f"{name}.md"), "w") as stream:
        stream.write(text + "\n")
    return text


def run_study(out: str, duration: float = 10.0) -> dict[str, str]:
    """Every part's table (Markdown) by name, written to `out` with its CSV; the preview gain's plot too."""
    os.makedirs(out, exist_ok=True)
    gain = preview_gain(duration)
    plot_preview_gain(gain, os.path.join(out, "preview_gain.png"))
    return {"random_roads": write(random_roads(duration), out, "random_roads"),
            "preview_gain": write(gain, out, "preview_gain"),
            "constrained": write(constrained(duration), out, "constrained")}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join("report", "mpc"), help="where the tables and the plot go")
    parser.add_argument("--duration", type=float, default=10.0, help="s of simulated time per run")
    args = parser.parse_args(argv)
    for name, text in run_study(args.out, args.duration).items():
        print(f"## {name}\n\n{text}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
