"""Run the transport-floor ping-pongs (bench/pingpong.py) as separate processes."""
from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
import time

from quartercar_scenario.cpu_layout import available_cpus, cpu_layout

CONFIGS = {
    # name: (roles besides the plant, plant flags)
    "2proc": (["controller"], []),
    "3proc": (["controller", "road"], ["--road"]),
    "3proc+recorder": (["controller", "road", "recorder"], ["--road", "--recorder", "1"]),
    "2proc+recorder": (["controller", "recorder"], ["--recorder", "1"]),
    # the project's own lockstep traffic: 8 topics, TimeSource readers of /clock (pingpong --contract)
    "contract": (["controller", "road", "recorder"], ["--recorder", "1"]),
    # the same traffic as packed CDR bytes and raw takes, as the project's nodes move it (pingpong --packed)
    "contract-packed": (["controller", "road", "recorder"], ["--recorder", "1"]),
}


def run_floor(name: str, steps: int, environ: dict, timeout: float = 300.0, spin: bool = False,
              pin: bool = False) -> dict:
    """pin: each role on the CPUs `quartercar simulate --pin-cpus` would give the node it stands for."""
    roles, flags = CONFIGS[name]
    cpus = cpu_layout(["plant", *roles], available_cpus()) if pin else {}
    prefix = f"/bench_pp_{os.getpid()}_{int(time.time() * 1000) % 100000}/"
    cmd = [sys.executable, "-m", "bench.pingpong"]
    extra = ["--no-yield"] if spin else []
    cwd = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if name.startswith("contract"):
        extra = [*extra, "--contract", *(["--packed"] if name == "contract-packed" else [])]
    peers = [subprocess.Popen(cmd + [r, "--prefix", prefix, *extra], env=environ, cwd=cwd,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              preexec_fn=_affinity(cpus.get(r))) for r in roles]
    try:
        plant = subprocess.run(cmd + ["plant", "--prefix", prefix, "--steps", str(steps), *flags, *extra], env=environ,
                               cwd=cwd, capture_output=True, text=True, timeout=timeout,
                               preexec_fn=_affinity(cpus.get("plant")))
        lines = [ln for ln in plant.stdout.splitlines() if ln.startswith("{")]
        if plant.returncode != 0 or not lines:
            return {"error": (plant.stderr or plant.stdout).strip().splitlines()[-1:] or ["no output"]}
        out = json.loads(lines[-1])
        for p in peers:
            try:
                text, _ = p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                text, _ = p.communicate()
            for ln in text.splitlines():
                if ln.startswith("{"):
                    out.update(json.loads(ln))
        if "recorder_counts" in out:
            # state, force, tick, sample: each carries steps + warm-up messages (state/tick also the stop ones)
            expected = steps + min(500, steps // 10)
            out["recorder_lost"] = max(0, expected - min([c for c in out["recorder_counts"] if c] or [0]))
        return out
    finally:
        for p in peers:
            if p.poll() is None:
                p.kill()
                p.wait()


def _affinity(cpus):
    return functools.partial(os.sched_setaffinity, 0, cpus) if cpus else None
