"""quartercar metrics RUN.mcap: the run's metrics from the file alone."""
from __future__ import annotations

import json
import os
import sys

from quartercar_recording.reader import file_size
from quartercar_scenario.tables import metric_lines, summary_lines


def add_arguments(parser) -> None:
    parser.add_argument("recording", help="an MCAP file written by quartercar simulate or the recorder")
    parser.add_argument("--json", action="store_true", help="print every metric as JSON")
    parser.add_argument("--all", action="store_true", help="print every metric (default: the headline figures and "
                                                           "any unhealthy one)")
    parser.add_argument("--plot", metavar="DIR", help="half or full car: write body-motion and corner plots to DIR")


def run(args) -> int:
    file_size(args.recording)  # a missing or empty file is said before the slow import of the analysis
    from quartercar_analysis.recording_metrics import load_run, metrics_of
    data = load_run(args.recording)
    metrics = metrics_of(data)
    if args.plot:
        if data.vehicle is None:
            raise ValueError(f"{args.recording}: --plot is for half and full car runs (this is a quarter car)")
        from quartercar_analysis.vehicle_report import plot_body_motion, plot_corners
        stem = os.path.splitext(os.path.basename(args.recording))[0]
        for path in (plot_body_motion(data.vehicle, args.plot, stem), plot_corners(data.vehicle, args.plot, stem)):
            print(f"plot: {path}", file=sys.stderr)
    for warning in data.warnings:
        print(f"quartercar: warning: {warning}", file=sys.stderr)
    if args.json:
        print(json.dumps(metrics, indent=2))
    else:
        print("\n".join((metric_lines if args.all else summary_lines)(metrics)))
    return 0
