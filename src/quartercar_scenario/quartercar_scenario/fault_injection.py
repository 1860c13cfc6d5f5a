"""Fault injection: SIGKILL the controller active at a sim time (Scenario.kill_controller_at; watchdog tests
and demos). The plant then falls back to 0 N and says so in its events."""
from __future__ import annotations

import time

from quartercar_common import contract
from quartercar_plant.stepping import corner_node_name


def kill_active_controller_at(run, budget: float) -> None:
    """Wait for the run's kill time, then SIGKILL the active controller's node on every corner. run: the
    runner's ProcessRun (its node, wait(), processes and events)."""
    from rosgraph_msgs.msg import Clock

    scenario = run.scenario
    node = run.runner.node
    clock = {"t": -1.0}
    subscription = node.create_subscription(
        Clock, contract.CLOCK, lambda m: clock.update(t=m.clock.sec + m.clock.nanosec * 1e-9), contract.loop_qos())
    essential = run.essential()
    if scenario.mode == "realtime":  # no /clock: count wall time from the plant's first step instead
        run.wait(lambda: run.events.started() or run.events.final(), budget, "the plant to start", essential)
        start = time.monotonic()
        clock_now = lambda: time.monotonic() - start  # noqa: E731
    else:
        clock_now = lambda: clock["t"]  # noqa: E731
    try:
        run.wait(lambda: clock_now() >= scenario.kill_controller_at or run.events.final(), budget,
                 f"sim time {scenario.kill_controller_at} s", essential)
    finally:
        node.destroy_subscription(subscription)
    victim = scenario.active_at(scenario.kill_controller_at)
    victims = {corner_node_name(victim, corner) for corner in scenario.corners}  # every corner's node
    for p in run.processes:
        if p.spec.name in victims:
            p.process.kill()
            run.runner.log(f"killed {victim} (SIGKILL) at sim time {max(clock_now(), 0):.3f} s")
