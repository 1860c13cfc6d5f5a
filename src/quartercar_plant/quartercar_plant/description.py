"""The plant as a URDF, for robot_state_publisher, RViz and Foxglove's 3D panel (no ROS imports).

Every joint is named as in the plant's topics (/plant/joint_states and /plant/road) and its value is what those
topics carry, a displacement (m) or angle (rad) from static equilibrium, so the drawing moves as the plant does.

Quarter car: links `ground` (the root, fixed), `road` (the road surface under the tire), `wheel` and `body`. Three
prismatic joints along z from the ground: `road`, `wheel` and `body`. The masses are the parameters'; the rest
heights come from them too: the wheel's centre one WHEEL_RADIUS_M above the road, the body twice the spring's static
deflection (Mb g / ks) above the wheel, so a stiffer spring draws a lower car. The limits are the plant's
divergence limit: the model is not valid beyond it.

Half and full car (vehicles.py; REP 103 axes, x forward, y left, z up): the body hangs from the ground by
`body_heave` (prismatic, z, at the centre of gravity), `body_pitch` (revolute about y: positive is nose down) and,
for the full car, `body_roll` (revolute about x: positive is left up); the chain's links are named after their
joints, its last one is `body`. At each corner, at x = +a (front) or -b (rear) and y = +-track/2 (the half car is
drawn in its pitch plane, y = 0), three prismatic joints along z from the ground: `body_<corner>` (the body over
the corner, a marker), `wheel_<corner>` and `road_<corner>`. The body rests twice the corners' mean static spring
deflection above the wheel centres; the angle limits are the divergence limit over the shortest lever arm.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from quartercar_common import contract
from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters
from quartercar_plant.stepping import LoopSettings
from quartercar_plant.vehicles import CORNERS, ModelSettings, VehicleParameters

WHEEL_RADIUS_M = 0.28     # drawing only: a Baja SAE tire is 0.58 m across; the model has no radius
WHEEL_WIDTH_M = 0.2
BODY_SIZE_M = (0.6, 0.4, 0.2)
CORNER_MARKER_RADIUS_M = 0.05
ROAD_PATCH_M = (0.6, 0.3, 0.02)


def _origin(parent, z: float = 0.0, x: float = 0.0, y: float = 0.0) -> None:
    ET.SubElement(parent, "origin", xyz=f"{x:.6g} {y:.6g} {z:.6g}", rpy="0 0 0")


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
          color: str = "0.5 0.5 0.5 1", roll: float = 0.0, inertia: tuple[float, float, float] = (0, 0, 0),
          visual_x: float = 0.0) -> None:
    link = ET.SubElement(robot, "link", name=name)
    if mass is not None:
        inertial = ET.SubElement(link, "inertial")
        _origin(inertial)
        ET.SubElement(inertial, "mass", value=f"{mass:.6g}")
        ixx, iyy, izz = (f"{value:.6g}" for value in inertia)
        ET.SubElement(inertial, "inertia", ixx=ixx, ixy="0", ixz="0", iyy=iyy, iyz="0", izz=izz)
    if geometry is not None:
        visual = ET.SubElement(link, "visual")
        ET.SubElement(visual, "origin", xyz=f"{visual_x:.6g} 0 0", rpy=f"{roll:.6g} 0 0")
        shape, attributes = geometry
        ET.SubElement(ET.SubElement(visual, "geometry"), shape, **attributes)
        ET.SubElement(ET.SubElement(visual, "material", name=f"{name}_color"), "color", rgba=color)


def _joint(robot, name: str, child: str, limit: float, kind: str = "prismatic", parent: str = "ground",
           xyz: tuple[float, float, float] = (0.0, 0.0, 0.0), axis: str = "0 0 1") -> None:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    _origin(joint, xyz[2], xyz[0], xyz[1])
    ET.SubElement(joint, "axis", xyz=axis)
    ET.SubElement(joint, "limit", lower=f"{-limit:.6g}", upper=f"{limit:.6g}", effort="1e6", velocity="100")


def _prismatic(robot, name: str, child: str, rest_height_m: float, travel_m: float) -> None:
    _joint(robot, name, child, travel_m, xyz=(0.0, 0.0, rest_height_m))


def _text(robot) -> str:
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def _wheel(robot, name: str, mass: float) -> None:
    _link(robot, name, mass, ("cylinder", {"radius": f"{WHEEL_RADIUS_M:g}", "length": f"{WHEEL_WIDTH_M:g}"}),
          "0.1 0.1 0.1 1", roll=math.pi / 2,  # a URDF cylinder stands on z: the wheel's axle is y (REP 103)
          inertia=solid_inertia(mass, "wheel", (WHEEL_RADIUS_M, WHEEL_WIDTH_M)))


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
    _wheel(robot, "wheel", params.unsprung_mass)
    _link(robot, "body", params.sprung_mass, ("box", {"size": " ".join(f"{s:g}" for s in BODY_SIZE_M)}),
          "0.8 0.2 0.1 1", inertia=solid_inertia(params.sprung_mass, "box", BODY_SIZE_M))
    _prismatic(robot, "road", "road", 0.0, travel_m)
    _prismatic(robot, "wheel", "wheel", WHEEL_RADIUS_M, travel_m)
    _prismatic(robot, "body", "body", WHEEL_RADIUS_M + 2 * spring_static_m, travel_m)
    return _text(robot)


def corner_positions(model: str, params: VehicleParameters) -> dict[str, tuple[float, float]]:
    """(x, y) in m of each corner from the centre of gravity: x = +a front, -b rear; y = +-track/2, left positive
    (the half car, a pitch-plane model, on y = 0)."""
    x = {"front": params.front_axle_distance, "rear": -params.rear_axle_distance}
    half_track = {"front": params.front_track_width / 2, "rear": params.rear_track_width / 2}
    out = {}
    for corner in CORNERS[model]:
        axle, _, side = corner.partition("_")
        out[corner] = (x[axle], {"": 0.0, "left": half_track[axle], "right": -half_track[axle]}[side])
    return out


def vehicle_urdf(model: str, params: VehicleParameters, travel_m: float = 0.5) -> str:
    """The URDF (XML text) of the half or full car with these parameters; corners move +-travel_m
    (divergence_limit), the body's angles +-travel_m over the shortest lever arm.

    >>> '<joint name="body_pitch" type="revolute">' in vehicle_urdf("half", VehicleParameters())
    True
    """
    if model not in ("half", "full"):
        raise ValueError(f"vehicle_urdf is for the half and full car, got model {model!r}")
    if not travel_m > 0:
        raise ValueError(f"travel_m must be > 0, got {travel_m}")
    corners = corner_positions(model, params)
    full = model == "full"
    deflections = [params.quarter_car(c.split("_")[0]).sprung_mass * STANDARD_GRAVITY
                   / getattr(params, f"{c.split('_')[0]}_suspension_stiffness") for c in corners]
    body_height = WHEEL_RADIUS_M + 2 * sum(deflections) / len(deflections)
    a, b = params.front_axle_distance, params.rear_axle_distance
    narrowest = min(params.front_track_width, params.rear_track_width)
    size = (a + b, narrowest - WHEEL_WIDTH_M if full else BODY_SIZE_M[1], BODY_SIZE_M[2])
    if size[1] <= 0:
        size = (size[0], BODY_SIZE_M[1], size[2])  # tracks narrower than a tire: drawn at the quarter car's width
    mass, pitch = (params.body_mass, params.pitch_inertia) if full else (params.body_mass / 2, params.pitch_inertia / 2)
    box = solid_inertia(mass, "box", size)
    inertia = (params.roll_inertia if full else box[0], pitch, box[2])  # the model's own, a box's about the others

    robot = ET.Element("robot", name=f"{model}_car")
    _link(robot, "ground")
    chain = [contract.BODY_HEAVE, contract.BODY_PITCH, *([contract.BODY_ROLL] if full else [])]
    links = [*chain[:-1], "body"]   # the chain's last link is the body itself
    for name in links[:-1]:
        _link(robot, name)
    _link(robot, "body", mass, ("box", {"size": " ".join(f"{s:.6g}" for s in size)}), "0.8 0.2 0.1 1",
          inertia=inertia, visual_x=(a - b) / 2)  # the box spans the axles; its link frame is the centre of gravity
    pitch_limit = min(math.pi / 2, travel_m / min(a, b))
    roll_limit = min(math.pi / 2, travel_m / (narrowest / 2))
    _joint(robot, contract.BODY_HEAVE, links[0], travel_m, xyz=(0.0, 0.0, body_height))
    _joint(robot, contract.BODY_PITCH, links[1], pitch_limit, "revolute", links[0], axis="0 1 0")
    if full:
        _joint(robot, contract.BODY_ROLL, links[2], roll_limit, "revolute", links[1], axis="1 0 0")
    for corner, (x, y) in corners.items():
        axle = corner.split("_")[0]
        body, wheel, road = (contract.body_corner_joint(corner), contract.wheel_corner_joint(corner),
                             f"{contract.ROAD_JOINT}_{corner}")
        _link(robot, body, geometry=("sphere", {"radius": f"{CORNER_MARKER_RADIUS_M:g}"}), color="0.8 0.2 0.1 1")
        _wheel(robot, wheel, getattr(params, f"{axle}_unsprung_mass"))
        _link(robot, road, geometry=("box", {"size": " ".join(f"{s:g}" for s in ROAD_PATCH_M)}), color="0.3 0.3 0.3 1")
        _joint(robot, road, road, travel_m, xyz=(x, y, 0.0))
        _joint(robot, wheel, wheel, travel_m, xyz=(x, y, WHEEL_RADIUS_M))
        _joint(robot, body, body, travel_m, xyz=(x, y, body_height))
    return _text(robot)


def robot_description(model: str, params: QuarterCarParameters | VehicleParameters, travel_m: float = 0.5) -> str:
    """The URDF of the plant integrating `model` (quarter, half or full) with these parameters."""
    return quarter_car_urdf(params, travel_m) if model == "quarter" else vehicle_urdf(model, params, travel_m)


def plant_robot_description(values: dict) -> str:
    """The URDF a plant publishes on /robot_description when its parameters are `values` (names as the plant
    declares them; the others at their defaults)."""
    model = ModelSettings.pick(values).model
    params = (QuarterCarParameters if model == "quarter" else VehicleParameters).pick(values)
    travel = values.get("divergence_limit", LoopSettings.spec("divergence_limit").default)
    return robot_description(model, params, float(travel))
