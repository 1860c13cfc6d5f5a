"""quartercar urdf: the plant's URDF, as it publishes it on /robot_description.

From parameters (no ROS: `--set model=full`), or from the running plant (`--topic`). With `--params-file` it is
written as the params file robot_state_publisher takes its `robot_description` parameter from.
"""
from __future__ import annotations

from quartercar_scenario.description import plant_robot_description, published_description, state_publisher_params
from quartercar_scenario.scenario import ScenarioError, node_parameters, parse_sets


def add_arguments(parser) -> None:
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a plant parameter (model=half|full, sprung_mass=250.0, ...); the others at their "
                             "defaults")
    parser.add_argument("--topic", action="store_true",
                        help="the running plant's, from its latched /robot_description (ROS_DOMAIN_ID)")
    parser.add_argument("--timeout", type=float, default=30.0, help="--topic: seconds to wait for it (default: 30)")
    parser.add_argument("--params-file", metavar="FILE",
                        help="write a ROS params file setting robot_description (for robot_state_publisher "
                             "--ros-args --params-file FILE) instead of printing the URDF")


def run(args) -> int:
    sets = parse_sets(args.set)
    if args.topic and sets:
        raise ScenarioError("--topic takes the running plant's parameters: drop --set")
    unknown = sorted(set(sets) - node_parameters()["plant"])
    if unknown:
        raise ScenarioError(f"--set {unknown[0]}: not a plant parameter")
    urdf = published_description(args.timeout) if args.topic else plant_robot_description(sets)
    if args.params_file:
        with open(args.params_file, "w", encoding="utf-8") as stream:
            stream.write(state_publisher_params(urdf))
        print(f"{args.params_file}: robot_description ({len(urdf)} characters)")
    else:
        print(urdf, end="")
    return 0
