"""quartercar switch NODE: make NODE the active controller of the running plant, at the next step.

The same as `ros2 param set /plant active_controller NODE`.
"""
from __future__ import annotations

from quartercar_scenario.switch import switch_controller


def add_arguments(parser) -> None:
    parser.add_argument("node", help="controller node name, e.g. pid2 or passive_controller")
    parser.add_argument("--plant", default="plant", help="the plant node's name (default: plant)")
    parser.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the plant (default: 5)")


def run(args) -> int:
    active = switch_controller(args.node, plant=args.plant, timeout_s=args.timeout)
    print(f"/{args.plant}: active controller -> {active} (at the next step)")
    return 0
