"""Realtime as a user gets it, repeated: every layout of `quartercar simulate --mode realtime`, next to the
machine's own floor for the same scheduling, measured in the same rounds.

Each round runs, for each scheduling, the bare 1 kHz deadline loop (bench.deadline_floor), and then one
realtime run (sine road, PID) per layout that uses it:

- normal: `--rt-priority 0` (SCHED_OTHER, every node but the plant at nice 10, the recorder's receive threads
  excepted); floor: SCHED_OTHER;
- default: no option (SCHED_FIFO 60 where permitted, the recorder 55); floor: SCHED_FIFO 60;
- default + 1 hog: the same next to one CPU-bound SCHED_OTHER process; floor: SCHED_FIFO 60 + 1 hog;
- composed: `--engine composed` (one process, SCHED_FIFO 60 where permitted); floor: SCHED_FIFO 60.

Per run: the plant's late steps (> 1 ms), p99 step-start jitter and controller latency, controller timeouts,
the recording's p99 of log_time - header.stamp on /plant/joint_states, CPU in cores, and over the run the
machine's CPU pressure (/proc/pressure/cpu "some") and steal time (the hypervisor kept a vCPU).

    python -m bench.realtime [--runs 10] [--duration 30] [--layouts normal,default,hog,composed]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

import numpy as np

from bench.runs import project_run
from quartercar_recording.reader import read_recording

LAYOUTS = {  # name: (label, Runner rt_priority, composed, hogs, floor)
    "normal": ("--rt-priority 0 (SCHED_OTHER, peers at nice 10)", 0, False, 0, "other"),
    "default": ("default (SCHED_FIFO 60 where permitted)", None, False, 0, "fifo"),
    "hog": ("default, 1 CPU hog beside", None, False, 1, "fifo_hog"),
    "composed": ("--engine composed (default scheduling)", None, True, 0, "fifo"),
}
FLOORS = {"other": ("SCHED_OTHER", []), "fifo": ("SCHED_FIFO 60", ["--fifo", "60"]),
          "fifo_hog": ("SCHED_FIFO 60 + 1 hog", ["--fifo", "60", "--hogs", "1"])}
FLOOR_SECONDS = 10.0
HOG = [sys.executable, "-c", "while True: pass"]


def layouts_for(normal_only: bool = False) -> list[str]:
    return ["normal"] if normal_only else list(LAYOUTS)


def log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def floor(key: str, seconds: float = FLOOR_SECONDS) -> dict:
    done = subprocess.run([sys.executable, "-m", "bench.deadline_floor", "--seconds", str(seconds), *FLOORS[key][1]],
                          capture_output=True, text=True, timeout=seconds + 60)
    try:
        return json.loads(done.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        return {"error": (done.stderr or done.stdout).strip()[-200:]}


def stamp_to_log_p99_us(path: str) -> float | None:
    """p99 of log_time - header.stamp of /plant/joint_states: how long after its deadline a state was recorded."""
    try:
        states = read_recording(path).topics["/plant/joint_states"]
    except (OSError, KeyError, ValueError):
        return None
    stamp_ns = np.round(np.asarray(states["stamp_s"]) * 1e9)
    return float(np.percentile((np.asarray(states["log_time_ns"], dtype=np.float64) - stamp_ns) / 1e3, 99))


def one_run(layout: str, duration: float, output: str) -> dict:
    _, rt_priority, composed, hogs, _ = LAYOUTS[layout]
    hog_processes = [subprocess.Popen(HOG) for _ in range(hogs)]
    try:
        run = project_run("realtime", duration, output, rt_priority=rt_priority, composed=composed, profile="sine")
    finally:
        for hog in hog_processes:
            hog.kill()
            hog.wait()
    summary = run.get("summary", {})
    cpu = [usage["cpu_pct"] for usage in run.get("nodes", {}).values() if usage.get("cpu_pct") is not None]
    return {"status": run.get("status"), "error": run.get("error"), "scheduling": run.get("scheduling"),
            **{key: summary.get(key) for key in ("late_steps_pct", "jitter_p99_us", "latency_p99_us",
                                                "controller_timeouts", "steps")},
            "log_after_stamp_p99_us": stamp_to_log_p99_us(output),
            "cpu_cores": sum(cpu) / 100.0 if cpu else None,
            "cpu_pct": {name: usage.get("cpu_pct") for name, usage in run.get("nodes", {}).items()},
            **run.get("machine", {})}


def measure(layouts: list[str], runs: int, duration: float, out_dir: str) -> dict:
    """`runs` rounds; in each, every floor its layouts need and then every layout once (interleaved)."""
    result = {"layouts": {name: [] for name in layouts}, "floors": {}, "duration_s": duration}
    floors = list(dict.fromkeys(LAYOUTS[name][4] for name in layouts))
    for key in floors:
        result["floors"][key] = []
    for round_ in range(runs):
        for key in floors:
            log(f"[realtime] round {round_ + 1}/{runs}: floor {FLOORS[key][0]}")
            result["floors"][key].append(floor(key))
        for name in layouts:
            log(f"[realtime] round {round_ + 1}/{runs}: {LAYOUTS[name][0]}, {duration:g} s")
            run = one_run(name, duration, os.path.join(out_dir, f"realtime-{name}.mcap"))
            result["layouts"][name].append(run)
            log(f"    late {run['late_steps_pct']} %, jitter p99 {run['jitter_p99_us']} us, "
                f"timeouts {run['controller_timeouts']}, steal {run.get('steal_ms')} ms")
    return result


def spread(values, fmt: str = "{:,.2f}") -> str:
    """min / median / max of the values that exist."""
    values = [v for v in values if v is not None]
    if not values:
        return "n/a"
    return " / ".join(fmt.format(v) for v in (min(values), statistics.median(values), max(values)))


def on_time(run: dict) -> bool:
    """The issue's bar for one realtime run: <= 0.1 % late, p99 jitter <= 300 us, no controller timeout."""
    return ((run["late_steps_pct"] or 0) <= 0.1 and (run["jitter_p99_us"] or 0) <= 300
            and not run["controller_timeouts"])


def longest_streak(runs: list[dict], ok) -> int:
    best = current = 0
    for run in runs:
        current = current + 1 if ok(run) else 0
        best = max(best, current)
    return best


def table(result: dict) -> list[tuple[str, str]]:
    """Rows (what, min / median / max ...) of measure()'s result."""
    rows = []
    floors = result["floors"]
    for name, runs in result["layouts"].items():
        label, _, _, _, floor_key = LAYOUTS[name]
        scheduling = sorted({r["scheduling"] for r in runs if r.get("scheduling")})
        rows.append((f"{label} [{', '.join(scheduling)}]: late steps %", spread([r["late_steps_pct"] for r in runs],
                                                                                 "{:.3f}")))
        rows.append((f"  bare loop's floor, {FLOORS[floor_key][0]}: late steps %",
                     spread([f.get("late_steps_pct") for f in floors[floor_key]], "{:.3f}")))
        rows.append(("  p99 step-start jitter us", spread([r["jitter_p99_us"] for r in runs], "{:,.0f}")))
        rows.append(("  p99 controller latency us", spread([r["latency_p99_us"] for r in runs], "{:,.0f}")))
        rows.append(("  p99 log_time - stamp, /plant/joint_states us",
                     spread([r["log_after_stamp_p99_us"] for r in runs], "{:,.0f}")))
        rows.append(("  controller timeouts, all runs", str(sum(r["controller_timeouts"] or 0 for r in runs))))
        rows.append(("  CPU cores, all nodes", spread([r["cpu_cores"] for r in runs])))
        rows.append(("  CPU pressure %, steal ms", f"{spread([r.get('cpu_pressure_pct') for r in runs], '{:.1f}')}; "
                                                   f"{spread([r.get('steal_ms') for r in runs], '{:,.0f}')}"))
        good = longest_streak(runs, on_time)
        rows.append(("  longest run of runs with <= 0.1 % late, p99 jitter <= 300 us, no timeout",
                     f"{good} of {len(runs)}"))
    return rows


def verdicts(result: dict) -> list[tuple[str, str, bool]]:
    """The realtime targets (target, measured, met) that the layouts measured allow."""
    layouts, floors = result["layouts"], result["floors"]
    late = {name: [r["late_steps_pct"] for r in runs] for name, runs in layouts.items()}
    out = []
    if "default" in layouts:
        runs = layouts["default"]
        streak = longest_streak(runs, on_time)
        out.append(("default: 5 consecutive runs with <= 0.1 % late, p99 jitter <= 300 us, no controller timeout",
                    f"longest {streak} of {len(runs)}", streak >= 5))
        stamps = [r["log_after_stamp_p99_us"] for r in runs if r["log_after_stamp_p99_us"] is not None]
        out.append(("default: p99 of log_time - header.stamp, /plant/joint_states < 1 ms in every run",
                    f"max {max(stamps):,.0f} us" if stamps else "n/a", bool(stamps) and max(stamps) < 1000))
    if "hog" in layouts:
        worst = max((v for v in late["hog"] if v is not None), default=None)
        out.append(("default, 1 CPU hog beside: <= 0.5 % late in every run",
                    "n/a" if worst is None else f"max {worst:.3f} %", worst is not None and worst <= 0.5))
    if "normal" in layouts:
        runs = layouts["normal"]
        ours = statistics.median(v for v in late["normal"] if v is not None)
        floor_late = statistics.median(f["late_steps_pct"] for f in floors["other"] if "late_steps_pct" in f)
        timeouts = sum(r["controller_timeouts"] or 0 for r in runs)
        out.append(("normal scheduling: median late <= 2 x the bare loop's median floor, no controller timeout",
                    f"{ours:.3f} % vs 2 x {floor_late:.3f} %, {timeouts} timeouts",
                    ours <= 2 * floor_late and timeouts == 0))
        if "default" in layouts:
            worse = sum(1 for a, b in zip(late["default"], late["normal"]) if a is not None and b is not None and a > b)
            out.append(("default SCHED_FIFO never later than normal scheduling in the same round",
                        f"later in {worse} of {len(runs)} rounds", worse == 0))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.realtime", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="rounds (default 10)")
    parser.add_argument("--duration", type=float, default=30.0, help="s per run (default 30)")
    parser.add_argument("--layouts", default=",".join(LAYOUTS), help="comma list of: " + ",".join(LAYOUTS))
    parser.add_argument("--output", default=os.path.join("runs", "bench", "realtime.json"))
    args = parser.parse_args(argv)
    layouts = [name for name in args.layouts.split(",") if name]
    unknown = [name for name in layouts if name not in LAYOUTS]
    if unknown or args.runs < 1 or args.duration <= 0:
        parser.error(f"unknown layout {unknown[0]!r}" if unknown else "--runs >= 1 and --duration > 0")
    os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
    result = measure(layouts, args.runs, args.duration, os.path.dirname(os.path.abspath(args.output)))
    with open(args.output, "w") as stream:
        json.dump(result, stream, indent=1)
    width = max(len(what) for what, _ in table(result))
    print(f"realtime, {args.runs} rounds of {args.duration:g} s runs (min / median / max)")
    for what, value in table(result):
        print(f"  {what:<{width}}  {value}")
    for what, measured, ok in verdicts(result):
        print(f"  {'PASS' if ok else 'FAIL'}  {what}: {measured}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
