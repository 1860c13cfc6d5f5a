"""Composed lockstep runs: src's own composition (quartercar_scenario.container) in this process.

Plant, road and PID (and optionally the recorder) share one process, one
EventsExecutor and the in-process bus for the loop topics, exactly as
`quartercar simulate --composed` runs them, minus the orchestrator.

Run: python -m bench.composed --duration 10 [--recorder OUT.mcap] [--profile-out FILE.prof]
Prints one JSON line: the plant's summary plus the recorder's counts.
"""
from __future__ import annotations

import argparse
import json
import sys
import time


def composition(duration: float, time_step: float, recorder: str | None) -> list[dict]:
    from quartercar_scenario.scenario import NodeSpec, Scenario

    specs = Scenario(profile="step", controller="pid", duration=duration, time_step=time_step).nodes(
        lockstep_peers=2 if recorder else 1)
    for spec in specs:
        if spec.name == "plant":
            spec.parameters.update(autostart=True)
    if recorder:
        specs.insert(0, NodeSpec("quartercar_recording", "recorder_node", "recorder", {"output": recorder}))
    return [{"package": s.package, "executable": s.executable, "name": s.name, "ros_args": s.ros_args()}
            for s in specs]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.composed")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--time-step", type=float, default=1e-3)
    parser.add_argument("--recorder", default="", help="also compose the recorder node, writing this .mcap")
    parser.add_argument("--profile-out", default="", help="cProfile the run into this file")
    args = parser.parse_args(argv)

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from quartercar_scenario.container import compose

    rclpy.init(args=["bench_composed"], signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    try:
        plant, recorder, nodes = compose(composition(args.duration, args.time_step, args.recorder or None))
        summary = {}
        original_event = plant.event

        def capture(name, **fields):
            if name == "finished":
                summary.update(fields)
            original_event(name, **fields)
        plant.event = capture
        t0 = time.monotonic()
        if args.profile_out:
            import cProfile
            cProfile.runctx("plant.run()", globals(), {"plant": plant}, args.profile_out)
        else:
            plant.run()
        out = {"composed": True, "recorder": bool(recorder), **summary, "process_wall_s": time.monotonic() - t0}
        if recorder is not None:
            recorder.finish()
            out["recorder_counts"] = dict(recorder.writer.message_counts)
        print(json.dumps(out), flush=True)
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
