"""The report's P, PI and PID on its step road, with no ROS: a table in well under a second per run.

    python examples/compare_controllers.py [--engine offline|composed|processes]
"""
import argparse

import quartercar


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", default="offline", choices=quartercar.ENGINES)
    parser.add_argument("--duration", type=float, default=5.0)
    args = parser.parse_args()
    print(f"{'controller':10s} {'peak x1 m':>10s} {'overshoot %':>12s} {'settling s':>11s} {'rms F N':>9s}")
    for controller in ("passive", "p", "pi", "pid"):
        run = quartercar.simulate(profile="step", controller=controller, duration=args.duration, engine=args.engine)
        m = run.metrics
        print(f"{controller:10s} {m['peak_body_displacement_m']:10.4f} {m['overshoot_pct']:12.2f} "
              f"{m['settling_time_s']:11.3f} {m['rms_force_n']:9.1f}")


if __name__ == "__main__":
    main()
