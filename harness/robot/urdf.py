"""Reading the NAO description (``harness/robot/data/nao_v50.urdf``) and its forward kinematics.

The plant takes every mass, centre of mass, inertia, joint origin, joint axis and limit from
the URDF at run time, so that the numbers in the model are the numbers in the file. Only the
subset of URDF that the NAO file uses is read: links with ``<inertial>``, joints of type
``revolute`` and ``fixed`` with ``<origin xyz rpy>``, ``<axis>`` and ``<limit>``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from harness.common.errors import HarnessError

URDF_PATH = Path(__file__).resolve().parent / "data" / "nao_v50.urdf"


@dataclass(frozen=True)
class Inertial:
    """Mass properties of one link, in the link frame."""

    mass: float
    com: np.ndarray  # (3,) centre of mass in the link frame
    inertia: np.ndarray  # (3, 3) inertia tensor about the COM, link-frame axes


@dataclass(frozen=True)
class Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray  # (3,) joint origin in the parent frame
    rotation: np.ndarray  # (3, 3) origin rotation (from rpy)
    axis: np.ndarray  # (3,) unit axis in the joint frame (zero for fixed joints)
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf  # speed limit, rad/s
    effort: float = math.inf  # torque limit, N·m


@dataclass(frozen=True)
class Urdf:
    links: Mapping[str, Inertial | None]
    joints: Mapping[str, Joint]
    # child link -> joint that connects it to its parent
    parent_joint: Mapping[str, Joint] = field(default_factory=dict)

    def joint(self, name: str) -> Joint:
        try:
            return self.joints[name]
        except KeyError:
            raise HarnessError(f"URDF has no joint {name!r}") from None

    def inertial(self, link: str) -> Inertial:
        inertial = self.links.get(link)
        if inertial is None:
            raise HarnessError(f"URDF link {link!r} has no <inertial> element")
        return inertial

    def children(self, link: str) -> list[Joint]:
        return [j for j in self.joints.values() if j.parent == link]

    def subtree(self, link: str) -> list[str]:
        """``link`` and every link below it."""
        out = [link]
        for j in self.children(link):
            out.extend(self.subtree(j.child))
        return out

    def forward_kinematics(
        self,
        root: str,
        angles: Mapping[str, float],
        root_rotation: np.ndarray | None = None,
        root_position: np.ndarray | None = None,
    ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """World pose ``(R, p)`` of every link below ``root``; joints missing from
        ``angles`` are at zero."""
        R0 = np.eye(3) if root_rotation is None else np.asarray(root_rotation, float)
        p0 = np.zeros(3) if root_position is None else np.asarray(root_position, float)
        poses = {root: (R0, p0)}
        stack = [root]
        while stack:
            link = stack.pop()
            R, p = poses[link]
            for j in self.children(link):
                Rj = R @ j.rotation
                if j.type == "revolute":
                    Rj = Rj @ axis_rotation(j.axis, angles.get(j.name, 0.0))
                poses[j.child] = (Rj, p + R @ j.xyz)
                stack.append(j.child)
        return poses


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula for a unit axis."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _floats(text: str | None, n: int, what: str) -> np.ndarray:
    values = [float(v) for v in (text or "").split()]
    if len(values) != n:
        raise HarnessError(f"URDF {what} = {text!r}: expected {n} numbers")
    return np.array(values)


def parse_urdf(text: str) -> Urdf:
    root = ET.fromstring(text)
    links: dict[str, Inertial | None] = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            links[link.get("name", "")] = None
            continue
        mass = float(inertial.find("mass").get("value"))  # type: ignore[union-attr,arg-type]
        origin = inertial.find("origin")
        com = _floats(origin.get("xyz") if origin is not None else "0 0 0", 3, "inertial xyz")
        rpy = _floats(origin.get("rpy", "0 0 0") if origin is not None else "0 0 0", 3, "rpy")
        i = inertial.find("inertia")
        assert i is not None
        g = {k: float(i.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        tensor = np.array(
            [
                [g["ixx"], g["ixy"], g["ixz"]],
                [g["ixy"], g["iyy"], g["iyz"]],
                [g["ixz"], g["iyz"], g["izz"]],
            ]
        )
        # URDF gives the inertia in the inertial origin's frame: rotate it into the link frame.
        Ri = rpy_matrix(rpy)
        links[link.get("name", "")] = Inertial(mass, com, Ri @ tensor @ Ri.T)
    joints: dict[str, Joint] = {}
    for j in root.findall("joint"):
        origin = j.find("origin")
        xyz = _floats(origin.get("xyz", "0 0 0") if origin is not None else "0 0 0", 3, "xyz")
        rpy = _floats(origin.get("rpy", "0 0 0") if origin is not None else "0 0 0", 3, "rpy")
        axis_el = j.find("axis")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else "0 0 0", 3, "axis")
        norm = float(np.linalg.norm(axis))
        if norm > 0:
            axis = axis / norm
        limit = j.find("limit")
        kwargs = {}
        if limit is not None:
            for key in ("lower", "upper", "velocity", "effort"):
                if limit.get(key) is not None:
                    kwargs[key] = float(limit.get(key))  # type: ignore[arg-type]
        joints[j.get("name", "")] = Joint(
            name=j.get("name", ""),
            type=j.get("type", ""),
            parent=j.find("parent").get("link"),  # type: ignore[union-attr,arg-type]
            child=j.find("child").get("link"),  # type: ignore[union-attr,arg-type]
            xyz=xyz,
            rotation=rpy_matrix(rpy),
            axis=axis,
            **kwargs,
        )
    parent_joint = {j.child: j for j in joints.values()}
    return Urdf(links=links, joints=joints, parent_joint=parent_joint)


@cache
def load_urdf(path: Path = URDF_PATH) -> Urdf:
    """The parsed URDF (cached: the file is read once per process)."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise HarnessError(f"cannot read the robot description {str(path)!r}: {exc}") from None
    return parse_urdf(text)


def subtree_mass_com(
    urdf: Urdf, poses: Mapping[str, tuple[np.ndarray, np.ndarray]], links: list[str]
) -> tuple[float, np.ndarray]:
    """Total mass and world COM of ``links`` (links without inertial data are skipped)."""
    mass = 0.0
    moment = np.zeros(3)
    for name in links:
        inertial = urdf.links.get(name)
        if inertial is None:
            continue
        R, p = poses[name]
        mass += inertial.mass
        moment += inertial.mass * (p + R @ inertial.com)
    return mass, moment / mass


@cache
def target_limits() -> dict[str, tuple[float, float]]:
    """Per joint, the tighter of the NAO table's and the URDF's limits (they differ by up to
    3e-3 rad): a joint target within both is never clamped by the plant."""
    from harness.robot.nao import JOINTS, joint_limits

    urdf = load_urdf()
    out = {}
    for j in JOINTS:
        lo, hi = joint_limits(j)
        uj = urdf.joint(j)
        out[j] = (max(lo, uj.lower), min(hi, uj.upper))
    return out
