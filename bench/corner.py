"""The nonlinear corner's cost in the offline loop: the linear quarter car and the nonlinear one, interleaved.

Each round runs `run_offline` (the plant's PlantEngine over the direct transport, no ROS) for the same
scenario three times, one after the other: the linear model; the nonlinear corner with tire lift-off and
both stops on, which the road never brings to an event (every step is away from events); and the same with
rebound damping as well, whose guard the suspension crosses at each reversal (a few events a second). The
ratios of each round's step times are the figures (the machine's speed drifts between rounds, not within
one); the medians decide. Each run builds its plant, so the offline figures include computing the matrices of
the modes the run meets. The plant's bare step is timed the same way, on a plant that has met its modes once,
for the record.

  python -m bench.corner [--duration 10] [--rounds 5]     prints one JSON line
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import time

TARGET_RATIO = 1.5  # issue 37: away from events, at most 1.5 times the linear step in the offline loop
ROAD = {"amplitude": 0.005, "frequency": 1.0}
NO_EVENTS = {"tire_lift_off": True, "bump_stop_clearance": 0.1, "rebound_stop_clearance": 0.1}
WITH_REBOUND_DAMPING = {**NO_EVENTS, "suspension_damping_rebound": 1800.0}
CASES = {"linear": {}, "nonlinear, no events": NO_EVENTS, "nonlinear, rebound damping": WITH_REBOUND_DAMPING}


def _offline_step_s(sets: dict, duration: float) -> float:
    from quartercar_analysis.offline import run_offline
    from quartercar_plant.model import QuarterCarParameters
    from quartercar_scenario.offline import controller_for
    from road_profile.roads import make_road

    params = QuarterCarParameters(**sets)
    road, controller = make_road("sine", **ROAD), controller_for("skyhook", {})
    start = time.perf_counter()
    run_offline(params, road, controller, duration)
    return (time.perf_counter() - start) / round(duration * 1000)


def _plant_step_s(sets: dict, steps: int) -> tuple[float, int]:
    """The bare plant step (s) and the steps that had an event."""
    from quartercar_plant.model import QuarterCarParameters
    from quartercar_plant.vehicles import quarter_car

    car = quarter_car(QuarterCarParameters(**sets), 1e-3)
    roads = [ROAD["amplitude"] * math.sin(2 * math.pi * ROAD["frequency"] * k * 1e-3) for k in range(1, steps + 1)]
    for road in roads:  # once untimed: the modes' matrices are computed as they are met
        car.step(0.0, road)
    car.reset(0.0)
    events = 0
    start = time.perf_counter()
    for road in roads:
        car.step(0.0, road)
        events += bool(getattr(car, "last_events", None))
    return (time.perf_counter() - start) / steps, events


def measure(duration: float = 10.0, rounds: int = 5) -> dict:
    offline = {name: [] for name in CASES}
    plant = {name: [] for name in CASES}
    events = {}
    for sets in CASES.values():  # the first run of each pays for imports and the modes' matrices
        _offline_step_s(sets, 0.5)
        _plant_step_s(sets, 500)
    for _ in range(rounds):
        for name, sets in CASES.items():
            offline[name].append(_offline_step_s(sets, duration))
        for name, sets in CASES.items():
            seconds, events[name] = _plant_step_s(sets, round(duration * 1000))
            plant[name].append(seconds)

    def ratios(table: dict, name: str) -> list[float]:
        return [a / b for a, b in zip(table[name], table["linear"])]
    return {"duration_s": duration, "rounds": rounds,
            "offline_step_us": {n: statistics.median(v) * 1e6 for n, v in offline.items()},
            "plant_step_us": {n: statistics.median(v) * 1e6 for n, v in plant.items()},
            "offline_ratio": {n: statistics.median(ratios(offline, n)) for n in CASES if n != "linear"},
            "plant_ratio": {n: statistics.median(ratios(plant, n)) for n in CASES if n != "linear"},
            "event_steps": events}


def verdicts(result: dict) -> list[tuple[str, object, bool | None]]:
    """(what, measured, pass) rows for the bench table."""
    ratio = result["offline_ratio"]
    steps = result["event_steps"]
    return [(f"nonlinear corner / linear step, offline loop, away from events <= {TARGET_RATIO}",
             ratio["nonlinear, no events"], ratio["nonlinear, no events"] <= TARGET_RATIO),
             (f"... with rebound damping ({steps['nonlinear, rebound damping']} event steps in "
              f"{result['duration_s'] * 1000:.0f}) (report)", ratio["nonlinear, rebound damping"], None),
             ("... the bare plant step, away from events / with rebound damping (report)",
              f"{result['plant_ratio']['nonlinear, no events']:.2f} / "
              f"{result['plant_ratio']['nonlinear, rebound damping']:.2f}", None)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.corner", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0, help="s of sim time per run")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    print(json.dumps(measure(args.duration, args.rounds)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
