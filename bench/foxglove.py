"""What a live Foxglove view costs the loop: the same lockstep run with and without --foxglove, interleaved.

With --foxglove, one client (quartercar_foxglove.probe, over `websockets`, in this process) connects as soon as
the bridge listens and subscribes, as they are advertised, either to the channels of the shipped layout
(docs/foxglove-layout.json: the states, the road, the force, the URDF and /tf) or to every channel, reading every
frame until the run ends. The runs alternate plain, layout, every channel, plain... (the machine's speed drifts
from one minute to the next) and the ratios of the medians to the plain run's are the figures.

Run: python -m bench.foxglove [--pairs 3] [--duration 10]; prints one line per run and a JSON summary.
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


LAYOUT_TOPICS = frozenset({"/plant/joint_states", "/plant/road", "/actuator/force", "/robot_description", "/tf"})
VARIANTS = {"plain": None, "layout": LAYOUT_TOPICS, "every_channel": frozenset()}  # frozenset(): every channel


class Watcher(threading.Thread):
    """A Foxglove client subscribed to the advertised channels of `wanted` (empty: every one), counting the
    message frames it gets."""

    def __init__(self, url: str, wanted: frozenset = frozenset()):
        super().__init__(daemon=True)
        self.url, self.frames, self.topics, self.stop = url, 0, set(), threading.Event()
        self.wanted = wanted

    def run(self) -> None:
        from quartercar_foxglove.probe import MESSAGE_DATA, Probe

        deadline = time.monotonic() + 60
        while not self.stop.is_set():
            try:
                probe = Probe(self.url)
                break
            except OSError:
                if time.monotonic() > deadline:
                    return
                time.sleep(0.05)
        else:
            return
        try:
            while not self.stop.is_set():
                try:
                    raw = probe.ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                if isinstance(raw, bytes):
                    self.frames += raw[0] == MESSAGE_DATA
                    continue
                msg = json.loads(raw)
                if msg.get("op") == "advertise":
                    for channel in msg["channels"]:
                        probe.channels[channel["topic"]] = channel
                    new = [c["topic"] for c in msg["channels"] if c["topic"] not in self.topics
                           and (not self.wanted or c["topic"] in self.wanted)]
                    self.topics.update(new)
                    if new:
                        probe.subscribe(*new)
        except Exception:  # the server went away with the run
            pass
        finally:
            probe.close()


def simulate(duration: float, output: str, wanted: frozenset | None) -> dict:
    """One lockstep run (quartercar simulate --json): its wall times, and what a watcher got when served."""
    command = ["quartercar", "simulate", "--profile", "sine", "--controller", "pid", "--duration", f"{duration:g}",
               "--json", "--overwrite", "--output", output]
    watcher = None
    if wanted is not None:
        port = _free_port()
        command += ["--foxglove", str(port)]
        watcher = Watcher(f"ws://127.0.0.1:{port}", wanted)
        watcher.start()
    started = time.monotonic()
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    wall = time.monotonic() - started
    if watcher is not None:
        watcher.stop.set()
        watcher.join(5)
    if done.returncode != 0:
        return {"error": (done.stderr.strip().splitlines() or ["no output"])[-1]}
    metrics = json.loads(done.stdout)
    out = {"process_wall_s": wall, "loop_wall_s": metrics["wall_time_s"], "steps_per_s": metrics.get("steps_per_s")}
    if watcher is not None:
        out.update(frames=watcher.frames, channels=len(watcher.topics))
    return out


def measure(pairs: int, duration: float, out_dir: str | None = None) -> dict:
    out_dir = out_dir or tempfile.mkdtemp(prefix="bench-foxglove-")
    runs = {name: [] for name in VARIANTS}
    for i in range(pairs):
        for name, wanted in VARIANTS.items():
            run = simulate(duration, os.path.join(out_dir, f"foxglove-{name}.mcap"), wanted)
            print(f"  pair {i + 1}/{pairs} {name}: {json.dumps(run)}", file=sys.stderr, flush=True)
            runs[name].append(run)

    def median(name, key):
        values = [r[key] for r in runs[name] if r.get(key) is not None]
        return statistics.median(values) if values else None

    result = {"pairs": pairs, "duration_s": duration, "runs": runs}
    for key in ("loop_wall_s", "process_wall_s"):
        plain = median("plain", key)
        result[key] = {"plain": plain}
        for name in list(VARIANTS)[1:]:
            served = median(name, key)
            result[key][name] = served
            result[key][f"{name}_ratio"] = served / plain if plain and served else None
    result["frames_median"] = {name: median(name, "frames") for name in list(VARIANTS)[1:]}
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.foxglove", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    args = parser.parse_args(argv)
    print(json.dumps(measure(args.pairs, args.duration)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
