"""Loop characteristics of the node's PID on the plant, and the report's tables to compare with."""
from __future__ import annotations

from quartercar_analysis.loop import loop_characteristics
from quartercar_common.params_file import read_params_file
from quartercar_controller.pid import PidSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_scenario.scenario import preset_gains
from quartercar_scenario.tables import fmt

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


# Parameters a params file may hold besides the plant's and the PID's: every node declares them.
NODE_COMMON = ("time_step", "use_sim_time")


def loop_settings(controller: str = "pid", params_file: str | None = None,
                  sets: dict | None = None) -> tuple[QuarterCarParameters, PidSettings]:
    """The plant and the PID of a loop: a preset's gains, overridden by a params file, overridden by `sets`.

    Parameters
    ----------
    controller : str
        A PID preset (p, pi, pid) whose gains (the report's) come first.
    params_file : str, optional
        A pid_controller params YAML; the parameters of all its node sections are used.
    sets : dict, optional
        {name: value} of plant or PID parameters, applied last.

    Returns
    -------
    tuple[QuarterCarParameters, PidSettings]

    Raises
    ------
    ValueError
        A malformed params file (FILE:LINE), a name neither the plant nor the PID declares, or a value
        their settings refuse.
    """
    values = {**preset_gains(controller)}
    if params_file:
        for parameters in read_params_file(params_file).values():
            values.update(parameters)
    values.update(sets or {})
    plant_names, pid_names = set(QuarterCarParameters.names()), set(PidSettings.names())
    unknown = set(values) - plant_names - pid_names - set(NODE_COMMON)
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(sorted(unknown))}")
    plant = QuarterCarParameters(**{k: v for k, v in values.items() if k in plant_names})
    pid = PidSettings(**{k: v for k, v in values.items() if k in pid_names})
    return plant, pid


def characteristics(plant: QuarterCarParameters, pid: PidSettings, plant_form: str = "physical") -> dict:
    """T = CG/(1+CG) with the node's PID (its derivative filter and measurement included).

    Parameters
    ----------
    plant, pid
        The loop's plant and PID.
    plant_form : {"physical", "report"}
        G of the plant node's model, or of the report's eqs. 8-13 (+F on both masses).
    """
    out = loop_characteristics(plant.as_dict(), pid.kp, pid.ki, pid.kd, N=pid.derivative_filter,
                               measurement=pid.measurement, plant_form=plant_form)
    return {"kp": pid.kp, "ki": pid.ki, "kd": pid.kd, "derivative_filter": pid.derivative_filter,
            **{k: out.get(k) for k in KEYS}, "closed_loop_poles": out.get("closed_loop_poles")}


def characteristics_lines(result: dict) -> list[str]:
    """characteristics' figures as lines of text, one per figure (`quartercar loop` and `quartercar tune`)."""
    lines = [f"  {key:24s} {fmt(value, 4)}" for key, value in result.items() if key != "closed_loop_poles"]
    poles = ", ".join(f"{re:.3g}{im:+.3g}j" for re, im in result["closed_loop_poles"] or [])
    return [*lines, f"  {'closed_loop_poles':24s} {poles}"]


def report_comparison(plant: QuarterCarParameters | None = None) -> list[dict]:
    """The report's five rows next to two loops with the node's PID: the report's own (+F on both masses,
    measuring x1 - x2) and ours (the physical plant, measuring x1, the p/pi/pid presets' loop)."""
    plant = plant or QuarterCarParameters()
    loops = (("report: x1 - x2, +F on both masses", "report", "suspension_deflection"),
             ("ours: x1, physical plant", "physical", "body_displacement"))
    rows = []
    for loop, plant_form, measurement in loops:
        for label, kp, ki, kd, rise, settle, overshoot in REPORT_LOOP_TABLE:
            pid = PidSettings(kp=kp, ki=ki, kd=kd, measurement=measurement)
            rows.append({"loop": loop, "controller": label, **characteristics(plant, pid, plant_form),
                         "report_rise_time_s": rise, "report_settling_time_s": settle,
                         "report_overshoot_pct": overshoot})
    return rows
