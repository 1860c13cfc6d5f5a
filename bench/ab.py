"""A/B throughput of two source trees: lockstep and composed runs of each, interleaved.

Each run is `quartercar simulate --json` started from the tree's own overlay (DIR/ros2_ws/install,
built beforehand with `make build`), so the figures compare the code and nothing else. The runs
alternate A, B, A, B... because the machine's speed drifts by tens of percent from one minute to
the next: only a ratio measured side by side means something.

Both trees run the same scenario, so their recordings must hold the same messages: each pair's two
recordings are compared message by message (the bytes of every message on every topic but /plant/events,
whose timings differ), which checks that a change left the loop's behaviour alone.

Run: python -m bench.ab --other DIR [--pairs 5] [--duration 10] [--engines processes,composed]
Prints one line per run and a JSON summary (medians, ratio this/other, and identical recordings per engine).
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile

from mcap.reader import make_reader

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENGINES = {"processes": [], "composed": ["--composed"]}


def simulate(tree: str, engine: str, duration: float, output: str) -> float | None:
    """steps_per_s of one run from `tree`'s overlay (None if it failed)."""
    venv_bin = os.path.join(tree, ".venv", "bin")
    if not os.path.isdir(venv_bin):
        venv_bin = os.path.dirname(sys.executable)
    command = ["quartercar", "simulate", "--profile", "sine", "--controller", "pid", "--duration", f"{duration:g}",
               "--json", "--output", output, "--overwrite", *ENGINES[engine]]
    script = f". {shlex.quote(os.path.join(tree, 'ros2_ws', 'install', 'setup.sh'))} && exec {shlex.join(command)}"
    environ = {**os.environ, "PATH": venv_bin + os.pathsep + os.environ.get("PATH", "")}
    environ.pop("AMENT_PREFIX_PATH", None)  # the tree's setup.sh sets its own overlay
    environ.pop("PYTHONPATH", None)
    done = subprocess.run(["sh", "-c", script], env=environ, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        print(f"  {tree} {engine}: exit {done.returncode}: {done.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
        return None
    return json.loads(done.stdout)["steps_per_s"]


def messages(path: str) -> dict[str, list[bytes]]:
    """Every message's bytes, by topic, in log order (/plant/events left out: it carries wall-clock timings)."""
    out: dict[str, list[bytes]] = {}
    with open(path, "rb") as stream:
        for _schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            if channel.topic != "/plant/events":
                out.setdefault(channel.topic, []).append(bytes(message.data))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.ab", description=__doc__.splitlines()[0])
    parser.add_argument("--other", required=True, help="the other tree (a checkout with a built ros2_ws)")
    parser.add_argument("--pairs", type=int, default=5)
    parser.add_argument("--duration", type=float, default=10.0, help="s of sim time per run")
    parser.add_argument("--engines", default="processes,composed")
    args = parser.parse_args(argv)
    engines = [e for e in args.engines.split(",") if e]
    trees = {"this": ROOT, "other": os.path.abspath(args.other)}
    rates = {(name, engine): [] for name in trees for engine in engines}
    identical = {engine: [] for engine in engines}
    with tempfile.TemporaryDirectory() as scratch:
        for i in range(args.pairs):
            for engine in engines:
                outputs = {name: os.path.join(scratch, f"{name}-{engine}.mcap") for name in trees}
                for name, tree in (trees.items() if i % 2 == 0 else reversed(trees.items())):
                    rate = simulate(tree, engine, args.duration, outputs[name])
                    rates[name, engine].append(rate)
                    print(f"pair {i + 1}/{args.pairs} {engine:9s} {name:5s} {rate or 0:10,.0f} steps/s", flush=True)
                if all(rates[name, engine][-1] is not None for name in trees):
                    identical[engine].append(messages(outputs["this"]) == messages(outputs["other"]))
    summary = {"this": trees["this"], "other": trees["other"], "pairs": args.pairs, "duration_s": args.duration}
    for engine in engines:
        medians = {}
        for name in trees:
            done = [r for r in rates[name, engine] if r is not None]
            medians[name] = statistics.median(done) if done else None
        ratio = medians["this"] / medians["other"] if medians["this"] and medians["other"] else None
        summary[engine] = {"this_steps_per_s": medians["this"], "other_steps_per_s": medians["other"],
                           "ratio": ratio, "identical_recordings": identical[engine],
                           "runs": {name: rates[name, engine] for name in trees}}
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
