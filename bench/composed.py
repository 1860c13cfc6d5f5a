"""Bench-only prototype of a composed lockstep run: plant, road and PID (and optionally
the recorder) as the project's own node classes in ONE process and ONE executor.

src has no composed mode yet; this shows what one would give. The plant's own
loop (PlantNode.run -> _run_lockstep) drives everything: it spins
`plant.executor_`, to which the road and controller nodes are added, so every
callback of every node runs on that executor. Messages still go through
rclpy publish/take (Fast DDS intra-process delivery inside one participant).

Run: python -m bench.composed --duration 10 [--executor events|single] [--recorder OUT.mcap]
Prints one JSON line: the plant's summary plus the recorder's counts.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import yaml


def params_file(duration: float, time_step: float, recorder: str | None) -> str:
    from quartercar_cli.api.scenario import preset_gains  # noqa: PLC0415

    content = {
        "/plant": {"ros__parameters": {"mode": "lockstep", "time_step": time_step, "duration": duration,
                                       "autostart": True, "startup_timeout": 30.0,
                                       "min_state_subscribers": 2 if recorder else 1}},
        "/road": {"ros__parameters": {"use_sim_time": True, "profile": "step", "mode": "lockstep",
                                      "time_step": time_step}},
        "/pid_controller": {"ros__parameters": {"use_sim_time": True, "time_step": time_step,
                                                **preset_gains("pid")}},
    }
    if recorder:
        content["/recorder"] = {"ros__parameters": {"use_sim_time": True, "output": recorder}}
    handle, path = tempfile.mkstemp(suffix=".yaml", prefix="bench_composed_")
    with os.fdopen(handle, "w") as stream:
        yaml.safe_dump(content, stream)
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.composed")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--time-step", type=float, default=1e-3)
    parser.add_argument("--executor", choices=("events", "single"), default="events")
    parser.add_argument("--recorder", default="", help="also compose the recorder node, writing this .mcap")
    args = parser.parse_args(argv)

    import rclpy  # noqa: PLC0415
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415

    from quartercar_controller.pid_node import PidNode  # noqa: PLC0415
    from quartercar_plant.plant_node import PlantNode  # noqa: PLC0415
    from road_profile.road_node import RoadNode  # noqa: PLC0415

    path = params_file(args.duration, args.time_step, args.recorder or None)
    rclpy.init(args=["bench_composed", "--ros-args", "--params-file", path],
               signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    try:
        plant = PlantNode()
        nodes.append(plant)
        if args.executor == "single":
            plant.executor_.remove_node(plant)
            plant.executor_.shutdown()
            plant.executor_ = SingleThreadedExecutor()
            plant.executor_.add_node(plant)
        original_event = plant.event

        def capture(name, **fields):
            if name == "finished":
                plant._bench_summary = fields
            original_event(name, **fields)
        plant.event = capture
        road, controller = RoadNode(), PidNode()
        nodes += [road, controller]
        recorder = None
        if args.recorder:
            from quartercar_recording.recorder_node import RecorderNode  # noqa: PLC0415
            recorder = RecorderNode()
            nodes.append(recorder)
        for node in nodes[1:]:
            plant.executor_.add_node(node)
        t0 = time.monotonic()
        plant.run()
        out = {"composed": True, "executor": args.executor, **_finished(plant)}
        out["process_wall_s"] = time.monotonic() - t0
        if recorder is not None:
            deadline = time.monotonic() + 10
            steps = out.get("steps", 0)
            while recorder.writer.message_counts.get("/plant/joint_states", 0) < steps \
                    and time.monotonic() < deadline:
                plant.executor_.spin_once(timeout_sec=0.05)
            recorder.finish()
            out["recorder_counts"] = dict(recorder.writer.message_counts)
        print(json.dumps(out), flush=True)
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        os.unlink(path)
    return 0


def _finished(plant) -> dict:
    """The plant publishes its summary as a 'finished' event; take it back from the stats it logged."""
    return dict(plant._bench_summary) if hasattr(plant, "_bench_summary") else {}


if __name__ == "__main__":
    sys.exit(main())
