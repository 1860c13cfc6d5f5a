"""Loop characteristics of the node's PID on the plant, and the report's tables to compare with."""
from __future__ import annotations

from quartercar_analysis.loop import loop_characteristics
from quartercar_controller.pid import PidSettings
from quartercar_plant.model import QuarterCarParameters

KEYS = ("rise_time_s", "settling_time_s", "overshoot_pct", "gain_margin_db", "phase_margin_deg",
        "gain_crossover_rad_s", "phase_crossover_rad_s", "bandwidth_hz", "closed_loop_stable")

# The report's PID Tuner readouts (§4.2.1, §4.3.1): (label, kp, ki, kd, rise s, settling s, overshoot %)
REPORT_LOOP_TABLE = (
    ("P", 2044.0, 0.0, 0.0, 0.132, 2.17, 55.4),
    ("PI", 2044.0, 29116.0, 0.0, 1.07, 2.78, 0.944),
    ("PID", 2044.0, 29116.0, 500.0, 1.35, 2.42, 0.0),
    ("PI (sine case)", 2021.0, 29600.0, 0.0, 1.06, 2.78, 1.12),
    ("PID (sine case)", 2021.0, 29600.0, 500.0, 1.32, 2.36, 0.0),
)


def characteristics(plant: QuarterCarParameters, pid: PidSettings) -> dict:
    """T = CG/(1+CG) with the node's PID (its derivative filter included)."""
    out = loop_characteristics(plant.as_dict(), pid.kp, pid.ki, pid.kd, N=pid.derivative_filter)
    return {"kp": pid.kp, "ki": pid.ki, "kd": pid.kd, "derivative_filter": pid.derivative_filter,
            **{k: out.get(k) for k in KEYS}, "closed_loop_poles": out.get("closed_loop_poles")}


def report_comparison(plant: QuarterCarParameters | None = None) -> list[dict]:
    plant = plant or QuarterCarParameters()
    rows = []
    for label, kp, ki, kd, rise, settle, overshoot in REPORT_LOOP_TABLE:
        ours = characteristics(plant, PidSettings(kp=kp, ki=ki, kd=kd))
        rows.append({"controller": label, **ours, "report_rise_time_s": rise, "report_settling_time_s": settle,
                     "report_overshoot_pct": overshoot})
    return rows
