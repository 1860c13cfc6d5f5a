"""quartercar controllers: the registered controllers and their parameters."""
from __future__ import annotations

import json

from quartercar_controller.interface import describe, registered


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print them as JSON")


def run(args) -> int:
    controllers = [describe(name) for name in registered()]
    if args.json:
        print(json.dumps(controllers, indent=2))
        return 0
    for controller in controllers:
        road = ", needs the road height" if controller["needs_road"] else ""
        print(f"{controller['name']}: {controller['description']} ({controller['class']}{road})")
        print("\n".join(parameter_lines(controller["parameters"])))
    return 0


def parameter_lines(parameters: list[dict]) -> list[str]:
    """One indented line per parameter (SettingSpec.as_dict): name, type, range, default, unit, description."""
    lines = []
    for p in parameters:
        unit = f" {p['unit']}" if p["unit"] else ""
        rule = f", {p['range']}" if p["range"] else ""
        fixed = ", read-only" if p["read_only"] else ""
        lines.append(f"  {p['name']} ({p['type']}{rule}{fixed}) = {p['default']!r}{unit}: {p['description']}")
    return lines
