"""A long realtime run beside CPU hogs: every span the plant applied 0 N is counted, and none is silent.

`quartercar simulate --mode realtime --profile sine --controller pid` runs as a user runs it, next to `hogs`
processes that spin (`while True: pass`). Under that load the controller can miss the watchdog; the plant must
then fall back, take it back once it answers again, and count each span (`fallback` events, `fallback_spans`,
`fallback_time_s`), and simulate must exit 3 with one line if the spans exceed `max_fallback_pct`. The recording
is checked independently: every stretch of 0 N force at least a watchdog long lies inside a counted span, and the
controller drives at the end.

  python -m bench.fallback [--duration 600] [--hogs 1]     prints one JSON line
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

WATCHDOG_STEPS = 20  # watchdog_timeout (20 ms) at 1 ms: a shorter 0 N stretch is a force that crossed zero
TAIL_SHARE = 0.1     # the controller must drive over the run's last tenth
TAKE_OVER_STEPS = 5  # taken back, a PID that tracked 0 N on standby answers 0 N until it sees its own force applied


def zero_stretches(force: np.ndarray, min_steps: int) -> list[tuple[int, int]]:
    """(start, end) of each stretch of exactly 0 N at least min_steps long, end excluded."""
    zero = np.concatenate(([False], force == 0.0, [False]))
    edges = np.flatnonzero(np.diff(zero.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_steps]


def silent_stretches(force: np.ndarray, spans: list[tuple[int, int]], min_steps: int = WATCHDOG_STEPS) -> list:
    """The 0 N stretches no fallback span covers: a passive run nobody was told of. The first stretch before the
    controller's first answer (0 N until it answers) is not one."""
    first = int(np.flatnonzero(force != 0.0)[0]) if np.any(force != 0.0) else force.size
    return [(a, b) for a, b in zero_stretches(force, min_steps)
            if a >= first and not any(start <= a and b <= end + TAKE_OVER_STEPS for start, end in spans)]


def check(run: dict) -> dict:
    """The recording's verdicts: spans against the force, and how the run ended."""
    from quartercar_analysis.recording_metrics import load_run

    recording = load_run(run["recording"])
    force = recording.trajectory.force_n
    spans = [(e["start_step"], e["step"]) for e in recording.events if e.get("event") == "fallback"]
    tail = force[int(force.size * (1 - TAIL_SHARE)):]
    return {"spans": spans, "silent_stretches": silent_stretches(force, spans),
            "tail_rms_force_n": float(np.sqrt(np.mean(tail ** 2))) if tail.size else None}


def measure(duration: float, hogs: int, out_dir: str) -> dict:
    output = os.path.join(out_dir, "fallback.mcap")
    if os.path.exists(output):
        os.remove(output)
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(hogs)]
    try:
        t = time.monotonic()
        done = subprocess.run(["quartercar", "simulate", "--mode", "realtime", "--profile", "sine", "--controller",
                               "pid", "--duration", f"{duration:g}", "--output", output, "--json"],
                              capture_output=True, text=True, timeout=duration * 3 + 300)
        wall_s = time.monotonic() - t
    finally:
        for spinner in spinners:
            spinner.kill()
            spinner.wait()
    errors = [line for line in done.stderr.splitlines() if line.startswith("quartercar: error")]
    try:
        metrics = json.loads(done.stdout)
    except ValueError:
        return {"error": (errors or done.stderr.strip().splitlines() or ["no output"])[-1], "code": done.returncode}
    out = {"duration_s": duration, "hogs": hogs, "code": done.returncode, "errors": errors, "wall_s": wall_s,
           "recording": output, **{k: metrics.get(k) for k in (
               "status", "message", "fallback_spans", "fallback_time_s", "controller_timeouts", "road_stale_spans",
               "road_stale_time_s", "late_steps_pct", "steps", "rms_force_n")}}
    out.update(check(out))
    return out


def verdicts(result: dict) -> list[tuple[str, object, bool | None]]:
    """(what, measured, pass) rows for the bench table."""
    what = f"fallback: realtime {result.get('duration_s', 0):g} s beside {result.get('hogs', 0)} CPU hog(s)"
    if result.get("error"):
        return [(f"{what}: run completed", result["error"][:100], False)]
    degraded = result["status"] == "degraded"
    # Not degraded: 0, or 4 for a recording that lacks messages (said in its own line, as loud).
    loud = result["code"] == 3 and len(result["errors"]) == 1 if degraded else result["code"] in (0, 4)
    return [
        (f"{what}: fallback spans / s at 0 N (report)",
         f"{result['fallback_spans']} / {result['fallback_time_s']:.3f}", None),
        (f"{what}: every 0 N stretch >= 20 ms is a counted span", f"{len(result['silent_stretches'])} silent",
         not result["silent_stretches"]),
        (f"{what}: the controller drives at the end (rms force, last 10 %, N)", result["tail_rms_force_n"] or 0.0,
         bool(result["tail_rms_force_n"])),
        (f"{what}: exit 3 with one line if degraded", f"exit {result['code']}, {result['status']}", loud),
    ]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.fallback", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=600.0, help="s of realtime (default 600)")
    parser.add_argument("--hogs", type=int, default=1, help="spinning processes beside the run (default 1)")
    parser.add_argument("--out-dir", default=os.path.join("runs", "bench"))
    args = parser.parse_args(argv)
    os.makedirs(args.out_dir, exist_ok=True)
    result = measure(args.duration, args.hogs, args.out_dir)
    for what, measured, ok in verdicts(result):
        print(f"{what}: {measured}" + ("" if ok is None else f" [{'pass' if ok else 'FAIL'}]"), file=sys.stderr)
    print(json.dumps({k: v for k, v in result.items() if k != "spans"}, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
