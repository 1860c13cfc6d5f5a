"""Where a realtime run's late steps come from: one realtime run of the four node processes, then, per step,
from its recording and the processes' /proc counters.

Per step k of /plant/joint_states: its scheduled time (the stamp), when the plant published it (the source
timestamp) and when the recorder received it; the controller's answer to it on /actuator/force_stamped and when
that answer was published. A step whose state went out more than one time step after its deadline is late
here (the plant's own late_steps counts its wake-up only, before the step's work). Per process: CPU % of a core
and involuntary context switches per second over the stepping.

    python -m bench.late_steps --duration 15 [--rt-priority 0] [--output runs/bench/late.mcap]
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np

from bench.runs import project_run
from quartercar_recording.reader import read_recording


def breakdown(path: str, time_step_s: float = 1e-3) -> dict:
    """The recording's per-step timing, summarised (µs; shares in %)."""
    recording = read_recording(path)
    states = recording.topics["/plant/joint_states"]
    scheduled = np.round(np.asarray(states["stamp_s"]) * 1e9).astype(np.int64)
    published = np.asarray(states["publish_time_ns"], dtype=np.int64)
    received = np.asarray(states["log_time_ns"], dtype=np.int64)
    out_after = (published - scheduled) / 1e3          # deadline -> the state is out
    answers = recording.topics["/actuator/force_stamped"]
    answer_at = dict(zip(np.round(np.asarray(answers["stamp_s"]) * 1e9).astype(np.int64),
                         np.asarray(answers["publish_time_ns"], dtype=np.int64)))
    turnaround = np.array([(answer_at[s] - p) / 1e3 if s in answer_at else np.nan
                           for s, p in zip(scheduled, published)])
    late = out_after > time_step_s * 1e6
    after_late = np.zeros_like(late)
    after_late[1:] = late[:-1]
    slow_answer = np.zeros_like(late)
    slow_answer[1:] = turnaround[:-1] > time_step_s * 1e6

    def pct(values, q):
        values = values[np.isfinite(values)]
        return float(np.percentile(values, q)) if values.size else None
    return {
        "steps": int(scheduled.size),
        "state_out_after_deadline_us": {"p50": pct(out_after, 50), "p99": pct(out_after, 99),
                                        "max": pct(out_after, 100)},
        "controller_turnaround_us": {"p50": pct(turnaround, 50), "p99": pct(turnaround, 99),
                                     "max": pct(turnaround, 100)},
        "recorder_reception_after_publish_us": {"p50": pct((received - published) / 1e3, 50),
                                                "p99": pct((received - published) / 1e3, 99)},
        "late_pct": 100.0 * float(late.mean()),
        # Of the late steps: late right after a late step (one overrun pushing the next), or right after a
        # step whose answer took longer than a time step (the plant waited in the controller's shadow).
        "late_after_late_pct": 100.0 * float((late & after_late).sum() / max(1, late.sum())),
        "late_after_slow_answer_pct": 100.0 * float((late & slow_answer).sum() / max(1, late.sum())),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.late_steps", description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=15.0)
    parser.add_argument("--rt-priority", type=int, default=None,
                        help="as quartercar simulate's: 0 normal scheduling, default SCHED_FIFO 60 where permitted")
    parser.add_argument("--output", default=os.path.join("runs", "bench", "late_steps.mcap"))
    args = parser.parse_args(argv)
    run = project_run("realtime", args.duration, args.output, rt_priority=args.rt_priority, profile="sine")
    result = {"plant": {k: run["summary"].get(k) for k in ("late_steps_pct", "jitter_p99_us", "latency_p99_us",
                                                          "controller_timeouts")},
              "recording": breakdown(args.output),
              "processes": {name: {k: (round(v, 1) if isinstance(v, float) else v) for k, v in usage.items()
                                   if k in ("cpu_pct", "involuntary_switches_per_s")}
                            for name, usage in run["nodes"].items()}}
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
