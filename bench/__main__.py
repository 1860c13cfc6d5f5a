"""quartercar benchmark suite: `python -m bench` (or `make bench`).

Prints machine info and one table (target | measured | pass/fail),
and writes runs/bench/results.json (plus a timestamped copy).

  python -m bench                 full suite (~55 min, 40 of them realtime: 10 rounds of every layout, and 10 min
                                  beside a CPU hog counting the controller's fallback spans)
  python -m bench --quick         short versions (~7 min)
  python -m bench --soak 1800     + a 30 min realtime soak (RSS growth, no message lost)
  python -m bench --recorder-minutes 10   + a 10 min realtime recorder no-drop check
  python -m bench --only realtime,lockstep,floors,composed,offline,corner,study,analysis,startup,stalls,chaos,foxglove,
                               fallback
  python -m bench --only soak --soak 1800   just the soak
  python -m bench --src DIR       run the nodes from DIR/src/* instead of the overlay (A/B of a src change)

Benchmarks are never part of `make test`.
"""
from __future__ import annotations

import argparse
import datetime
import gc
import json
import os
import platform
import statistics
import subprocess
import sys
import time

from quartercar_common import contract

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT_DIR = os.path.join(ROOT, "runs", "bench")
SECTIONS = ("realtime", "lockstep", "floors", "composed", "offline", "corner", "study", "analysis", "startup",
            "stalls", "chaos", "foxglove", "fallback")
LONG_RUNS = ("soak", "recorder_check")  # run only with their own flag (--soak S, --recorder-minutes M)

def use_src(src: str) -> None:
    """Put DIR/src/<pkg> first on the path of this process and of every node it starts."""
    base = os.path.join(os.path.abspath(src), "src")
    paths = sorted(os.path.join(base, d) for d in os.listdir(base) if os.path.isdir(os.path.join(base, d)))
    os.environ["PYTHONPATH"] = os.pathsep.join(paths + [os.environ.get("PYTHONPATH", "")])
    sys.path[:0] = paths


def machine_info() -> dict:
    model = ""
    try:
        with open("/proc/cpuinfo") as stream:
            model = next((ln.split(":", 1)[1].strip() for ln in stream if ln.startswith("model name")), "")
    except OSError:
        pass
    from importlib.metadata import PackageNotFoundError, version
    rclpy_version = "unknown"
    # The wheel's version first (what requirements.txt pins); the rclpy egg-info that comes with it says 7.1.5.
    for distribution in ("ros-jazzy-rclpy", "rclpy"):
        try:
            rclpy_version = version(distribution)
            break
        except PackageNotFoundError:
            continue
    try:
        from rclpy.utilities import get_rmw_implementation_identifier
        rmw = get_rmw_implementation_identifier()
    except Exception:
        rmw = os.environ.get("RMW_IMPLEMENTATION", "default")
    import quartercar_plant
    from quartercar_scenario.provenance import git_commit
    src_root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(quartercar_plant.__file__))))
    return {"git_commit": git_commit(ROOT), "nodes_git_commit": git_commit(src_root),
            "nproc": os.cpu_count(), "cpu_model": model, "kernel": platform.release(),
            "python": sys.version.split()[0], "rclpy": rclpy_version, "rmw": rmw,
            "rmw_env": {k: v for k, v in os.environ.items() if k.startswith(("RMW_", "FASTDDS", "FASTRTPS"))},
            "loadavg_at_start": os.getloadavg(), "nodes_from": os.path.dirname(os.path.dirname(
                quartercar_plant.__file__)),
            "date_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")}


class Table:
    def __init__(self):
        self.rows: list[dict] = []

    def add(self, target: str, measured, ok: bool | None = None, unit: str = "", fmt: str = "{:,.1f}") -> None:
        if measured is None:
            text = "n/a"
        elif isinstance(measured, str):
            text = measured
        else:
            text = fmt.format(measured) + (f" {unit}" if unit else "")
        verdict = "-" if ok is None else ("PASS" if ok else "FAIL")
        self.rows.append({"target": target, "measured": text, "result": verdict})
        print(f"  {verdict:4}  {target}: {text}", flush=True)

    def render(self) -> str:
        cols = ("target", "measured", "result")
        width = {c: max(len(c), *(len(r[c]) for r in self.rows)) for c in cols}
        line = " | ".join(c.ljust(width[c]) for c in cols)
        out = [line, "-|-".join("-" * width[c] for c in cols)]
        out += [" | ".join(r[c].ljust(width[c]) for c in cols) for r in self.rows]
        return "\n".join(out)


def log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def run_json(cmd: list[str], timeout: float) -> dict:
    """Run a bench probe (python -m bench.X ...): its last JSON line, or {"error": its last stderr line}."""
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    return json.loads(lines[-1]) if lines else {"error": (done.stderr.strip().splitlines() or ["no output"])[-1]}


# --- sections ----------------------------------------------------------------------------
def bench_realtime(args, table: Table, results: dict, runs: int, duration: float) -> None:
    """Every realtime layout `runs` times, interleaved with the bare loop's floor (bench/realtime.py)."""
    from bench import realtime

    result = results["realtime"] = realtime.measure(realtime.layouts_for(args.no_fifo), runs, duration, OUT_DIR)
    for what, value in realtime.table(result):
        table.add(f"realtime {duration:g} s x {runs}: {what.strip()} (min / median / max)", value)
    for what, measured, ok in realtime.verdicts(result):
        table.add(what, measured, ok)


def bench_lockstep(args, table: Table, results: dict, duration: float, floor_steps: int, pairs: int) -> None:
    """Lockstep against the contract floor, measured in interleaved pairs (floors, runs, floors, runs, ...):
    both figures move with the machine's load by +-20 % from one minute to the next, and the target is
    their ratio, so each run is compared with floors measured next to it and the medians decide.
    Three floors: the traffic as typed rclpy messages; as packed CDR with raw takes (what our nodes do);
    and packed with the roles pinned as `simulate --pin-cpus` pins our nodes. Two runs: unpinned and pinned.
    The target is the faster run against 80 % of the fastest floor."""
    from bench.floors import run_floor
    from bench.runs import project_run

    floor_runs = {"contract": {}, "contract-packed": {}, "contract-packed pinned": {"pin": True}}
    floors = {name: [] for name in floor_runs}
    runs = {"lockstep": [], "lockstep pinned": []}
    for i in range(pairs):
        log(f"[lockstep] pair {i + 1}/{pairs}: contract floors typed, packed and packed pinned ({floor_steps} steps "
            f"each), then {duration:g} s of sim time with 4 node processes, recorder on, unpinned and pinned")
        for name, options in floor_runs.items():
            floors[name].append(run_floor(name.split()[0], floor_steps, dict(os.environ), **options).get("steps_per_s"))
        for name in runs:
            run = project_run("lockstep", duration, os.path.join(OUT_DIR, "lockstep.mcap"),
                              pin_cpus=name.endswith("pinned"))
            if run.get("error"):  # the medians then fail; say why
                log(f"[lockstep] pair {i + 1}, {name} run failed: {run['error']}")
            runs[name].append(run)
    results["lockstep"], results["lockstep_pinned"] = runs["lockstep"][-1], runs["lockstep pinned"][-1]
    rates = {name: [x["summary"].get("steps_per_s") for x in values] for name, values in runs.items()}
    results["lockstep_pairs"] = [dict(zip([*floors, *rates], values))
                                 for values in zip(*floors.values(), *rates.values())]

    def median(values):  # of the runs that finished (a failed one is logged above and shown as 0)
        done = [v for v in values if v is not None]
        return statistics.median(done) if done else None

    floor_medians = {name: median(v) for name, v in floors.items()}
    run_medians = {name: median(v) for name, v in rates.items()}
    floor_name = max((n for n in floor_medians if floor_medians[n] is not None), key=floor_medians.get, default=None)
    run_name = max((n for n in run_medians if run_medians[n] is not None), key=run_medians.get, default=None)
    floor, rate = floor_medians.get(floor_name), run_medians.get(run_name)
    target = 10000.0 if floor is None or floor >= 10000 else 0.8 * floor
    how = "10,000" if target == 10000.0 else f"80 % of the {floor_name} floor (median {floor:,.0f}) = {target:,.0f}"
    table.add(f"lockstep separate processes + recorder, the faster of unpinned / pinned, median of {pairs}: "
              f"steps/s >= {how}",
              rate,
              rate is not None and rate >= target)
    table.add("lockstep medians: unpinned / pinned steps/s (report)",
              " / ".join(f"{run_medians[n] or 0:,.0f}" for n in runs))
    table.add("lockstep pairs: floors typed / packed / packed pinned -> unpinned / pinned steps/s (report)",
              ", ".join(" / ".join(f"{v or 0:,.0f}" for v in pair[:3]) + " -> "
                        + " / ".join(f"{v or 0:,.0f}" for v in pair[3:])
                        for pair in zip(*floors.values(), *rates.values())))
    for name, key in (("lockstep", "lockstep"), ("lockstep pinned", "lockstep_pinned")):
        r = results[key]
        counts = r.get("recorder_counts", {})
        steps = r["summary"].get("steps", 0)
        table.add(f"{name}: recorder counts == steps (joint_states, force_stamped)",
                  f"{counts.get('/plant/joint_states')}/{counts.get('/actuator/force_stamped')} of {steps}",
                  counts.get(contract.PLANT_JOINT_STATES) == steps
                  and counts.get(contract.ACTUATOR_FORCE_STAMPED) == steps)
        table.add(f"{name}: CPU % per node (report)",
                  ", ".join(f"{n} {v['cpu_pct']:.0f}" for n, v in r["nodes"].items() if v.get("cpu_pct") is not None))
    results["lockstep_rate"] = rate


def bench_floors(args, table: Table, results: dict, steps: int) -> None:
    from bench.floors import run_floor

    floors = {}
    for name in ("2proc", "3proc", "3proc+recorder", "contract", "contract-packed"):
        log(f"[floor] {name} ping-pong, {steps} steps, busy-poll take_message + sched_yield")
        r = run_floor(name, steps, dict(os.environ))
        floors[name] = r
        table.add(f"floor {name} busy-poll ping-pong steps/s (report)",
                  r.get("steps_per_s"))
        if "recorder_lost" in r:
            table.add(f"floor {name}: raw recorder lost messages",
                      r["recorder_lost"],
                      r["recorder_lost"] == 0,
                      fmt="{:d}")
    if args.spin_floor:
        log("[floor] 2proc pure spin (no sched_yield)")
        r = run_floor("2proc", steps, dict(os.environ), spin=True)
        floors["2proc-spin"] = r
        table.add("floor 2proc pure-spin ping-pong steps/s (report)",
                  r.get("steps_per_s"))
    results["floors"] = floors  # the lockstep section measures its own contract floors, next to its runs


def bench_composed(args, table: Table, results: dict, duration: float) -> None:
    """src's composed mode (quartercar_scenario.container): one process, one EventsExecutor, in-process loop topics."""
    out = {}
    for key, extra in (("composed", []), ("composed+recorder", ["--recorder", os.path.join(OUT_DIR, "composed.mcap")])):
        log(f"[composed] plant+road+pid{'+recorder' if extra else ''} in one process, {duration:g} s")
        out[key] = run_json([sys.executable, "-m", "bench.composed", "--duration", str(duration), *extra], 600)
    results["composed"] = out
    rate = out["composed"].get("steps_per_s")
    table.add("composed (1 process, EventsExecutor, in-process topics) steps/s >= 20,000",
              rate,
              rate is not None and rate >= 20000)
    rec = out["composed+recorder"]
    steps = rec.get("steps", 0)
    lost = {t: steps - n for t, n in rec.get("recorder_counts", {}).items() if t in (
        contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.ACTUATOR_FORCE_STAMPED, contract.CLOCK)}
    table.add("composed + recorder steps/s (report)",
              rec.get("steps_per_s"))
    table.add("composed + recorder: recorder counts == steps",
              ", ".join(f"{t} lost {n}" for t, n in lost.items()),
              bool(lost) and not any(lost.values()))
    results["composed_rate"] = rate


def bench_offline(args, table: Table, results: dict, duration: float) -> None:
    from quartercar_analysis.offline import run_offline
    from quartercar_controller.pid import PidController, PidSettings
    from quartercar_plant.model import QuarterCarParameters
    from quartercar_scenario.scenario import preset_gains
    from road_profile.roads import make_road

    log(f"[offline] run_offline {duration:g} s")
    controller = PidController(PidSettings(**preset_gains("pid")), 1e-3)
    t = time.perf_counter()
    run_offline(QuarterCarParameters(), make_road("step"), controller, duration)
    rate = duration * 1000 / (time.perf_counter() - t)
    results["offline_rate"] = rate
    table.add("offline loop (run_offline, no ROS) steps/s (report)", rate)
    for key, label in (("lockstep_rate", "lockstep"), ("composed_rate", "composed")):
        if results.get(key):
            table.add(f"ratio {label} / offline (report)", results[key] / rate, fmt="{:.3f}")


def bench_corner(args, table: Table, results: dict, duration: float, rounds: int) -> None:
    """The nonlinear corner's step against the linear one in the offline loop, interleaved (bench/corner.py)."""
    from bench import corner

    log(f"[corner] run_offline {duration:g} s: linear / nonlinear, {rounds} rounds")
    result = results["corner"] = corner.measure(duration, rounds)
    for what, measured, ok in corner.verdicts(result):
        table.add(what, measured, ok, fmt="{:.3f}")


def bench_fallback(args, table: Table, results: dict, duration: float) -> None:
    """A long realtime run beside a CPU hog: fallback spans counted, no silent passive run (bench/fallback.py)."""
    from bench import fallback

    log(f"[fallback] realtime {duration:g} s beside a CPU hog")
    result = results["fallback"] = fallback.measure(duration, 1, OUT_DIR)
    for what, measured, ok in fallback.verdicts(result):
        table.add(what, measured, ok)


def bench_study(args, table: Table, results: dict, duration: float) -> None:
    """The main job, `quartercar study` (its runs composed on the worker pool, the report written), timed as a user
    would time it: quiet, then next to one CPU-bound process."""
    from quartercar_scenario.study import study_runs

    simulated = sum(run.scenario.duration for run in study_runs(duration))
    walls = {}
    for label, hog in (("quiet", False), ("one core busy", True)):
        log(f"[study] quartercar study --duration {duration:g}, {label}")
        busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if hog else None
        out = os.path.join(OUT_DIR, "study")
        try:
            t = time.monotonic()
            done = subprocess.run(["quartercar", "study", "--duration", f"{duration:g}", "--runs-dir",
                                   os.path.join(out, "runs"), "--report-dir", os.path.join(out, "report")],
                                  capture_output=True, text=True, timeout=1800)
            walls[label] = time.monotonic() - t
        finally:
            if busy is not None:
                busy.kill()
                busy.wait()
        if done.returncode != 0:
            table.add(f"study, {label}: run completed", (done.stderr.strip().splitlines() or ["?"])[-1][:100], False)
            return
    quiet, loaded = walls["quiet"], walls["one core busy"]
    results["study"] = {"wall_s": walls, "simulated_s": simulated}
    table.add(f"study ({len(study_runs(duration))} runs, {simulated:g} s simulated, report included): wall s <= 35",
              quiet, quiet <= 35.0, "s", "{:.1f}")
    speed = simulated / quiet
    table.add("study: times faster than real time (target >= 10, goal >= 20)", speed, speed >= 10, fmt="{:.1f}")
    if results.get("offline_rate"):
        table.add("study: wall time / the offline loop's time for the same steps (report)",
                  quiet / (simulated * 1000 / results["offline_rate"]), fmt="{:.2f}")
    table.add("study next to one CPU-bound process: wall s <= 2x quiet", loaded, loaded <= 2 * quiet, "s", "{:.1f}")


def bench_startup(args, table: Table, results: dict, runs: int) -> None:
    """A short run's fixed cost: 1 s lockstep runs one after another on one Runner, as a test module does."""
    from quartercar_scenario.runner import Runner
    from quartercar_scenario.scenario import Scenario

    log(f"[startup] {runs} runs of 1 s (step, pid, lockstep)")
    runner = Runner(log=lambda *_: None)
    phases: list[dict] = []
    try:
        for i in range(runs):
            t = time.monotonic()
            result = runner.run(Scenario(profile="step", controller="pid", duration=1.0),
                                os.path.join(OUT_DIR, f"startup_{i}.mcap"))
            phases.append({**getattr(result, "phase_s", {}), "total": time.monotonic() - t})
    finally:
        runner.close()
    results["startup"] = phases

    def median(key: str) -> float | None:
        values = [p[key] for p in phases if key in p]
        return statistics.median(values) if values else None

    table.add("startup: every node visible after (median) s (report)",
              median("nodes_visible"),
              fmt="{:.2f}")
    table.add("startup: recorder sees every topic after (median) s (report)", median("recorder_ready"), fmt="{:.2f}")
    table.add("startup: a 1 s lockstep run in all (median) s (report)", median("total"), fmt="{:.2f}")


def bench_chaos(args, table: Table, results: dict, seeds: int) -> None:
    """tests/test_chaos.py with `seeds` seeds per node and its long recorder stops (skipped in make test)."""
    log(f"[chaos] tests/test_chaos.py, {seeds} seeds per node and the 6.5 s recorder stops")
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rA",
                           "tests/test_chaos.py"], cwd=ROOT, capture_output=True, text=True, timeout=3600,
                          env={**os.environ, "QUARTERCAR_CHAOS_SEEDS": str(seeds)})
    outcomes = [line.split()[:2] for line in done.stdout.splitlines() if line.startswith(("PASSED ", "FAILED "))]
    results["chaos"] = {"outcomes": outcomes, "summary": (done.stdout.strip().splitlines() or [""])[-1]}
    for name in ("changes_nothing", "6_5_s_pauses", "in_realtime"):
        mine = [verdict for verdict, test in outcomes if name in test]
        table.add(f"chaos: {name.replace('_', ' ')}: tests passed", f"{mine.count('PASSED')} of {len(mine)}",
                  bool(mine) and mine.count("PASSED") == len(mine))


def bench_stalls(args, table: Table, results: dict, seconds: float, rounds: int) -> None:
    """publish() stalls of a 1 kHz writer of the loop's depth: Fast DDS's defaults against our profile, interleaved."""
    runs = {"fastdds": [], "quartercar": []}
    for i in range(rounds):
        for name, extra in (("fastdds", ["--fastdds-defaults"]), ("quartercar", [])):
            log(f"[stalls] round {i + 1}/{rounds}: {name} profile, {seconds:g} s at 1 kHz, 2 readers")
            run = run_json([sys.executable, "-m", "bench.publish_stalls", "--seconds", str(seconds), *extra],
                           seconds + 120)
            if run.get("error"):
                log(f"[stalls] {name} run failed: {run['error']}")
            runs[name].append(run)
    results["stalls"] = runs

    def median(name, key):
        values = [r[key] for r in runs[name] if key in r]
        return statistics.median(values) if values else None
    for name, label in (("fastdds", "Fast DDS defaults (heartbeat 3 s)"),
                        ("quartercar", "our profile (heartbeat 0.1 s)")):
        done = [r for r in runs[name] if "depth" in r]
        table.add(f"stalls: 1 kHz writer, depth {done[0]['depth'] if done else '?'}, {label}: publish() > 1 ms per s, "
                  f"median of {len(done)} of {rounds} (report)",
                  median(name, "over_1ms_per_s"),
                  fmt="{:.2f}")
        table.add(f"stalls: {label}: publish() p99 us, median (report)",
                  median(name, "p99_us"))


def bench_foxglove(args, table: Table, results: dict, duration: float, pairs: int) -> None:
    """A lockstep run plain, with --foxglove and a client on the layout's channels, and with one on every channel,
    interleaved (bench/foxglove.py): the served runs' wall times against the plain one's. The bridge is niced and
    subscribes best effort, so the loop does not wait for it; on a machine without a spare core it (and the
    client) still compete for the CPU."""
    from bench import foxglove

    log(f"[foxglove] {pairs} rounds of {duration:g} s lockstep runs: plain, a client on the layout's channels, "
        "a client on every channel")
    result = results["foxglove"] = foxglove.measure(pairs, duration, OUT_DIR)
    loop, process = result["loop_wall_s"], result["process_wall_s"]
    table.add(f"foxglove: lockstep {duration:g} s wall, plain / layout / every channel, median of {pairs} (report)",
              f"{loop['plain'] or 0:.2f} / {loop['layout'] or 0:.2f} / {loop['every_channel'] or 0:.2f} s")
    for name in ("layout", "every_channel"):
        label = name.replace("_", " ")
        table.add(f"foxglove: {label}: served / plain wall time of the loop (report)", loop[f"{name}_ratio"],
                  fmt="{:.3f}")
        table.add(f"foxglove: {label}: served / plain wall time of the whole simulate (report)",
                  process[f"{name}_ratio"], fmt="{:.3f}")
        table.add(f"foxglove: {label}: message frames the client got, median (report)",
                  result["frames_median"][name], fmt="{:,.0f}")


def _synthetic(seconds: int) -> str:
    path = os.path.join(OUT_DIR, f"synthetic_{seconds}s.mcap")
    if not os.path.exists(path):
        from quartercar_recording.synthetic import write_synthetic_recording
        log(f"[analysis] generating {path} once ({seconds * 1000:,} steps; ~{seconds * 0.055:.0f} s)")
        write_synthetic_recording(path + ".tmp", seconds * 1000)
        os.replace(path + ".tmp", path)
    return path


def bench_analysis(args, table: Table, results: dict) -> None:
    from quartercar_analysis.recording_metrics import recording_metrics
    from quartercar_recording.reader import read_recording

    out = {}
    short = _synthetic(600)
    rates = []
    for _ in range(2 if args.quick else 3):
        gc.collect()
        t = time.perf_counter()
        rec = read_recording(short)
        elapsed = time.perf_counter() - t
        rates.append(rec.total_messages / elapsed)
        n = rec.total_messages
        del rec
    out["decode_600s"] = {"messages": n, "rates_msg_per_s": rates}
    table.add("MCAP decode (read_recording, 600 s synthetic) >= 2 M msg/s, best of runs",
              max(rates) / 1e6,
              max(rates) >= 2e6,
              "M msg/s",
              "{:.2f}")
    gc.collect()
    if args.quick:
        t = time.perf_counter()
        recording_metrics(short)
        el = time.perf_counter() - t
        out["metrics_600s_s"] = el
        table.add("analysis of 600 s recording (recording_metrics), x6 = 1 h estimate < 10 s",
                  el * 6,
                  el * 6 < 10,
                  "s",
                  "{:.2f}")
    else:
        big = _synthetic(3600)
        gc.collect()
        t = time.perf_counter()
        recording_metrics(big)
        el = time.perf_counter() - t
        out["metrics_3600s_s"] = el
        table.add("1 h 1 kHz recording analysed (recording_metrics, 3.6 M steps) < 10 s",
                  el,
                  el < 10,
                  "s",
                  "{:.2f}")
    results["analysis"] = out


def bench_soak(args, table: Table, results: dict, seconds: float, key: str, label: str) -> None:
    from bench.runs import project_run

    log(f"[{key}] realtime {seconds:g} s, default scheduling")
    r = project_run("realtime", seconds, os.path.join(OUT_DIR, f"{key}.mcap"))
    results[key] = r
    if r.get("error"):
        table.add(f"{label} ({seconds:g} s): run completed",
                  r["error"][:100],
                  False)
    steps = r["summary"].get("steps", seconds * 1000)
    counts = r.get("recorder_counts", {})
    loop_topics = (contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD,
                   contract.ACTUATOR_FORCE_STAMPED,
                   contract.ACTUATOR_FORCE)
    lost = {t: steps - counts.get(t, 0) for t in loop_topics}
    table.add(f"{label} ({seconds:g} s): recorder counts == steps on loop topics",
              "lost " + ", ".join(f"{t.rsplit('/', 1)[1]}={v}" for t, v in lost.items()),
              all(v <= 0 for v in lost.values()))
    if key == "soak":
        growth = {n: v.get("rss_growth_pct") for n, v in r["nodes"].items()}
        table.add(f"{label} ({seconds:g} s): RSS growth < 5 % per node",
                  ", ".join(f"{n} {g:+.1f}%" for n, g in growth.items() if g is not None),
                  all(g is not None and g < 5 for g in growth.values()))
    s = r["summary"]
    table.add(f"{label} ({seconds:g} s): late steps % / p99 jitter us (report)",
              f"{s.get('late_steps_pct') if s.get('late_steps_pct') is None else round(s['late_steps_pct'], 3)}"
              f" / {s.get('jitter_p99_us') or float('nan'):.0f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="short versions (~2 min)")
    parser.add_argument("--soak", type=float, default=0, metavar="S", help="realtime soak of S seconds (1800: 30 min)")
    parser.add_argument("--recorder-minutes", type=float, default=0, metavar="M",
                        help="realtime recorder no-drop check of M minutes")
    parser.add_argument("--only", default="", help="comma list of: " + ",".join(SECTIONS))
    parser.add_argument("--no-fifo", action="store_true",
                        help="realtime: normal scheduling only (where SCHED_FIFO is not permitted)")
    parser.add_argument("--realtime-runs", type=int, default=10, metavar="N",
                        help="realtime: N rounds of every layout (default 10; --quick: 2)")
    parser.add_argument("--lockstep-pairs", type=int, default=3, metavar="N",
                        help="lockstep: N interleaved (contract floor, run) pairs; the medians decide (default 3)")
    parser.add_argument("--spin-floor", action="store_true", help="also the pure-spin (no sched_yield) floor")
    parser.add_argument("--src", default="", help="run the nodes from DIR/src/* (a copy of the tree)")
    parser.add_argument("--output", default=os.path.join(OUT_DIR, "results.json"))
    args = parser.parse_args(argv)
    if args.src:
        use_src(args.src)
    os.makedirs(OUT_DIR, exist_ok=True)
    if args.lockstep_pairs < 1:
        parser.error("--lockstep-pairs: at least 1")
    sections = [s for s in args.only.split(",") if s] or list(SECTIONS)
    for s in sections:
        if s not in SECTIONS + LONG_RUNS:
            parser.error(f"--only: unknown section {s!r}")
    if not os.environ.get("ROS_DOMAIN_ID", "").strip():
        from quartercar_scenario.domain_lease import choose_domain
        domain, _, _lease = choose_domain()  # leased until the bench exits
        os.environ["ROS_DOMAIN_ID"] = str(domain)
    try:
        from quartercar_common.discovery import discovery_defaults
        discovery_defaults()  # the floors' processes discover as our nodes do
    except ImportError:  # --src of a tree without discovery_defaults: Fast DDS's own discovery timing
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    info = machine_info()
    print("quartercar bench" + (" --quick" if args.quick else ""))
    for k, v in info.items():
        print(f"  {k}: {v}")
    print(flush=True)
    rt_s, ls_s, fl_n, comp_s, off_s = (15, 5, 3000, 10, 10) if args.quick else (30, 20, 10000, 60, 60)
    rt_runs = 2 if args.quick else args.realtime_runs
    ls_pairs = 1 if args.quick else args.lockstep_pairs
    table, results = Table(), {"machine": info, "quick": args.quick, "args": vars(args)}
    t0 = time.monotonic()
    try:
        def section(name, fn, *a):
            try:
                return fn(*a)
            except Exception as error:
                log(f"[{name}] failed: {error!r}")
                results.setdefault("errors", {})[name] = repr(error)
                table.add(f"{name}: run failed",
                          f"{type(error).__name__}: {error}"[:100],
                          False)
                return None

        if "realtime" in sections:
            section("realtime", bench_realtime, args, table, results, rt_runs, rt_s)
        if "floors" in sections:
            section("floors", bench_floors, args, table, results, fl_n)
        if "lockstep" in sections:
            section("lockstep", bench_lockstep, args, table, results, ls_s, fl_n, ls_pairs)
        if "composed" in sections:
            section("composed", bench_composed, args, table, results, comp_s)
        if "offline" in sections:
            section("offline", bench_offline, args, table, results, off_s)
        if "corner" in sections:
            section("corner", bench_corner, args, table, results, 3.0 if args.quick else 10.0, 3 if args.quick else 5)
        if "study" in sections:
            section("study", bench_study, args, table, results, 2.0 if args.quick else 10.0)
        if "analysis" in sections:
            section("analysis", bench_analysis, args, table, results)
        if "startup" in sections:
            section("startup", bench_startup, args, table, results, 3 if args.quick else 7)
        if "stalls" in sections:
            section("stalls", bench_stalls, args, table, results, 10 if args.quick else 20, 1 if args.quick else 3)
        if "chaos" in sections:
            section("chaos", bench_chaos, args, table, results, 1 if args.quick else 5)
        if "foxglove" in sections:
            section("foxglove", bench_foxglove, args, table, results, 5 if args.quick else 10, 1 if args.quick else 3)
        if "fallback" in sections:
            section("fallback", bench_fallback, args, table, results, 60.0 if args.quick else 600.0)
        if args.recorder_minutes:
            section("recorder_check", bench_soak, args, table, results, args.recorder_minutes * 60,
                    "recorder_check", "recorder no-drop")
        if args.soak:
            section("soak", bench_soak, args, table, results, args.soak, "soak", "soak")
    finally:
        results["table"] = table.rows
        results["bench_wall_s"] = time.monotonic() - t0
        results["loadavg_at_end"] = os.getloadavg()
        print()
        print(table.render())
        print(f"\n{len(table.rows)} rows in {results['bench_wall_s']:.0f} s; load average at end "
              f"{results['loadavg_at_end'][0]:.2f}")
        stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
        for path in (args.output, os.path.join(OUT_DIR, f"results-{stamp}.json")):
            with open(path, "w") as stream:
                json.dump(results, stream, indent=1, default=str)
        print(f"results: {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
