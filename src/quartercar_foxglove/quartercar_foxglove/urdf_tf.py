"""The bridge's /tf: what robot_state_publisher would publish for /robot_description fed the joint positions,
each joint's transform parent link -> child link (:class:`UrdfTree`, the URDF's forward kinematics).

No rclpy and no foxglove import here: the tests check it against hand-computed transforms without a ROS graph.
Apart from bridge_core because scipy's rotations are slow to import (the package README), and `quartercar
simulate` and `quartercar play`, which parse their --foxglove address with bridge_core, need not pay for them.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

MOVING_JOINTS = ("prismatic", "revolute", "continuous")
# kdl_parser (robot_state_publisher's) turns the multi-axis joints into fixed ones as well
FIXED_JOINTS = ("fixed", "floating", "planar")
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def quaternion_multiply(a, b) -> tuple[float, float, float, float]:
    """The Hamilton product a b of quaternions (x, y, z, w): rotate by b, then by a."""
    return tuple((Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat())


def axis_angle_quaternion(axis, angle: float) -> tuple[float, float, float, float]:
    """The rotation by angle (rad) about axis (any length but 0) as a quaternion (x, y, z, w)."""
    axis = np.asarray(axis, dtype=float)
    return tuple(Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_quat())


def rpy_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """A URDF origin's rpy: roll about x, then pitch about y, then yaw about z, all about the parent's fixed
    axes (R = Rz(yaw) Ry(pitch) Rx(roll); scipy's extrinsic "xyz")."""
    return tuple(Rotation.from_euler("xyz", (roll, pitch, yaw)).as_quat())


def rotate(q, v) -> tuple[float, float, float]:
    """The vector v (x, y, z) rotated by the unit quaternion q (x, y, z, w)."""
    return tuple(Rotation.from_quat(q).apply(v))


@dataclass(frozen=True)
class Transform:
    """Where the child frame is in the parent frame: a point p of the child is rotation p + translation in the
    parent (FrameTransform's and geometry_msgs/Transform's sense). Angles in rad, lengths in m."""
    parent: str
    child: str
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = IDENTITY  # x, y, z, w

    def apply(self, point) -> tuple[float, float, float]:
        """A point of the child frame in the parent frame."""
        turned = rotate(self.rotation, point)
        return tuple(t + p for t, p in zip(self.translation, turned))

    def then(self, inner: Transform) -> Transform:
        """self (a -> b) composed with inner (b -> c): a -> c."""
        return Transform(self.parent, inner.child, self.apply(inner.translation),
                         quaternion_multiply(self.rotation, inner.rotation))


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: its type, links, origin (xyz in m, rpy in rad) and axis (in the joint's frame)."""
    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)  # the URDF default
    mimic: tuple[str, float, float] | None = None       # (joint, multiplier, offset): q = m q_joint + offset

    def transform(self, position: float = 0.0) -> Transform:
        """parent -> child at this joint position (m or rad): origin, then the motion along or about the axis."""
        origin = rpy_quaternion(*self.rpy)
        if self.kind == "prismatic":
            shift = rotate(origin, tuple(a * position for a in self.axis))
            return Transform(self.parent, self.child, tuple(x + d for x, d in zip(self.xyz, shift)), origin)
        if self.kind in ("revolute", "continuous"):
            turn = axis_angle_quaternion(self.axis, position)
            return Transform(self.parent, self.child, self.xyz, quaternion_multiply(origin, turn))
        return Transform(self.parent, self.child, self.xyz, origin)


def _floats(element, attribute: str, default: tuple[float, float, float]) -> tuple[float, float, float]:
    text = element.get(attribute) if element is not None else None
    if text is None:
        return default
    values = tuple(float(v) for v in text.split())
    if len(values) != 3:
        raise ValueError(f"{attribute}={text!r}: three numbers expected")
    return values


class UrdfTree:
    """A URDF's joints, parsed once, and the transforms a robot_state_publisher would publish for it."""

    def __init__(self, joints: list[UrdfJoint], links: list[str] = ()):
        self.joints = {j.name: j for j in joints}
        self._by_child = {j.child: j for j in joints}
        # the link no joint moves: the first such link, else the first joint's parent
        candidates = [*links, *(j.parent for j in joints)]
        self.root = next((link for link in candidates if link not in self._by_child), "")
        self.moving = [j for j in joints if j.kind in MOVING_JOINTS]

    @classmethod
    def from_urdf(cls, text: str) -> UrdfTree:
        """Parse URDF XML text; ValueError when it is not XML, or a joint lacks its links or has a bad origin."""
        try:
            robot = ET.fromstring(text)
        except ET.ParseError as error:
            raise ValueError(f"not a URDF: {error}") from None
        joints = []
        for element in robot.iter("joint"):
            name, kind = element.get("name", ""), element.get("type", "")
            parent, child = element.find("parent"), element.find("child")
            if parent is None or child is None or not parent.get("link") or not child.get("link"):
                raise ValueError(f"joint {name!r}: a parent and a child link are required")
            origin, mimic = element.find("origin"), element.find("mimic")
            joints.append(UrdfJoint(
                name, kind, parent.get("link"), child.get("link"), _floats(origin, "xyz", (0.0, 0.0, 0.0)),
                _floats(origin, "rpy", (0.0, 0.0, 0.0)), _floats(element.find("axis"), "xyz", (1.0, 0.0, 0.0)),
                None if mimic is None else (mimic.get("joint", ""), float(mimic.get("multiplier", 1.0)),
                                            float(mimic.get("offset", 0.0)))))
        return cls(joints, [link.get("name", "") for link in robot.iter("link")])

    @staticmethod
    def position(joint: UrdfJoint, positions: Mapping[str, float]) -> float | None:
        """The joint's position from positions (by joint name), a mimic joint's from the joint it follows."""
        if joint.name in positions:
            return positions[joint.name]
        if joint.mimic is not None and joint.mimic[0] in positions:
            followed, multiplier, offset = joint.mimic
            return multiplier * positions[followed] + offset
        return None

    def fixed_transforms(self) -> list[Transform]:
        """The joints that never move (robot_state_publisher's /tf_static)."""
        return [j.transform() for j in self.joints.values() if j.kind in FIXED_JOINTS]

    def transforms(self, positions: Mapping[str, float]) -> list[Transform]:
        """Each moving joint's transform at the positions given, in the URDF's order; a joint without a position
        is left out, as robot_state_publisher leaves it out."""
        out = []
        for joint in self.moving:
            q = self.position(joint, positions)
            if q is not None:
                out.append(joint.transform(q))
        return out

    def pose(self, link: str, positions: Mapping[str, float]) -> Transform:
        """root -> link: the joints from the root down to the link composed, a moving joint without a position at
        0. KeyError for a link that is not in the tree, ValueError for a chain that loops."""
        chain = []
        while link != self.root:
            joint = self._by_child[link]
            chain.append(joint)
            link = joint.parent
            if len(chain) > len(self.joints):
                raise ValueError(f"the joints above {chain[0].child!r} form a loop")
        pose = Transform(self.root, self.root)
        for joint in reversed(chain):
            q = self.position(joint, positions) if joint.kind in MOVING_JOINTS else None
            pose = pose.then(joint.transform(q or 0.0))
        return pose


def stamped_transforms(tree: UrdfTree, samples) -> list[tuple[int, Transform]]:
    """(stamp in ns, transform) of the joints each sample names, at the sample's stamp: a sample starts
    (stamp_ns, names, positions), as JointStateFields does; a joint named twice takes the later sample's."""
    by_child: dict[str, tuple[int, Transform]] = {}
    for sample in samples:
        for transform in tree.transforms(dict(zip(sample[1], sample[2]))):
            by_child[transform.child] = (sample[0], transform)
    return list(by_child.values())
