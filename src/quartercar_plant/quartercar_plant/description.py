"""The quarter car as a URDF, for robot_state_publisher, RViz and Foxglove's 3D panel (no ROS imports).

Links: `ground` (the root, fixed), `road` (the road surface under the tire), `wheel` and `body`. Three prismatic
joints along z from the ground, named as in the plant's topics: `road` (/plant/road), `wheel` and `body`
(/plant/joint_states). The joints are the absolute displacements x3, x2 and x1 from static equilibrium, which is
what those topics carry, so the drawing moves as the plant does. The masses are the parameters'; the rest heights
come from them too: the wheel's centre one WHEEL_RADIUS_M above the road, the body twice the spring's static
deflection (Mb g / ks) above the wheel, so a stiffer spring draws a lower car. The limits are the plant's
divergence limit: the model is not valid beyond it.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters

WHEEL_RADIUS_M = 0.28     # drawing only: a Baja SAE tire is 0.58 m across; the model has no radius
WHEEL_WIDTH_M = 0.2
BODY_SIZE_M = (0.6, 0.4, 0.2)


def _origin(parent, z: float = 0.0) -> None:
    ET.SubElement(parent, "origin", xyz=f"0 0 {z:.6g}", rpy="0 0 0")


def solid_inertia(mass: float, shape: str, size: tuple[float, ...]) -> tuple[float, float, float]:
    """(ixx, iyy, izz) in kg m^2 of a uniform box (size x, y, z) or of a wheel: a cylinder (radius, width) whose
    axle is y."""
    if shape == "box":
        x, y, z = size
        return mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12
    radius, width = size
    across = mass * (3 * radius * radius + width * width) / 12
    return across, mass * radius * radius / 2, across


def _link(robot, name: str, mass: float | None = None, geometry: tuple[str, dict] | None = None,
          color: str = "0.5 0.5 0.5 1", roll: float = 0.0, inertia: tuple[float, float, float] = (0, 0, 0)) -> None:
    link = ET.SubElement(robot, "link", name=name)
    if mass is not None:
        inertial = ET.SubElement(link, "inertial")
        _origin(inertial)
        ET.SubElement(inertial, "mass", value=f"{mass:.6g}")
        ixx, iyy, izz = (f"{value:.6g}" for value in inertia)
        ET.SubElement(inertial, "inertia", ixx=ixx, ixy="0", ixz="0", iyy=iyy, iyz="0", izz=izz)
    if geometry is not None:
        visual = ET.SubElement(link, "visual")
        ET.SubElement(visual, "origin", xyz="0 0 0", rpy=f"{roll:.6g} 0 0")
        shape, attributes = geometry
        ET.SubElement(ET.SubElement(visual, "geometry"), shape, **attributes)
        ET.SubElement(ET.SubElement(visual, "material", name=f"{name}_color"), "color", rgba=color)


def _prismatic(robot, name: str, child: str, rest_height_m: float, travel_m: float) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type="prismatic")
    ET.SubElement(joint, "parent", link="ground")
    ET.SubElement(joint, "child", link=child)
    _origin(joint, rest_height_m)
    ET.SubElement(joint, "axis", xyz="0 0 1")
    ET.SubElement(joint, "limit", lower=f"{-travel_m:.6g}", upper=f"{travel_m:.6g}", effort="1e6", velocity="100")


def quarter_car_urdf(params: QuarterCarParameters, travel_m: float = 0.5) -> str:
    """The URDF (XML text) of a quarter car with these parameters; joints move +-travel_m (divergence_limit).

    >>> urdf = quarter_car_urdf(QuarterCarParameters())
    >>> urdf.startswith('<?xml') and '<joint name="body" type="prismatic">' in urdf
    True
    """
    if not travel_m > 0:
        raise ValueError(f"travel_m must be > 0, got {travel_m}")
    spring_static_m = params.sprung_mass * STANDARD_GRAVITY / params.suspension_stiffness
    robot = ET.Element("robot", name="quarter_car")
    _link(robot, "ground")
    _link(robot, "road", geometry=("box", {"size": "1 0.6 0.02"}), color="0.3 0.3 0.3 1")
    _link(robot, "wheel", params.unsprung_mass,
          ("cylinder", {"radius": f"{WHEEL_RADIUS_M:g}", "length": f"{WHEEL_WIDTH_M:g}"}), "0.1 0.1 0.1 1",
          roll=math.pi / 2,  # a URDF cylinder stands on z: the wheel's axle is y (REP 103)
          inertia=solid_inertia(params.unsprung_mass, "wheel", (WHEEL_RADIUS_M, WHEEL_WIDTH_M)))
    _link(robot, "body", params.sprung_mass, ("box", {"size": " ".join(f"{s:g}" for s in BODY_SIZE_M)}),
          "0.8 0.2 0.1 1", inertia=solid_inertia(params.sprung_mass, "box", BODY_SIZE_M))
    _prismatic(robot, "road", "road", 0.0, travel_m)
    _prismatic(robot, "wheel", "wheel", WHEEL_RADIUS_M, travel_m)
    _prismatic(robot, "body", "body", WHEEL_RADIUS_M + 2 * spring_static_m, travel_m)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
