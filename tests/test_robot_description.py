"""The plant publishes its URDF latched on /robot_description, as robot_state_publisher does, and again on a change."""
import subprocess
import time

import rclpy
from std_msgs.msg import String

from quartercar_common import contract
from quartercar_plant.description import quarter_car_urdf
from quartercar_plant.model import QuarterCarParameters


def test_a_late_subscriber_gets_the_urdf_of_the_plants_parameters(module_domain):
    plant = subprocess.Popen(["ros2", "run", "quartercar_plant", "plant_node", "--ros-args",
                              "-p", "sprung_mass:=250.0"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("description_probe", context=context)
    got = []
    try:
        deadline = time.monotonic() + 30
        while node.count_publishers(contract.ROBOT_DESCRIPTION) == 0:   # the plant is up: subscribe late
            assert time.monotonic() < deadline and plant.poll() is None
            time.sleep(0.05)
        node.create_subscription(String, contract.ROBOT_DESCRIPTION, lambda m: got.append(m.data),
                                 contract.latched_qos())
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        while not got:
            assert time.monotonic() < deadline
            executor.spin_once(timeout_sec=0.1)
        assert got[0] == quarter_car_urdf(QuarterCarParameters(sprung_mass=250.0))
        changed = subprocess.run(["ros2", "param", "set", "/plant", "sprung_mass", "260.0"], capture_output=True,
                                 text=True, timeout=60)
        assert changed.stdout.startswith("Set parameter successful"), changed.stderr
        while len(got) < 2:
            assert time.monotonic() < deadline + 30
            executor.spin_once(timeout_sec=0.1)
        assert got[1] == quarter_car_urdf(QuarterCarParameters(sprung_mass=260.0))
    finally:
        plant.terminate()
        plant.wait(10)
        node.destroy_node()
        rclpy.shutdown(context=context)
