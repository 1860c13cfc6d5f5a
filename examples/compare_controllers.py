"""The report's P, PI and PID on its step road, with no ROS: a table in well under a second per run.

    python examples/compare_controllers.py [--engine offline|composed|processes]
"""
import argparse

import quartercar


def cell(value, width: int, digits: int) -> str:
    """A metric, or "-" where the run does not define it (settling: not settled within the run)."""
    return f"{value:{width}.{digits}f}" if value is not None else f"{'-':>{width}s}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", default="offline", choices=quartercar.ENGINES)
    parser.add_argument("--duration", type=float, default=5.0)
    args = parser.parse_args()
    print(f"{'controller':10s} {'peak x1 m':>10s} {'overshoot %':>12s} {'settling s':>11s} {'rms F N':>9s}")
    for controller in ("passive", "p", "pi", "pid"):
        run = quartercar.simulate(profile="step", controller=controller, duration=args.duration, engine=args.engine)
        m = run.metrics
        print(f"{controller:10s} {cell(m['peak_body_displacement_m'], 10, 4)} {cell(m['overshoot_pct'], 12, 2)} "
              f"{cell(m['settling_time_s'], 11, 3)} {cell(m['rms_force_n'], 9, 1)}")


if __name__ == "__main__":
    main()
