"""cpu_layout: where `simulate --pin-cpus` puts each node process."""
import functools
import subprocess
import sys

import pytest

from quartercar_scenario.cpu_layout import available_cpus, cpu_layout, describe
from quartercar_scenario.processes import _child_setup

QUARTER = ["recorder", "road", "pid_controller", "plant"]


def test_two_cpus_the_plant_shares_only_with_the_recorder():
    layout = cpu_layout(QUARTER, [0, 1])
    assert describe(layout) == "recorder 0, road 1, pid_controller 1, plant 0"


def test_three_cpus_the_recorder_gets_its_own():
    layout = cpu_layout(QUARTER, [0, 1, 2])
    assert describe(layout) == "recorder 2, road 1, pid_controller 1, plant 0"


def test_the_cpus_allowed_not_the_first_ones():
    # a taskset or cgroup that allows CPUs 2, 5, 7: the layout uses those
    assert describe(cpu_layout(QUARTER, {7, 2, 5})) == "recorder 7, road 5, pid_controller 5, plant 2"


def test_many_cpus_spread_the_full_cars_peers_between_plant_and_recorder():
    names = ["recorder", "road_left", "road_right", *(f"pid_controller_{c}" for c in
                                                       ("front_left", "front_right", "rear_left", "rear_right")),
             "plant"]
    layout = cpu_layout(names, range(6))
    assert layout["plant"] == {0} and layout["recorder"] == {5}
    peers = [next(iter(layout[n])) for n in names[1:-1]]
    assert peers == [1, 2, 3, 4, 1, 2]


def test_one_cpu_is_refused():
    with pytest.raises(ValueError, match="pinning needs at least 2 CPUs; this process may use 1"):
        cpu_layout(QUARTER, [3])


def test_a_node_process_starts_on_its_cpus_and_its_threads_inherit_them():
    cpu = available_cpus()[-1]
    probe = ("import os, threading; t = threading.Thread(target=lambda: print(sorted(os.sched_getaffinity(0))));"
             "t.start(); t.join()")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=30,
                         preexec_fn=functools.partial(_child_setup, frozenset({cpu})))
    assert out.stdout.strip() == f"[{cpu}]"
