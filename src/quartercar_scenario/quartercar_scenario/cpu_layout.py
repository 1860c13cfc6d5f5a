"""Which CPUs each node process of a run may use (``quartercar simulate --pin-cpus``). No ROS import.

Why: in lockstep every step is a round trip through the plant. It publishes four messages and
takes two answers a step, and it waits by polling. Left to the scheduler, the three polling loop
nodes and the recorder share both cores of a 2-core machine, and so do their DDS threads.
Pinned, the plant keeps one core. It shares that core only with the recorder, which sleeps
between drains. The controller and the road take turns on the other core: the road's answer is
off the critical path, because it only needs the /clock.

With 3 CPUs the recorder gets the third one. With more, the controllers and roads are spread
over the CPUs between the plant's and the recorder's.
"""
from __future__ import annotations

import os
from collections.abc import Iterable, Sequence


def available_cpus() -> list[int]:
    """The CPUs this process may run on (a cgroup or taskset may allow fewer than the machine has)."""
    return sorted(os.sched_getaffinity(0))


def cpu_layout(names: Sequence[str], cpus: Iterable[int]) -> dict[str, frozenset[int]]:
    """One CPU per node name: "plant" and "recorder" as above, every other name is a loop peer."""
    cpus = sorted(set(cpus))
    if len(cpus) < 2:
        raise ValueError(f"pinning needs at least 2 CPUs; this process may use {len(cpus)}")
    plant = cpus[0]
    if len(cpus) == 2:
        recorder, peers = cpus[0], cpus[1:]
    else:
        recorder, peers = cpus[-1], cpus[1:-1]
    layout, next_peer = {}, 0
    for name in names:
        if name == "plant":
            layout[name] = frozenset({plant})
        elif name == "recorder":
            layout[name] = frozenset({recorder})
        else:
            layout[name] = frozenset({peers[next_peer % len(peers)]})
            next_peer += 1
    return layout


def describe(layout: dict[str, frozenset[int]]) -> str:
    """'plant 0, recorder 0, pid_controller 1, road 1'."""
    return ", ".join(f"{name} {','.join(map(str, sorted(cpus)))}" for name, cpus in layout.items())
