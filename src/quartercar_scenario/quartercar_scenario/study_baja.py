"""The study's Baja section: every controller over the report's step and a Baja course's roads with the nonlinear
corner on (the tire only pushes, bump and rebound stops, a stiffer rebound damping), on the offline loop (the
nodes' cores, no processes, not recorded: the section adds seconds, not minutes, to the study).

Its runs are their own group ("baja"), so no table of the rest of the study changes.
"""
from __future__ import annotations

from quartercar_scenario.scenario import Scenario
from quartercar_scenario.tables import markdown_table

GROUP = "baja"
ROADS = ("step", "jump", "log", "whoops", "pothole", "drop")  # the report's step, then a Baja course (baja.py)
JUMP = "jump"   # the road the section's plot shows
DURATION = 3.0  # s: each road is behind the car by 1.5 s at the roads' defaults, then the landing settles
# The nonlinear corner of the study's plant (Table 1's masses, springs and dampers): the tire leaves the road,
# the travel ends at stops 75 mm either side of static, and the damper is twice as stiff in rebound.
CORNER = {"tire_lift_off": True, "bump_stop_clearance": 0.075, "bump_stop_stiffness": 2.0e5,
          "rebound_stop_clearance": 0.075, "rebound_stop_stiffness": 1.0e5, "suspension_damping_rebound": 2400.0}
# A jump takes body and wheel further from the road than the plant's default divergence_limit (0.5 m).
SETS = {**CORNER, "divergence_limit": 1.0}
TABLE = {"road": "road", "controller": "controller", "status": "status", "airborne_time_s": "airborne s",
         "peak_tire_force_n": "peak tire F N", "peak_bump_stop_force_n": "peak bump F N",
         "bump_stop_contacts": "bump contacts", "peak_rebound_stop_force_n": "peak rebound F N",
         "rebound_stop_contacts": "rebound contacts", "weighted_rms_body_accel_mps2": "Wk rms m/s2",
         "max_suspension_travel_m": "travel m", "peak_force_n": "peak F N"}
TEXT = [
    "Every controller over the report's 50 mm step and a Baja course's jump, log, whoops, pothole and drop",
    "(`quartercar roads`; their defaults, at 10 m/s) with the nonlinear corner on: "
    + ", ".join(f"`{k}={str(v).lower() if isinstance(v, bool) else f'{v:g}'}`" for k, v in SETS.items()) + ".",
    f"{DURATION:g} s each, on the offline loop (the nodes' cores, not recorded: `quartercar simulate --engine offline`",
    "with these settings records any of them). The table: baja.csv.",
    "Shaded: the spans with no tire force, the wheel in the air."]


def scenarios(controllers) -> list[tuple[str, str, Scenario]]:
    """(road, controller, scenario) of every run of the section."""
    return [(road, c, Scenario(profile=road, controller=c, duration=DURATION, sets=dict(SETS),
                               label=f"baja-{road}-{c}")) for road in ROADS for c in controllers]


def sentences(rows: list[dict]) -> list[str]:
    """Who keeps the tire on the road on each road, and the longest flight; a road without runs is left out."""
    out = []
    for road in ROADS:
        on_road = [r for r in rows if r["road"] == road and r.get("airborne_time_s") is not None]
        if not on_road:
            continue
        grounded = [r["controller"] for r in on_road if r["airborne_time_s"] == 0.0]
        shortest, longest = (f(on_road, key=lambda r: r["airborne_time_s"]) for f in (min, max))
        kept = ("every controller keeps the tire on the road" if len(grounded) == len(on_road) else
                f"the tire stays on the road under {', '.join(grounded)}" if grounded else
                f"no controller keeps the tire on the road; shortest in the air: {shortest['controller']}, "
                f"{shortest['airborne_time_s'] * 1e3:.0f} ms")
        flight = "" if longest["airborne_time_s"] == 0.0 else \
            f"; longest: {longest['controller']}, {longest['airborne_time_s'] * 1e3:.0f} ms"
        out.append(f"{road}: {kept}{flight}.")
    return out


def plots_markdown(images: list[str], rows: list[dict]) -> list[str]:
    """The section's part of the page's plots: what it runs, who stays on the road, the jump's plot."""
    return ["### A Baja course, off the ground (nonlinear corner)", "", *TEXT, "",
            *(f"- {sentence}" for sentence in sentences(rows)), "", *images, ""]


def tables_markdown(rows: list[dict]) -> list[str]:
    """One table per road: airborne time, the tire's and the stops' peaks, comfort and travel."""
    columns = [c for c in TABLE if c != "road"]
    lines = []
    for road in ROADS:
        on_road = [r for r in rows if r["road"] == road]
        if on_road:
            lines += [f"### The {road} road, nonlinear corner", "",
                      markdown_table(on_road, columns, [TABLE[c] for c in columns]), ""]
    return lines
