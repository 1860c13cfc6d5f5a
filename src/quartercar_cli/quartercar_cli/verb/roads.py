"""quartercar roads: the registered roads and their parameters."""
from __future__ import annotations

import json

from quartercar_cli.verb.controllers import parameter_lines
from road_profile.roads import describe, road_names


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print them as JSON")


def run(args) -> int:
    roads = [describe(name) for name in road_names()]
    if args.json:
        print(json.dumps(roads, indent=2))
        return 0
    for road in roads:
        print(f"{road['name']}: {road['description']} ({road['class']})")
        lines = parameter_lines(road["parameters"])
        if lines:
            print("\n".join(lines))
    return 0
