"""The machine's realtime floor: a bare Python 1 kHz deadline loop, with none of the project's code.

The performance issue's own probe: sleep until 200 us before each deadline, busy-wait the rest, and
count the steps that start more than 1 ms late. Run alone (the vCPUs idle between steps), under
SCHED_FIFO 60, and under SCHED_FIFO 60 next to two SCHED_OTHER CPU hogs (the vCPUs never idle, and
the machine is as loaded as during a realtime run of the four nodes). No program with a 1 kHz
deadline loop on this machine can be later less often than this loop.

Run: python -m bench.deadline_floor [--seconds 10] [--fifo 60] [--hogs 2]
Prints one JSON line.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

PERIOD_S = 1e-3
BUSY_TAIL_S = 2e-4   # as the plant's busy_wait default
LATE_S = 1e-3


def deadline_loop(seconds: float) -> dict:
    steps = int(seconds / PERIOD_S)
    lateness = []
    t0 = time.monotonic()
    for k in range(steps):
        deadline = t0 + k * PERIOD_S
        remaining = deadline - time.monotonic()
        if remaining > BUSY_TAIL_S:
            time.sleep(remaining - BUSY_TAIL_S)
        while time.monotonic() < deadline:
            pass
        lateness.append(time.monotonic() - deadline)
    lateness.sort()
    late = sum(1 for x in lateness if x > LATE_S)
    return {"steps": steps, "late_steps": late, "late_steps_pct": 100.0 * late / steps,
            "jitter_p99_us": lateness[int(steps * 0.99)] * 1e6, "jitter_max_us": lateness[-1] * 1e6}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.deadline_floor")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--fifo", type=int, default=0, help="SCHED_FIFO priority (0: SCHED_OTHER)")
    parser.add_argument("--hogs", type=int, default=0, help="SCHED_OTHER busy processes next to the loop")
    args = parser.parse_args(argv)
    out = {"fifo": args.fifo, "hogs": args.hogs, "seconds": args.seconds}
    # The hogs first: a child started after sched_setscheduler would inherit SCHED_FIFO.
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.hogs)]
    try:
        if args.fifo:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.fifo))
            except PermissionError:
                out["error"] = "SCHED_FIFO not permitted (needs root or CAP_SYS_NICE)"
                print(json.dumps(out), flush=True)
                return 0
        time.sleep(0.5 if hogs else 0.0)
        out.update(deadline_loop(args.seconds))
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
