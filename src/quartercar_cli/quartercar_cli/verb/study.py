"""quartercar study: the report's study, roads x controllers, as real node runs.

Roads {ramp-step-ramp, sine, step} x controllers {passive, P, PI, PID} with the
report's gains, plus passive with the report's constant 1500 N on the step.
"""
from __future__ import annotations

import json
import os

from tqdm import tqdm

from quartercar_analysis.recording_metrics import recording_metrics
from quartercar_cli.api.runner import Runner
from quartercar_cli.api.scenario import Scenario
from quartercar_cli.api.tables import markdown_table, text_table

ROADS = ("ramp-step-ramp", "sine", "step")
CONTROLLERS = ("passive", "p", "pi", "pid")
COLUMNS = ["road", "controller", "rise_time_s", "settling_time_s", "overshoot_pct", "steady_state_error_m",
           "steady_amplitude_ratio", "peak_body_displacement_m", "rms_body_accel_mps2",
           "max_suspension_travel_m", "max_dynamic_tire_force_n", "rms_force_n", "steps", "wall_time_s"]
HEADERS = ["road", "controller", "rise s", "settle s", "OS %", "ss err m", "ampl x1/x3", "peak x1 m",
           "rms acc m/s2", "travel m", "tire F N", "rms F N", "steps", "wall s"]


def study_scenarios(duration: float) -> list[Scenario]:
    runs = [Scenario(profile=r, controller=c, duration=duration) for r in ROADS for c in CONTROLLERS]
    runs.append(Scenario(profile="step", controller="passive", duration=duration,
                         sets={"constant_force": 1500.0}, label="step-passive-1500N"))
    return runs


def add_arguments(parser) -> None:
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run (default: 10)")
    parser.add_argument("--runs-dir", default="runs/study", help="where the recordings go")
    parser.add_argument("--report-dir", default="report", help="where summary.{md,csv,json} go")


def run(args) -> int:
    scenarios = study_scenarios(args.duration)
    runner = Runner(log=tqdm.write)
    rows = []
    try:
        for scenario in tqdm(scenarios, desc="study", unit="run"):
            output = os.path.join(args.runs_dir, f"{scenario.label}.mcap")
            result = runner.run(scenario, output)
            metrics = recording_metrics(result.output)
            label = "passive 1500 N" if scenario.sets.get("constant_force") else scenario.controller
            rows.append({"road": scenario.profile, "controller": label, **metrics,
                         "status": result.status, "recording": result.output})
    finally:
        runner.close()
    print(text_table(rows, COLUMNS, HEADERS))
    os.makedirs(args.report_dir, exist_ok=True)
    with open(os.path.join(args.report_dir, "summary.json"), "w", encoding="utf-8") as stream:
        json.dump(rows, stream, indent=2)
    with open(os.path.join(args.report_dir, "summary.md"), "w", encoding="utf-8") as stream:
        stream.write("# quartercar study\n\n" + markdown_table(rows, COLUMNS, HEADERS) + "\n")
    print(f"\nwrote {args.report_dir}/summary.md and summary.json; recordings in {args.runs_dir}/")
    return 0
