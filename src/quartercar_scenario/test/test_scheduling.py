"""The realtime run's scheduling requests, read back from the kernel."""
import subprocess

import pytest

from quartercar_scenario.processes import PLANT_SLICE_S, _request_slice


def slice_ns(pid: int) -> int | None:
    with open(f"/proc/{pid}/sched") as stream:
        for line in stream:
            if line.startswith("se.slice"):
                return int(line.split(":")[1])
    return None


def test_the_plant_s_short_slice_is_what_the_kernel_then_uses():
    sleeper = subprocess.Popen(["sleep", "30"])
    try:
        if slice_ns(sleeper.pid) is None:
            pytest.skip("this kernel has no EEVDF slice (Linux < 6.12)")
        assert slice_ns(sleeper.pid) != round(PLANT_SLICE_S * 1e9)
        assert _request_slice(sleeper.pid, PLANT_SLICE_S)
        assert slice_ns(sleeper.pid) == round(PLANT_SLICE_S * 1e9) == 100_000
    finally:
        sleeper.kill()
        sleeper.wait()
