"""The plant publishes its URDF latched on /robot_description, as robot_state_publisher does, and again on a change:
the quarter, half and full car's, with the joints its topics name."""
import math
import subprocess
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import rclpy
from std_msgs.msg import String

from quartercar_common import contract
from quartercar_foxglove.urdf_tf import UrdfTree
from quartercar_plant.description import WHEEL_RADIUS_M, quarter_car_urdf, vehicle_urdf
from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters
from quartercar_plant.vehicles import QuarterCarPlant, VehicleParameters, VehiclePlant, corner_layout
from quartercar_scenario.description import published_description, state_publisher_params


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
        # What the compose service's entrypoint does (quartercar urdf --topic): the newest of the latched two.
        assert published_description(timeout_s=30) == got[1]
    finally:
        plant.terminate()
        plant.wait(10)
        node.destroy_node()
        rclpy.shutdown(context=context)


def urdf_plant(model: str, **parameters):
    """(URDF, the plant's joint and road names) from the same code the node steps (vehicles.py)."""
    if model == "quarter":
        params = QuarterCarParameters(**parameters)
        return quarter_car_urdf(params), QuarterCarPlant(params)
    params = VehicleParameters(**parameters)
    return vehicle_urdf(model, params), VehiclePlant(model, params)


def joints(urdf: str) -> dict[str, ET.Element]:
    root = ET.fromstring(urdf)
    return {j.get("name"): j for j in root.iter("joint")}


def xyz(element, tag: str) -> np.ndarray:
    return np.array([float(v) for v in element.find(tag).get("xyz").split()])


@pytest.mark.parametrize("model", ["quarter", "half", "full"])
def test_the_movable_joints_are_the_ones_the_plants_topics_name(model):
    urdf, plant = urdf_plant(model)
    found = joints(urdf)
    # /plant/joint_states names and /plant/road names: every joint robot_state_publisher is fed moves one link.
    assert set(found) == set(plant.joint_names()) | set(plant.road_names())
    assert all(j.get("type") != "fixed" for j in found.values())
    links = {link.get("name") for link in ET.fromstring(urdf).iter("link")}
    assert {j.find("child").get("link") for j in found.values()} | {"ground"} == links
    for name, joint in found.items():
        angle = name in (contract.BODY_PITCH, contract.BODY_ROLL)
        assert joint.get("type") == ("revolute" if angle else "prismatic"), name
        axis = {contract.BODY_PITCH: [0, 1, 0], contract.BODY_ROLL: [1, 0, 0]}.get(name, [0, 0, 1])
        assert list(xyz(joint, "axis")) == axis, name
        limit = joint.find("limit")
        assert float(limit.get("lower")) == -float(limit.get("upper")) and float(limit.get("upper")) > 0


@pytest.mark.parametrize("model", ["half", "full"])
def test_the_vehicle_is_drawn_from_its_parameters(model):
    values = dict(front_axle_distance=1.1, rear_axle_distance=0.9, front_track_width=1.5, rear_track_width=1.3,
                  body_mass=300.0, pitch_inertia=150.0, roll_inertia=40.0, front_unsprung_mass=20.0)
    urdf, plant = urdf_plant(model, **values)
    params = VehicleParameters(**values)
    found = joints(urdf)
    side = {"": 0.0, "left": 1.0, "right": -1.0}
    for corner in plant.corners:
        axle, _, lateral = corner.partition("_")
        x = values["front_axle_distance"] if axle == "front" else -values["rear_axle_distance"]
        y = side[lateral] * values[f"{axle}_track_width"] / 2
        for joint, z in ((f"road_{corner}", 0.0), (contract.wheel_corner_joint(corner), WHEEL_RADIUS_M)):
            assert np.allclose(xyz(found[joint], "origin"), [x, y, z]), joint
        body = xyz(found[contract.body_corner_joint(corner)], "origin")
        assert np.allclose(body[:2], [x, y])
    # The body rests twice the corners' mean static spring deflection above the wheel centres.
    deflection = np.mean([params.quarter_car(c.split("_")[0]).sprung_mass * STANDARD_GRAVITY
                          / getattr(params, f"{c.split('_')[0]}_suspension_stiffness") for c in plant.corners])
    height = xyz(found[contract.BODY_HEAVE], "origin")
    assert np.allclose(height, [0, 0, WHEEL_RADIUS_M + 2 * deflection])
    assert all(np.isclose(xyz(found[contract.body_corner_joint(c)], "origin")[2], height[2]) for c in plant.corners)
    body = next(link for link in ET.fromstring(urdf).iter("link") if link.get("name") == "body")
    size = [float(v) for v in body.find("visual/geometry/box").get("size").split()]
    assert math.isclose(size[0], params.wheelbase)
    mass = float(body.find("inertial/mass").get("value"))
    inertia = body.find("inertial/inertia")
    if model == "full":
        assert mass == 300.0 and float(inertia.get("ixx")) == 40.0 and float(inertia.get("iyy")) == 150.0
    else:  # the vehicle's left half
        assert mass == 150.0 and float(inertia.get("iyy")) == 75.0
    wheel = next(link for link in ET.fromstring(urdf).iter("link") if link.get("name") == f"wheel_{plant.corners[0]}")
    assert float(wheel.find("inertial/mass").get("value")) == 20.0


@pytest.mark.parametrize("model", ["half", "full"])
def test_the_body_chain_moves_the_corners_as_the_model_does(model):
    """Forward kinematics of heave, pitch (and roll) through the URDF's axes put each body corner where the
    model's geometry (y = G q, vehicles.py) says, to first order."""
    urdf, plant = urdf_plant(model)
    found = joints(urdf)
    layout = corner_layout(model, VehicleParameters())
    q = np.array([0.01, 0.002, -0.003][:len(layout.body_coordinates)])
    tree = UrdfTree.from_urdf(urdf)  # the bridge's /tf: each joint's origin, then its motion along or about its axis
    body = tree.pose("body", dict(zip(layout.body_coordinates, q)))
    heave = xyz(found[contract.BODY_HEAVE], "origin")
    for i, corner in enumerate(plant.corners):
        mount = xyz(found[contract.body_corner_joint(corner)], "origin")
        point = body.apply(mount - heave)  # the corner in the body's frame at rest, where the moved body puts it
        assert math.isclose(point[2] - mount[2], layout.geometry[i] @ q, abs_tol=1e-5), corner


@pytest.mark.parametrize("model", ["half", "full"])
def test_a_half_or_full_plant_publishes_its_urdf(module_domain, model):
    plant = subprocess.Popen(["ros2", "run", "quartercar_plant", "plant_node", "--ros-args", "-p", f"model:={model}",
                              "-p", "body_mass:=250.0"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert published_description(timeout_s=30) == vehicle_urdf(model, VehicleParameters(body_mass=250.0))
    finally:
        plant.terminate()
        plant.wait(10)


def test_robot_state_publishers_params_file_gives_the_urdf_to_rcl(tmp_path):
    """The params file `quartercar urdf --params-file` writes, read by rcl as robot_state_publisher would read it."""
    urdf = vehicle_urdf("full", VehicleParameters())
    path = tmp_path / "robot_description.yaml"
    path.write_text(state_publisher_params(urdf))
    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(path)], context=context)
    try:
        node = rclpy.create_node("robot_state_publisher", context=context)
        assert node.declare_parameter("robot_description", "").value == urdf
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
