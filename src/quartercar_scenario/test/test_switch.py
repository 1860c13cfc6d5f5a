"""switch_controller against a stand-in plant in this process: the parameter it sets, a refusal, no plant.

The stand-in holds the default rclpy context while switch_controller runs on its own, as in a process that
already uses rclpy. Its name is unique to this process, so another session's plant on the domain is not met."""
import os
import threading

import pytest
import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import SingleThreadedExecutor

from quartercar_scenario.switch import switch_controller

PLANT = f"switch_test_plant_{os.getpid()}"
REASON = "active_controller must be a node name"


@pytest.fixture
def plant():
    rclpy.init()
    node = rclpy.create_node(PLANT)
    node.declare_parameter("active_controller", "pid_controller")
    node.add_on_set_parameters_callback(lambda params: SetParametersResult(
        successful=all(p.value.replace("_", "").isalnum() for p in params), reason=REASON))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield node
    executor.shutdown()
    thread.join(10)
    node.destroy_node()
    rclpy.try_shutdown()


def test_the_plant_s_active_controller_is_set(plant):
    assert switch_controller("/pid2", plant=PLANT, timeout_s=20.0) == "pid2"
    assert plant.get_parameter("active_controller").value == "pid2"


def test_a_refused_switch_gives_the_plant_s_reason(plant):
    with pytest.raises(ValueError, match=f"^switch refused: {REASON}$"):
        switch_controller("bad name!", plant=PLANT, timeout_s=20.0)
    assert plant.get_parameter("active_controller").value == "pid_controller"


def test_no_plant_is_a_runtime_error():
    with pytest.raises(RuntimeError, match=f"^no plant node '/{PLANT}_absent' in ROS domain"):
        switch_controller("pid2", plant=f"{PLANT}_absent", timeout_s=0.5)
