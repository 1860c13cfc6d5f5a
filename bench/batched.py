"""The batched engine's figures (`python -m bench --only batched`, or `python -m bench.batched` for its JSON line).

- simulate_batch of random designs (ks, cs, PID gains) on an ISO 8608 class C road, end to end, against the same
  designs run one at a time on the offline engine (a sample of them, recorded) and against a plain numpy batch of
  the same loop (every car a row, numpy over the rows, no trajectory kept) measured in the same run;
- quartercar optimize's search (ks, cs; Wk rms body acceleration and rms dynamic tire load; max travel bound);
- the offline single run without a recording, a PID car on the step road.
"""
from __future__ import annotations

import json
import os
import resource
import sys
import tempfile
import time

import numpy as np

SETTINGS = ("suspension_stiffness", "suspension_damping", "kp", "ki", "kd")
CHECKED = ("rms_body_accel_mps2", "weighted_rms_body_accel_mps2", "max_suspension_travel_m",
           "rms_dynamic_tire_force_n", "rms_force_n", "vdv_body_accel_mps1_75")


def random_designs(n: int, seed: int = 1) -> list[dict]:
    rng = np.random.default_rng(seed)
    return [{"suspension_stiffness": float(rng.uniform(10e3, 40e3)), "suspension_damping": float(rng.uniform(500, 4e3)),
             "kp": float(rng.uniform(0, 5e3)), "ki": float(rng.uniform(0, 3e4)), "kd": float(rng.uniform(0, 1e3))}
            for _ in range(n)]


def plain_numpy_batch(designs: list[dict], road: np.ndarray, time_step: float = 1e-3) -> float:
    """The same PID car loop, numpy over the designs (no trajectory, no metrics): its wall time in s."""
    from quartercar_plant.model import QuarterCarParameters, discretize

    params = [QuarterCarParameters(suspension_stiffness=d["suspension_stiffness"],
                                   suspension_damping=d["suspension_damping"]) for d in designs]
    rows = np.array([np.column_stack((m.phi, m.gamma_force, m.gamma_road0, m.gamma_road1))
                     for m in (discretize(p, time_step) for p in params)])
    kp, ki, kd = (np.array([d[k] for d in designs]) for k in ("kp", "ki", "kd"))
    n_filter, limit = 100.0, 1e4
    n = len(designs)
    xi = np.zeros((n, 7))
    integral, derivative, previous = np.zeros(n), np.zeros(n), np.zeros(n)
    started = time.perf_counter()
    for k in range(road.size - 1):
        error = -xi[:, 0]
        derivative = (derivative + n_filter * (error - previous)) / (1.0 + n_filter * time_step)
        previous = error
        candidate = integral + ki * error * time_step
        unclamped = kp * error + candidate + kd * derivative
        force = np.clip(unclamped, -limit, limit)
        integral = np.where((force != unclamped) & (unclamped * error > 0), integral, candidate)
        xi[:, 4], xi[:, 5], xi[:, 6] = force, road[k], road[k + 1]
        xi[:, :4] = np.einsum("nij,nj->ni", rows, xi)
    return time.perf_counter() - started


def measure_batch(n: int = 2000, duration: float = 5.0, checked: int = 5) -> dict:
    import quartercar
    from quartercar_scenario import batched

    designs = random_designs(n)
    common = {"profile": "iso8608", "controller": "pid", "duration": duration, "set": {"road_class": "C"}}
    loop = batched.compiled_loop()  # numba, and the compiled loop from its cache: once a process
    quartercar.simulate_batch(designs[:2], **common)  # the road's samples
    kernel_s = [0.0]
    run_designs = loop.run_designs

    def timed(*args):
        t = time.perf_counter()
        run_designs(*args)
        kernel_s[0] += time.perf_counter() - t
    loop.run_designs = timed
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    cpu, t = time.process_time(), time.perf_counter()
    try:
        results = quartercar.simulate_batch(designs, **common)
    finally:
        loop.run_designs = run_designs
    wall, cpu = time.perf_counter() - t, time.process_time() - cpu
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults
    steps = int(round(duration / 1e-3))
    road = batched._road_samples("iso8608", (("road_class", "C"),), 1_000_000, steps)  # the batch's own
    plain_n = min(n, 1000)
    plain = plain_numpy_batch(designs[:plain_n], road)
    worst = 0.0
    with tempfile.TemporaryDirectory() as scratch:
        for i in np.linspace(0, n - 1, checked).astype(int):
            alone = quartercar.simulate(**{**common, "set": {**common["set"], **designs[i]}},
                                        output=os.path.join(scratch, f"{i}.mcap"))
            for key in CHECKED:
                a, b = alone.metrics[key], results[i].metrics[key]
                worst = max(worst, abs(a - b) / max(1.0, abs(a)))
    return {"designs": n, "duration_s": duration, "wall_s": wall, "cpu_s": cpu, "kernel_s": kernel_s[0],
            "page_faults": faults,
            "car_steps_per_s": n * steps / wall, "kernel_car_steps_per_s": n * steps / kernel_s[0],
            "plain_numpy_designs": plain_n, "plain_numpy_car_steps_per_s": plain_n * steps / plain,
            "checked_designs": checked, "worst_metric_difference": worst, "loadavg": os.getloadavg()}


def measure_optimize(designs: int = 4000, duration: float = 10.0) -> dict:
    import quartercar
    from quartercar_scenario import optimize
    from quartercar_scenario.scenario import Scenario

    scenario = Scenario(profile="iso8608", controller="passive", duration=duration, sets={"road_class": "C"})
    objectives = ["weighted_rms_body_accel_mps2", "rms_dynamic_tire_load_pct"]
    search = optimize.Search(scenario, [optimize.parse_vary("suspension_stiffness=10000:40000", scenario),
                                        optimize.parse_vary("suspension_damping=500:4000", scenario)],
                             objectives, [optimize.parse_constraint("max_suspension_travel_m<=0.08")])
    t = time.perf_counter()
    outcome = optimize.run_search(search, designs, optimize.local_evaluator(scenario))
    wall = time.perf_counter() - t
    f = np.array([[r[k] for k in objectives] for r in outcome.rows])
    feasible = np.array([r["max_suspension_travel_m"] <= 0.08 for r in outcome.rows])
    dominated = [bool(np.any(np.all(f[feasible] <= f[i], axis=1) & np.any(f[feasible] < f[i], axis=1)))
                 for i in outcome.front]
    best = outcome.rows[outcome.front[len(outcome.front) // 2]]
    alone = quartercar.simulate(profile="iso8608", controller="passive", duration=duration,
                                set={"road_class": "C", "suspension_stiffness": best["suspension_stiffness"],
                                     "suspension_damping": best["suspension_damping"]})
    rerun = max(abs(alone.metrics[k] - best[k]) / abs(best[k]) for k in objectives)
    return {"designs": len(outcome.rows), "duration_s": duration, "wall_s": wall, "front": len(outcome.front),
            "generations": outcome.generations, "front_dominated": sum(dominated),
            "front_infeasible": int(sum(not feasible[i] for i in outcome.front)), "rerun_difference": rerun,
            "loadavg": os.getloadavg()}


QUICKSTART = """
import time
started = time.perf_counter()
import quartercar
run = quartercar.simulate(profile="step", controller="pid", duration=5.0)
import sys
print(time.perf_counter() - started, "numba" in sys.modules)
"""


def measure_single(duration: float = 60.0) -> dict:
    """The offline single run once the compiled loop is loaded (a process's later runs), and the README's Python
    quickstart (a 5 s run, below the batch size that loads numba) in a fresh process, imports included."""
    import subprocess

    import quartercar
    from quartercar_scenario import batched

    batched.compiled_loop()
    quartercar.simulate(profile="step", controller="pid", duration=1.0)
    cpu, t = time.process_time(), time.perf_counter()
    run = quartercar.simulate(profile="step", controller="pid", duration=duration)
    wall, cpu = time.perf_counter() - t, time.process_time() - cpu
    fresh = [subprocess.run([sys.executable, "-c", QUICKSTART], capture_output=True, text=True, check=True
                            ).stdout.split() for _ in range(3)]
    return {"duration_s": duration, "wall_s": wall, "cpu_s": cpu, "steps_per_s": run.t.size / wall,
            "steps_per_cpu_s": run.t.size / cpu, "recording": run.recording,
            "quickstart_s": [float(s) for s, _ in fresh],
            "quickstart_imports_numba": any(n == "True" for _, n in fresh),
            "loadavg": os.getloadavg()}


def rows(result: dict) -> list[tuple[str, object, bool | None, str]]:
    """(target, measured, ok, unit) for the bench's table."""
    b, o, s = result["batch"], result["optimize"], result["single"]
    return [
        (f"simulate_batch {b['designs']} designs x {b['duration_s']:g} s (ks, cs, PID gains), class C, end to end: "
         "<= 2 s", b["wall_s"], b["wall_s"] <= 2.0, "s"),
        ("simulate_batch car-steps/s end to end >= 5 M", b["car_steps_per_s"], b["car_steps_per_s"] >= 5e6, ""),
        ("batched loop alone car-steps/s / plain numpy batch of the same loop (report)",
         f"{b['kernel_car_steps_per_s']:,.0f} / {b['plain_numpy_car_steps_per_s']:,.0f}", None, ""),
        (f"simulate_batch = offline runs alone ({b['checked_designs']} designs): worst metric difference <= 1e-9",
         b["worst_metric_difference"], b["worst_metric_difference"] <= 1e-9, ""),
        (f"optimize {o['designs']} designs x {o['duration_s']:g} s (ks, cs), class C: <= 60 s", o["wall_s"],
         o["wall_s"] <= 60.0, "s"),
        ("optimize: front points dominated or infeasible == 0, a front point re-run alone within 1e-9",
         f"{o['front_dominated']} / {o['front_infeasible']} of {o['front']}, {o['rerun_difference']:.1e}",
         o["front_dominated"] == o["front_infeasible"] == 0 and o["rerun_difference"] <= 1e-9, ""),
        (f"offline single run, PID car {s['duration_s']:g} s, no recording: steps/s >= 250,000", s["steps_per_s"],
         s["steps_per_s"] >= 250e3 and s["recording"] is None, ""),
        ("README's Python quickstart (5 s PID run) in a fresh process, imports included, best of 3: numba not imported",
         f"{min(s['quickstart_s']):.2f} s", not s["quickstart_imports_numba"], ""),
        ("CPU time: simulate_batch s / the single run's steps per CPU s (report: the wall times follow the load)",
         f"{b['cpu_s']:.2f} / {s['steps_per_cpu_s']:,.0f}", None, ""),
        ("simulate_batch: the compiled loop's share of its wall time / its minor page faults (report)",
         f"{b['kernel_s'] / b['wall_s']:.0%} / {b['page_faults']:,}", None, ""),
    ]


def measure(batch_designs: int = 2000, optimize_designs: int = 4000) -> dict:
    return {"batch": measure_batch(batch_designs), "optimize": measure_optimize(optimize_designs),
            "single": measure_single()}


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    print(json.dumps(measure(200 if quick else 2000, 400 if quick else 4000), default=float))
