"""The report's study as node runs, and the report written from their recordings.

Runs: roads {ramp-step-ramp, sine, step} x controllers {passive, P, PI, PID (report
gains, on x1), the report's PID as it describes it (on x1 - x2), skyhook, groundhook, hybrid,
LQR}, passive with the report's constant 1500 N on
the step, the §4.5 parameter change on the ramp-step-ramp road under both readings of
it, the LQR on the step with each hardware-realism option (actuator, sensors, 200 Hz), and every controller
on the step and a Baja course's roads with the nonlinear corner (study_baja, on the offline engine).
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from quartercar_analysis.recording_metrics import RunData, load_run, metrics_of
from quartercar_analysis.report import (
    built_in_controllers,
    html_page,
    percent_changes,
    plot_airborne,
    plot_change_bars,
    plot_parameter_study,
    plot_road,
    write_tables,
)
from quartercar_analysis.run import added_metric_keys
from quartercar_common import contract
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.stepping import LoopSettings
from quartercar_scenario import study_baja
from quartercar_scenario.loop import report_comparison
from quartercar_scenario.offline import run_scenario_offline
from quartercar_scenario.run_result import RunResult
from quartercar_scenario.scenario import Scenario
from quartercar_scenario.tables import markdown_table, text_table
from road_profile.roads import pick_road

ROADS = ("ramp-step-ramp", "sine", "step")
CONTROLLERS = built_in_controllers()  # every controller setup.py registers, in the report's order
REPORT_CONTROLLERS = ("p", "pi", "pid")  # the report's own, which §4.5 re-tunes nothing for
# Hardware realism, each option alone and all together, on the controller that measures the most (LQR).
REALISM_ROAD, REALISM_CONTROLLER = "step", "lqr"
ACTUATOR = {"actuator_time_constant": 1.0 / 60.0, "actuator_rate_limit": 1.0e5}  # MathWorks' 1/(s/60+1); 100 kN/s
SENSORS = {"sensor_delay_steps": 2, "sensor_position_noise_std": 5e-4, "sensor_velocity_noise_std": 5e-3,
           "sensor_acceleration_noise_std": 0.05, "sensor_seed": 1}
CONTROL_200HZ = {"control_period": 0.005}
REALISM = {
    "actuator lag 1/60 s, 100 kN/s": ACTUATOR,
    "sensors: 2 ms delay, noise": SENSORS,
    "control at 200 Hz": CONTROL_200HZ,
    "all three": {**ACTUATOR, **SENSORS, **CONTROL_200HZ},
}
# Each table's columns and their headers, in order; every other registered metric adds a column for each of its
# keys to the run tables (quartercar_analysis.run.added_metric_keys).
REALISM_TABLE = {"setting": "setting", "status": "status", "peak_body_displacement_m": "peak x1 m",
                 "overshoot_pct": "OS %", "settling_time_s": "settle s", "rms_body_accel_mps2": "rms acc m/s2",
                 "max_suspension_travel_m": "travel m", "peak_tire_unloading_n": "tire unload N",
                 "rms_dynamic_tire_force_n": "rms tire F N", "rms_force_n": "rms F N", "peak_force_n": "peak F N"}
# §4.5: its text says the tire changed (Mu +40 kg, kt -10000 N/m, ct +100 N s/m); its table also
# prints ks = 1800 N/m. We run both readings and take the text's (ks unchanged) as the physical one.
SECTION_45 = {
    "old (Table 1)": {},
    "new, text reading (ks 18000)": {"unsprung_mass": 90.0, "tire_stiffness": 170000.0, "tire_damping": 900.0},
    "new, table reading (ks 1800)": {"unsprung_mass": 90.0, "tire_stiffness": 170000.0, "tire_damping": 900.0,
                                     "suspension_stiffness": 1800.0},
}
SECTION_45_REPORT = {"p": (0.135, 2.21, 53.7), "pi": (1.07, 2.83, 1.71), "pid": (1.24, 2.25, 0.998)}

RUN_TABLE = {"road": "road", "controller": "controller", "status": "status", "rise_time_s": "rise s",
             "settling_time_s": "settle s", "overshoot_pct": "OS %", "steady_state_error_m": "ss err m",
             "steady_amplitude_ratio": "x1/x3", "peak_body_displacement_m": "peak x1 m",
             "rms_body_accel_mps2": "rms acc m/s2", "weighted_rms_body_accel_mps2": "Wk rms m/s2",
             "vdv_body_accel_mps1_75": "VDV m/s1.75", "max_suspension_travel_m": "travel m",
             "rms_suspension_travel_m": "rms travel m", "peak_tire_unloading_n": "tire unload N",
             "rms_dynamic_tire_force_n": "rms tire F N", "rms_dynamic_tire_load_pct": "rms tire load %",
             "rms_force_n": "rms F N", "peak_force_n": "peak F N", "steps": "steps", "sim_time_s": "sim s",
             "wall_time_s": "wall s", "comfort_reaction": "ISO 2631 comfort"}
# The page's road tables: two per road that fit a screen's width (a column no run has a value in is left out).
PAGE_HEADERS = {**RUN_TABLE, "wheel_lift_off": "wheel lifts off"}
PAGE_TABLES = {
    "Body response and comfort": ["controller", "status", "rise_time_s", "settling_time_s", "overshoot_pct",
                                  "steady_state_error_m", "steady_amplitude_ratio", "peak_body_displacement_m",
                                  "rms_body_accel_mps2", "weighted_rms_body_accel_mps2", "vdv_body_accel_mps1_75",
                                  "comfort_reaction"],
    "Suspension, tire and actuator": ["controller", "max_suspension_travel_m", "rms_suspension_travel_m",
                                      "peak_tire_unloading_n", "wheel_lift_off", "rms_dynamic_tire_force_n",
                                      "rms_dynamic_tire_load_pct", "rms_force_n", "peak_force_n"],
}
LOOP_TABLE = {"loop": "loop", "controller": "controller", "kp": "kp", "ki": "ki", "kd": "kd",
              "rise_time_s": "rise s", "report_rise_time_s": "report: rise s", "settling_time_s": "settle s",
              "report_settling_time_s": "report: settle s", "overshoot_pct": "OS %",
              "report_overshoot_pct": "report: OS %", "gain_margin_db": "gain margin dB",
              "phase_margin_deg": "phase margin deg", "bandwidth_hz": "bandwidth Hz"}
SECTION_45_TEXT = [
    "Reading taken: the text's (tire change: Mu 90 kg, kt 170000 N/m, ct 900 N s/m, ks kept at",
    "18000 N/m). The table's ks = 1800 N/m makes the PI and PID loops unstable; those runs stop",
    "with a divergence message. Neither reading reproduces the report's §4.5 table",
    f"(report: {SECTION_45_REPORT})."]
REALISM_TEXT = [
    "Each option alone, then all together (all are off in the other runs): the actuator as the",
    "MathWorks example's lag 1/(s/60 + 1) with a 100 kN/s rate limit; sensors 2 steps late with",
    "seeded Gaussian noise (0.5 mm, 5 mm/s, 0.05 m/s^2); the controller at 200 Hz holding its force",
    "between updates (its LQR designed at 5 ms). Metrics are on the true state",
    "(/plant/true_joint_states). Plots: realism/."]

# The headline: the report's question, and our answer computed from the study's runs.
QUESTION = ("**The report's question.** Does an active suspension under P, PI or PID control ride better than the "
            "passive one, on a ramp-step-ramp, a sine and a step road? It concludes that “active suspension "
            "performs much better than conventional passive suspension” and that the PID “has the most "
            "controlled response with no percentage overshoot”.")
REPORT_FAMILY = ("p", "pi", "pid", "report_pid")  # its P, PI and PID, and its PID as it describes it (on x1 - x2)
COMFORT = "weighted_rms_body_accel_mps2"  # ISO 2631-1 Wk: what the report's "ride comfortability" would be


@dataclass
class StudyRun:
    group: str          # "study", a §4.5 parameter set, "realism" or "baja"
    road: str
    controller: str     # passive | passive 1500 N | p | pi | pid
    scenario: Scenario
    offline: bool = False  # on the offline loop in this process, not recorded (else the study's nodes)


def study_runs(duration: float) -> list[StudyRun]:
    runs = [StudyRun("study", r, c, Scenario(profile=r, controller=c, duration=duration))
            for r in ROADS for c in CONTROLLERS]
    runs.append(StudyRun("study", "step", "passive 1500 N",
                         Scenario(profile="step", controller="passive", duration=duration,
                                  sets={"constant_force": 1500.0}, label="step-passive-1500N")))
    for index, (group, sets) in enumerate(SECTION_45.items()):
        if not sets:
            continue  # the old parameters are the study's ramp-step-ramp runs
        for c in REPORT_CONTROLLERS:
            # 20 s at least: the slowest unstable loop (PID, ks 1800) needs half of that to reach the divergence limit.
            runs.append(StudyRun(group, "ramp-step-ramp", c,
                                 Scenario(profile="ramp-step-ramp", controller=c, duration=max(duration, 20.0),
                                          sets=sets,
                                          label=f"section45-{index}-{c}")))
    for index, (setting, sets) in enumerate(REALISM.items()):
        runs.append(StudyRun("realism", REALISM_ROAD, setting,
                             Scenario(profile=REALISM_ROAD, controller=REALISM_CONTROLLER, duration=duration,
                                      sets=sets, label=f"realism-{index}-{REALISM_CONTROLLER}")))
    runs += [StudyRun(study_baja.GROUP, road, c, scenario, offline=True)
             for road, c, scenario in study_baja.scenarios(CONTROLLERS)]
    return runs


# The offline runs' and their metrics' matrices are a few rows wide: more than one BLAS thread only makes the threads
# contend for the cores (on a loaded machine most of the section's time).
ONE_BLAS_THREAD = {"limits": 1, "user_api": "blas"}


def _recording(item: StudyRun, runs_dir: str) -> str:
    return os.path.join(runs_dir, f"{item.scenario.label}.mcap")


def _run_offline(item: StudyRun) -> tuple[RunResult, RunData]:
    """The run on the offline loop (the nodes' cores, no ROS), in this process and not recorded (writing each
    step's messages would cost most of its time)."""
    scenario = item.scenario
    sets = scenario.node_values()
    t = run_scenario_offline(scenario)
    data = RunData("", t, QuarterCarParameters.pick(sets), pick_road(scenario.profile, sets),
                   {"time_step": scenario.time_step})
    # The plant's rule, which would have stopped the run: body or wheel beyond divergence_limit from the road.
    limit = LoopSettings.pick(sets).divergence_limit
    beyond = max(np.max(np.abs(t.body_displacement_m - t.road_m)), np.max(np.abs(t.wheel_displacement_m - t.road_m)))
    if beyond > limit:
        return RunResult(scenario, "", -1, status=contract.DIVERGED,
                         message=f"{beyond:.3g} m from the road, beyond divergence_limit={limit} m"), data
    return RunResult(scenario, "", -1), data


def execute(runner, runs: list[StudyRun], runs_dir: str, progress=lambda items: items) -> list[tuple]:
    """Every run on `runner` (a Runner: separate node processes), one after another; an offline one in this
    process."""
    done = []
    for item in progress(runs):
        if item.offline:
            with threadpool_limits(**ONE_BLAS_THREAD):
                done.append((item, *_run_offline(item)))
            continue
        result = runner.run(item.scenario, _recording(item, runs_dir))
        done.append((item, result, load_run(result.output)))
    return done


def execute_pool(pool, runs: list[StudyRun], runs_dir: str, finished=lambda result: None) -> list[tuple]:
    """Every run on `pool` (a RunPool: composed runs on worker processes), several at a time;
    finished(result) as each one ends; the offline ones meanwhile in a thread of this process, which otherwise
    waits for the pool. The same list as execute(), in the same order."""
    pooled = [index for index, item in enumerate(runs) if not item.offline]
    lock = threading.Lock()  # finished() is called from both threads

    def report(result) -> None:
        with lock:
            finished(result)

    stop = threading.Event()  # the pool failed or was interrupted: no more offline runs

    def offline() -> dict:
        out = {}
        with threadpool_limits(**ONE_BLAS_THREAD):
            for index in (i for i, item in enumerate(runs) if item.offline and not stop.is_set()):
                out[index] = _run_offline(runs[index])
                report(out[index][0])
        return out

    with ThreadPoolExecutor(max_workers=1) as thread:
        alongside = thread.submit(offline)
        try:
            results = pool.run_all([(runs[i].scenario, _recording(runs[i], runs_dir)) for i in pooled],
                                   done=lambda _index, result: report(result))
        except BaseException:
            stop.set()
            raise
        done = {**dict(zip(pooled, ((result, load_run(result.output)) for result in results))), **alongside.result()}
    return [(item, *done[index]) for index, item in enumerate(runs)]


def run_row(item: StudyRun, result, data: RunData) -> dict:
    return {"group": item.group, "road": item.road, "controller": item.controller, "status": result.status,
            "message": result.message, **metrics_of(data), "recording": result.output}


def with_added_metrics(table: dict[str, str]) -> dict[str, str]:
    """A run table's columns and headers, and a column for each key of every other registered metric."""
    return {**table, **{key: key for key in added_metric_keys() if key not in table}}


def write_report(done: list[tuple], report_dir: str) -> str:
    with threadpool_limits(**ONE_BLAS_THREAD):
        rows = [run_row(item, result, data) for item, result, data in done]
    study_rows = [r for r in rows if r["group"] == "study"]
    loop_rows = report_comparison()
    run_columns, realism_columns = list(with_added_metrics(RUN_TABLE)), list(with_added_metrics(REALISM_TABLE))
    write_tables(study_rows, run_columns, report_dir, "summary")
    write_tables(loop_rows, list(LOOP_TABLE), report_dir, "loop")
    write_tables([r for r in rows if r["group"] in SECTION_45], ["group", *run_columns], report_dir,
                 "parameter_change")
    realism = realism_rows(rows)
    write_tables(realism, realism_columns, report_dir, "realism")
    baja = [r for r in rows if r["group"] == study_baja.GROUP]
    write_tables(baja, list(with_added_metrics(study_baja.TABLE)), report_dir, "baja")
    plots = write_plots(done, study_rows, report_dir)
    markdown = summary_markdown(rows, loop_rows, plots, report_dir, realism)
    with open(os.path.join(report_dir, "summary.md"), "w", encoding="utf-8") as stream:
        stream.write(markdown)
    with open(os.path.join(report_dir, "summary.html"), "w", encoding="utf-8") as stream:
        stream.write(html_page(markdown, report_dir))  # the same report as one page, its plots inside
    return text_table(study_rows, list(RUN_TABLE), list(RUN_TABLE.values()))


def write_plots(done: list[tuple], study_rows: list[dict], report_dir: str) -> dict[str, list[str]]:
    """{"headline" | road | "section 4.5" | "realism": its plots' paths}."""
    headline = [plot_change_bars(study_rows, COMFORT, [c for c in CONTROLLERS if c != "passive"], list(ROADS),
                                 os.path.join(report_dir, f"headline{suffix}.png"),
                                 "Weighted rms body acceleration (ISO 2631-1 Wk): change from passive",
                                 emphasis=REPORT_FAMILY, flag="wheel_lift_off", flag_label="the wheel leaves the road",
                                 narrow=bool(suffix)) for suffix in ("", ".narrow")]
    plots = {"headline": headline[:1]}  # the page shows headline.narrow.png on a phone
    for road in ROADS:
        plots[road] = plot_road(road, {item.controller: data for item, _, data in done
                                       if item.group == "study" and item.road == road}, report_dir)
    groups = {"old (Table 1)": {i.controller: d for i, _, d in done if i.group == "study"
                                and i.road == "ramp-step-ramp" and i.controller in REPORT_CONTROLLERS}}
    notes = {}
    for group in list(SECTION_45)[1:]:
        groups[group] = {i.controller: d for i, _, d in done if i.group == group}
        diverged = [f"{i.controller.upper()}: {r.message.split(', beyond')[0]}" for i, r, _ in done
                    if i.group == group and r.status == "diverged"]
        if diverged:
            notes[group] = "stopped, diverged:\n" + "\n".join(diverged)
    plots["section 4.5"] = [plot_parameter_study(groups, report_dir, notes)]
    ideal = {f"{REALISM_CONTROLLER}, ideal": d for i, _, d in done
             if i.group == "study" and i.road == REALISM_ROAD and i.controller == REALISM_CONTROLLER}
    realism_runs = {**ideal, **{f"{REALISM_CONTROLLER}, {i.controller}": d for i, _, d in done
                                if i.group == "realism"}}
    plots["realism"] = plot_road(REALISM_ROAD, realism_runs, os.path.join(report_dir, "realism"),
                                 reference=f"{REALISM_CONTROLLER}, ideal") if realism_runs else []
    jump = {i.controller: d for i, _, d in done if i.group == study_baja.GROUP and i.road == study_baja.JUMP}
    plots["baja"] = [plot_airborne(study_baja.JUMP, jump, report_dir)] if jump else []
    return plots


def realism_rows(rows: list[dict]) -> list[dict]:
    """The ideal study run of the realism controller first, then each option."""
    ideal = [{**r, "setting": "ideal (study run)"} for r in rows if r["group"] == "study"
             and r["road"] == REALISM_ROAD and r["controller"] == REALISM_CONTROLLER]
    return ideal + [{**r, "setting": r["controller"]} for r in rows if r["group"] == "realism"]


def summary_markdown(rows, loop_rows, plots, report_dir, realism=()) -> str:
    """The report: the headline (the report's question, our answer, one plot), then the plots, then the tables."""
    study = [r for r in rows if r["group"] == "study"]

    def image(path: str) -> str:
        return f"![{os.path.basename(path)}]({os.path.relpath(path, report_dir)})"

    lines = ["# quartercar: the report's study, re-run through the ROS 2 nodes", "",
             "Every run is a lockstep run of separate road, plant, controller and recorder processes (the Baja",
             "section's: the offline loop, the same cores, not recorded); its recording is in the `recording`",
             "column of summary.csv. Metric definitions: docs/metrics.md.", "",
             "## The report's question and our answer", "", QUESTION, "",
             "**Our answer**, read off the runs below:", "",
             *(f"- {sentence}" for sentence in headline_answer(study)), "",
             *map(image, plots["headline"]), "",
             "Bold: the report's controllers (its PID both on x1 and, as it describes it, on x1 − x2). "
             "The tables below have every metric.", "", "## Plots", ""]
    for road in ROADS:
        lines += [f"### The {road} road", "", *map(image, plots[road]), ""]
    lines += ["### §4.5 parameter change (ramp-step-ramp road)", "", *SECTION_45_TEXT, "",
              *map(image, plots["section 4.5"]), "",
              f"### Hardware realism ({REALISM_CONTROLLER.upper()} on the {REALISM_ROAD} road)", "", *REALISM_TEXT, "",
              *map(image, plots["realism"]), "",
              *study_baja.plots_markdown(list(map(image, plots["baja"])),
                                         [r for r in rows if r["group"] == study_baja.GROUP])]
    return "\n".join(lines + table_markdown(rows, study, loop_rows, realism)) + "\n"


def table_markdown(rows, study, loop_rows, realism) -> list[str]:
    lines = ["## Tables", "",
             "Every metric of every run, its steps and wall time are in summary.csv and summary.json.", ""]
    for road in ROADS:
        on_road = [r for r in study if r["road"] == road]
        lines += [f"### The {road} road (Table 1 plant)", ""]
        for caption, columns in PAGE_TABLES.items():
            shown = [c for c in columns if c in ("controller", "status") or any(r.get(c) is not None for r in on_road)]
            lines += [f"**{caption}**", "", markdown_table(on_road, shown, [PAGE_HEADERS[c] for c in shown]), ""]
    return lines + [
        "### Loop characteristics vs the report's tables", "",
        "The report's rise/settling/overshoot are PID Tuner readouts of T = CG/(1+CG), not road",
        "responses, which is why they repeat across roads. Its own loop has +F on both masses and",
        "G = (X1 - X2)/F (`report`); ours is the physical plant with G = X1/F (`physical`).", "",
        markdown_table(loop_rows, list(LOOP_TABLE), list(LOOP_TABLE.values())), "",
        "### §4.5 parameter change (ramp-step-ramp road)", "",
        markdown_table([r for r in rows if r["group"] in SECTION_45],
                       ["group", "controller", "status", "rise_time_s", "settling_time_s", "overshoot_pct",
                        "peak_body_displacement_m", "steps"],
                       ["parameters", "controller", "status", "rise s", "settle s", "OS %", "peak x1 m", "steps"]), "",
        f"### Hardware realism ({REALISM_CONTROLLER.upper()} on the {REALISM_ROAD} road)", "",
        markdown_table(list(realism), list(REALISM_TABLE), list(REALISM_TABLE.values())), "",
        *study_baja.tables_markdown([r for r in rows if r["group"] == study_baja.GROUP])]


def headline_answer(study_rows: list[dict]) -> list[str]:
    """Our answer to the report's question, in sentences whose every figure and verdict is read off the runs:
    the PID's overshoot on the step, the comfort of the report's controllers against passive, the smoothest
    ride and whether its wheel stays on the road. A sentence whose runs are missing is left out."""
    cell = {(r["road"], r["controller"]): r for r in study_rows}
    changes = {road: percent_changes(study_rows, COMFORT, road) for road in ROADS}
    sentences = [_overshoot_sentence(cell), _family_sentence(changes), *_smoothest_sentences(cell, changes)]
    return [s for s in sentences if s]


PROSE_NAMES = {"p": "P", "pi": "PI", "pid": "PID", "report_pid": "the report's PID on x1 − x2", "lqr": "LQR"}


def _prose(name: str) -> str:
    return PROSE_NAMES.get(name, name)


def _overshoot_sentence(cell: dict) -> str:
    passive, pid = cell.get(("step", "passive"), {}), cell.get(("step", "pid"), {})
    before, after, force = passive.get("overshoot_pct"), pid.get("overshoot_pct"), pid.get("rms_force_n")
    if None in (before, after, force):
        return ""
    verb = "cuts" if after < before else "raises" if after > before else "keeps"
    return (f"On the step road the PID {verb} the body's overshoot from {_unsigned(before)} % (passive) to "
            f"{_unsigned(after)} %, with {force:.0f} N rms of actuator force.")


def _family_sentence(changes: dict) -> str:
    family = [(change, road, name) for road in ROADS for name, change in changes[road].items()
              if name in REPORT_FAMILY]
    if not family:
        return ""
    (low, low_road, low_name), (high, high_road, high_name) = min(family), max(family)
    if high < 0:
        lead, verdict = "ride better", "smoother on every road"
    elif low > 0:
        lead, verdict = "ride worse", "rougher on every road"
    else:
        lead, verdict = "do not ride better", "smoother on some roads and rougher on others"
    return (f"{'And' if high < 0 else 'But'} the report's controllers {lead}: against passive, its P, PI and PID "
            f"(on x1, and its PID on x1 − x2) change the weighted rms body acceleration (ISO 2631-1 Wk, what a "
            f"passenger feels) by {_signed(low)} ({_prose(low_name)} on the {low_road} road) to {_signed(high)} "
            f"({_prose(high_name)} on the {high_road} road): {verdict}.")


def _smoothest_sentences(cell: dict, changes: dict) -> list[str]:
    changes = {road: {n: c for n, c in by_name.items() if n != "passive"} for road, by_name in changes.items()}
    best = {road: min(changes[road], key=changes[road].get) for road in ROADS if changes[road]}
    if len(best) < len(ROADS):
        return []
    if len(set(best.values())) == 1:
        name = best[ROADS[0]]
        text = (f"The smoothest ride on all three roads is the {_prose(name)}'s "
                f"({_listed([_signed(changes[r][name]) for r in ROADS])} on the {_listed(ROADS)} roads)")
    else:
        text = "The smoothest rides are " + _listed([f"the {_prose(n)}'s on the {r} road ({_signed(changes[r][n])})"
                                                     for r, n in best.items()])
    static = QuarterCarParameters().static_tire_load_n  # the study's runs are on the Table 1 plant
    lifted = [(r, n) for r, n in best.items() if cell[(r, n)].get("wheel_lift_off")]
    text += "".join(f"; but on the {r} road the {_prose(n)}'s wheel leaves the road (its tyre unloads by "
                    f"{cell[(r, n)]['peak_tire_unloading_n']:.0f} N, more than the {static:.0f} N static load)"
                    for r, n in lifted) + "."
    grounded = [n for n in changes[ROADS[0]] if all(n in changes[r] for r in ROADS)
                and not any(cell[(r, n)].get("wheel_lift_off") for r in ROADS)]
    if not (lifted and grounded):
        return [text]
    pick = min(grounded, key=lambda n: sum(changes[r][n] for r in ROADS))
    step = cell.get(("step", pick), {})
    known = step.get("overshoot_pct") is not None and step.get("rms_force_n") is not None
    extra = (f", with {_unsigned(step['overshoot_pct'])} % overshoot and {step['rms_force_n']:.0f} N rms of force "
             f"on the step road") if known else ""
    return [text, f"Of the controllers whose wheel stays on the road, {_prose(pick)} rides smoothest: "
                  f"{_listed([_signed(changes[r][pick]) for r in ROADS])} on the three roads{extra}."]


def _signed(percent: float) -> str:
    return f"{percent:+.0f} %".replace("-", "−")


def _unsigned(percent: float) -> str:
    return f"{round(percent, 1) + 0.0:.1f}".replace("-", "−")  # + 0.0: no "-0.0" for a zero overshoot


def _listed(items) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]
