"""A figure of the study: body displacement on each of the report's three roads, for every controller.

Runs the study's road x controller runs (every built-in controller) on the offline engine (the nodes' step
sequence without ROS) and draws them, one panel per road, each controller in the study report's colour and label.

    python examples/study_figure.py [--output study.png] [--duration 10]
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (after the backend is chosen)

import quartercar  # noqa: E402
from quartercar_analysis.report import built_in_controllers, line_styles  # noqa: E402

ROADS = ("step", "sine", "ramp-step-ramp")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default="study.png")
    parser.add_argument("--duration", type=float, default=10.0)
    args = parser.parse_args()
    styles = line_styles(built_in_controllers())
    figure, axes = plt.subplots(len(ROADS), 1, figsize=(9, 9), sharex=True)
    for ax, road in zip(axes, ROADS):
        for controller, (label, color, style) in styles.items():
            run = quartercar.simulate(profile=road, controller=controller, duration=args.duration)
            ax.plot(run.t, run.body * 1e3, label=label, color=color, linestyle=style, linewidth=1)
        ax.plot(run.t, run.road * 1e3, color="black", linestyle=":", label="road")
        ax.set_title(road)
        ax.set_ylabel("x1 mm")
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=4, fontsize=8)
    axes[-1].set_xlabel("t s")
    figure.tight_layout()
    figure.savefig(args.output, dpi=100)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
