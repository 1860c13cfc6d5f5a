"""A controller from another distribution, registered only by its entry point, runs like ours; the nodes'
parameter descriptors carry units, ranges and read_only."""
import json
import os
import subprocess
import sys
import textwrap

import pytest

TOY = textwrap.dedent("""\
    from dataclasses import dataclass, field


    @dataclass(frozen=True)
    class ToyParameters:
        gain: float = field(default=1000.0, metadata={"unit": "N/m", "description": "force per metre of x1"})


    class Toy:
        Parameters = ToyParameters

        def __init__(self, parameters):
            self.parameters = parameters

        def command(self, state) -> float:
            return -self.parameters.gain * state.x1
    """)
# Timing figures and the file name differ between runs of the same loop; every other metric must not.
NOT_COMPARED = {"wall_time_s", "steps_per_s", "recording", "recorded_fraction"}


@pytest.fixture(scope="module")
def toy_environ(tmp_path_factory):
    """A temporary distribution on PYTHONPATH: one module and its entry point, nothing of the project edited."""
    site = tmp_path_factory.mktemp("site")
    (site / "toy_controller.py").write_text(TOY)
    info = site / "toy_controller-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-controller\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[quartercar.controllers]\ntoy = toy_controller:Toy\n")
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}


def quartercar(environ, *args, timeout=180):
    done = subprocess.run(["quartercar", *args], env=environ, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_toy_is_listed_with_its_parameters(toy_environ):
    listed = {c["name"]: c for c in json.loads(quartercar(toy_environ, "controllers", "--json"))}
    assert {"passive", "p", "pi", "pid", "skyhook", "groundhook", "hybrid", "lqr", "toy"} <= set(listed)
    toy = listed["toy"]
    assert toy["class"] == "toy_controller:Toy" and toy["distribution"] == "toy-controller"
    assert toy["parameters"] == [{"name": "gain", "type": "float", "default": 1000.0, "unit": "N/m", "range": "",
                                  "minimum": None, "maximum": None, "description": "force per metre of x1",
                                  "read_only": False}]
    kp = next(p for p in listed["pid"]["parameters"] if p["name"] == "kp")
    assert (kp["unit"], kp["range"], kp["default"]) == ("N/m", ">= 0", 2044.0)


def test_the_toy_at_the_p_gain_equals_the_p_preset_both_ways(toy_environ, tmp_path):
    def metrics(*args):
        out = quartercar(toy_environ, "simulate", "--profile", "step", "--duration", "2", "--json",
                         "--output", str(tmp_path / f"run{len(list(tmp_path.iterdir()))}.mcap"), *args)
        values = json.loads(out)
        assert values["status"] == "finished" and values["steps"] == 2000
        return {k: v for k, v in values.items() if k not in NOT_COMPARED}

    preset = metrics("--controller", "p", "--engine", "offline")
    assert metrics("--controller", "toy", "--set", "gain=2044.0") == preset  # the plugin as a node process
    assert metrics("--controller", "toy", "--set", "gain=2044.0", "--engine", "offline") == preset
    assert preset["peak_body_displacement_m"] > 0.05  # the step reached the body: the runs compared real motion


def test_descriptors_carry_unit_range_and_read_only():
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    node_process = subprocess.Popen([sys.executable, "-m", "quartercar_controller.controller_node", "--ros-args",
                                     "-p", "controller:=pid"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("descriptor_test", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        client = AsyncParameterClient(node, "pid_controller")
        assert client.wait_for_services(timeout_sec=30.0)

        def call(future):
            executor.spin_until_future_complete(future, timeout_sec=10.0)
            return future.result()

        kp, time_step = call(client.describe_parameters(["kp", "time_step"])).descriptors
        assert kp.description == "proportional gain [N/m]" and kp.additional_constraints == ">= 0"
        assert (kp.floating_point_range[0].from_value, kp.floating_point_range[0].to_value) == (0.0, float("inf"))
        assert not kp.read_only and time_step.read_only
        refused, accepted = call(client.set_parameters([Parameter("time_step", value=0.002),
                                                        Parameter("kp", value=3000.0)])).results
        assert not refused.successful and "read-only" in refused.reason
        assert accepted.successful
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        node_process.terminate()
        assert node_process.wait(timeout=10) == 0, node_process.stderr.read().decode()
