"""The URDF: the joints the plant's topics name, the parameters' masses and inertias, rest heights from the spring."""
import xml.etree.ElementTree as ET

import pytest

from quartercar_plant.description import WHEEL_RADIUS_M, quarter_car_urdf
from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters


def parsed(params=QuarterCarParameters(), travel=0.5):
    return ET.fromstring(quarter_car_urdf(params, travel))


def test_the_joints_are_the_topics_names_prismatic_along_z_from_the_ground():
    joints = {j.get("name"): j for j in parsed().iter("joint")}
    assert set(joints) == {"road", "wheel", "body"}          # /plant/road and /plant/joint_states name these
    for name, joint in joints.items():
        assert joint.get("type") == "prismatic" and joint.find("axis").get("xyz") == "0 0 1"
        assert (joint.find("parent").get("link"), joint.find("child").get("link")) == ("ground", name)
        assert (joint.find("limit").get("lower"), joint.find("limit").get("upper")) == ("-0.5", "0.5")
    assert {link.get("name") for link in parsed().iter("link")} == {"ground", "road", "wheel", "body"}


def test_masses_inertias_and_rest_heights_follow_the_parameters():
    params = QuarterCarParameters(sprung_mass=250.0, unsprung_mass=40.0, suspension_stiffness=24500.0)
    robot = parsed(params)
    links = {link.get("name"): link for link in robot.iter("link")}
    assert float(links["body"].find("inertial/mass").get("value")) == 250.0
    assert float(links["wheel"].find("inertial/mass").get("value")) == 40.0
    body = links["body"].find("inertial/inertia")            # a 0.6 x 0.4 x 0.2 m box: m (y^2 + z^2) / 12 ...
    assert float(body.get("ixx")) == pytest.approx(250.0 * (0.4**2 + 0.2**2) / 12, rel=1e-5)
    assert float(body.get("izz")) == pytest.approx(250.0 * (0.6**2 + 0.4**2) / 12, rel=1e-5)
    wheel = links["wheel"].find("inertial/inertia")           # about its axle y: m r^2 / 2
    assert float(wheel.get("iyy")) == pytest.approx(40.0 * WHEEL_RADIUS_M**2 / 2, rel=1e-5)
    heights = {j.get("name"): float(j.find("origin").get("xyz").split()[2]) for j in robot.iter("joint")}
    assert heights["wheel"] == pytest.approx(WHEEL_RADIUS_M)
    assert heights["body"] - heights["wheel"] == pytest.approx(2 * 250.0 * STANDARD_GRAVITY / 24500.0, rel=1e-5)


def test_a_travel_that_is_not_positive_is_refused():
    with pytest.raises(ValueError, match="travel_m must be > 0"):
        quarter_car_urdf(QuarterCarParameters(), 0.0)
