"""A controller from another distribution, registered only by its entry point, runs like ours; the nodes'
parameter descriptors carry units, ranges and read_only."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "registered_controller"

# Timing figures and the file name differ between runs of the same loop; every other metric must not.
NOT_COMPARED = {"wall_time_s", "steps_per_s", "recording", "recorded_fraction",
                "controller_compute_p50_us", "controller_compute_p99_us"}


@pytest.fixture(scope="module")
def example_environ(tmp_path_factory):
    """examples/registered_controller installed as a user installs it (pip, its own pyproject and entry point)
    into a directory on PYTHONPATH: nothing of the project edited."""
    source = tmp_path_factory.mktemp("source") / "registered_controller"
    shutil.copytree(EXAMPLE, source)  # pip builds in the source tree: keep the checkout clean
    site = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-deps",
                    "--no-build-isolation", "--no-index", "--target", str(site), str(source)],
                   check=True, capture_output=True, timeout=120)
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}


def quartercar(environ, *args, timeout=180):
    done = subprocess.run(["quartercar", *args], env=environ, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_example_is_listed_with_its_parameters(example_environ):
    listed = {c["name"]: c for c in json.loads(quartercar(example_environ, "controllers", "--json"))}
    assert {"passive", "p", "pi", "pid", "skyhook", "groundhook", "hybrid", "lqr", "spring_damper"} <= set(listed)
    example = listed["spring_damper"]
    assert example["class"] == "spring_damper_controller:SpringDamper"
    assert example["distribution"] == "spring-damper-controller"
    stiffness = example["parameters"][0]
    assert stiffness == {"name": "stiffness", "type": "float", "default": 2044.0, "unit": "N/m", "range": ">= 0",
                         "minimum": 0.0, "maximum": None, "description": "force per metre of body displacement x1",
                         "read_only": False}
    assert [p["name"] for p in example["parameters"]] == ["stiffness", "damping", "output_limit"]
    kp = next(p for p in listed["pid"]["parameters"] if p["name"] == "kp")
    assert (kp["unit"], kp["range"], kp["default"]) == ("N/m", ">= 0", 2044.0)


def test_the_example_at_its_defaults_equals_the_p_preset_both_ways(example_environ, tmp_path):
    def metrics(*args):
        out = quartercar(example_environ, "simulate", "--profile", "step", "--duration", "2", "--json",
                         "--output", str(tmp_path / f"run{len(list(tmp_path.iterdir()))}.mcap"), *args)
        values = json.loads(out)
        assert values["status"] == "finished" and values["steps"] == 2000
        return {k: v for k, v in values.items() if k not in NOT_COMPARED}

    preset = metrics("--controller", "p", "--engine", "offline")
    # the plugin as a node over DDS (inprocess: the loop's nodes in the command's process, the same nodes as in
    # processes of their own)
    assert metrics("--controller", "spring_damper", "--engine", "inprocess") == preset
    assert metrics("--controller", "spring_damper", "--engine", "offline") == preset
    damped = metrics("--controller", "spring_damper", "--set", "damping=1500.0", "--engine", "offline")
    assert damped["overshoot_pct"] < preset["overshoot_pct"] - 10  # its parameter reaches it through --set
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
