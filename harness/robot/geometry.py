"""Geometry and mass properties of the plant's rigid bodies at the standing posture.

Pure NumPy, no Exudyn: the model builder, the figure and the tests all read the model's
geometry from here, so that an analytic check (tipping angle, COM projection) uses the same
numbers as the dynamics without running them.

Bodies (11 robot bodies + the platform):

* ``torso``: the upper body (torso, neck, head, both arms in :data:`ARMS_DOWN`) lumped into a
  point mass at its COM (the paper's inverted-pendulum assumption), rigidly joined with both
  pelvis links (``LPelvis``/``RPelvis``: the hip yaw-pitch joint is fixed at zero);
* per leg: ``Hip`` (hip-roll link), ``Thigh``, ``Tibia``, ``AnklePitch`` (ankle link), ``Foot``
  (``l_ankle``/``r_ankle``): URDF masses, COMs and inertias.

Frames: world x forward, y left, z up. At rest the platform frame coincides with the world
frame: its origin is on the platform's top surface below the midpoint of the ankle joints, and
both soles lie flat on it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache

import numpy as np

from harness.robot.nao import FSRS, JOINTS, STANDING_POSTURE
from harness.robot.urdf import Urdf, load_urdf, subtree_mass_com

G = 9.81  # m/s², standard value used throughout the harness

# Arms hanging down along the body (shoulder pitch 90°, a little roll outward, elbows as
# straight as their limit allows): the posture that fixes the lumped upper-body COM. The
# arm joints are not simulated; this only places the arms' mass.
ARMS_DOWN: dict[str, float] = {
    "LShoulderPitch": math.pi / 2,
    "RShoulderPitch": math.pi / 2,
    "LShoulderRoll": 0.1,
    "RShoulderRoll": -0.1,
    "LElbowRoll": -0.0349,
    "RElbowRoll": 0.0349,
}

# model body -> URDF link, per side; the leg joint that moves each body relative to its parent
LEG_LINKS: dict[str, tuple[str, str]] = {
    "Hip": ("LHip", "RHip"),
    "Thigh": ("LThigh", "RThigh"),
    "Tibia": ("LTibia", "RTibia"),
    "AnklePitch": ("LAnklePitch", "RAnklePitch"),
    "Foot": ("l_ankle", "r_ankle"),
}
LEG_BODY_OF_JOINT: dict[str, str] = {
    "HipRoll": "Hip",
    "HipPitch": "Thigh",
    "KneePitch": "Tibia",
    "AnklePitch": "AnklePitch",
    "AnkleRoll": "Foot",
}
PARENT_BODY: dict[str, str] = {
    "Hip": "torso",
    "Thigh": "Hip",
    "Tibia": "Thigh",
    "AnklePitch": "Tibia",
    "Foot": "AnklePitch",
}
# URDF names of the FSR frames (FSRS order)
FSR_FRAMES: dict[str, str] = {
    "LFL": "LFsrFL_frame",
    "LFR": "LFsrFR_frame",
    "LRL": "LFsrRL_frame",
    "LRR": "LFsrRR_frame",
    "RFL": "RFsrFL_frame",
    "RFR": "RFsrFR_frame",
    "RRL": "RFsrRL_frame",
    "RRR": "RFsrRR_frame",
}


@dataclass(frozen=True)
class Body:
    """One rigid body of the model at the standing posture (world = platform frame)."""

    name: str
    mass: float
    inertia: np.ndarray  # (3, 3) about the COM, body axes
    com: np.ndarray  # (3,) COM in the world at rest; the body's reference point
    rotation: np.ndarray  # (3, 3) body axes in the world at rest (= the URDF link frame)
    frame_origin: np.ndarray  # (3,) URDF link-frame origin in body coordinates (= -COM)


@dataclass(frozen=True)
class JointGeometry:
    name: str  # e.g. "LHipRoll"
    parent: str  # body names
    child: str
    axis: np.ndarray  # (3,) unit axis, the same in the parent and in the child body frame
    in_parent: np.ndarray  # (3,) joint point in parent body coordinates
    in_child: np.ndarray  # (3,) joint point in child body coordinates
    angle0: float  # joint angle of the standing posture
    lower: float
    upper: float
    velocity: float  # speed limit, rad/s
    effort: float  # torque limit, N·m


@dataclass(frozen=True)
class PlantGeometry:
    bodies: dict[str, Body]  # robot bodies only, in build order
    joints: dict[str, JointGeometry]  # JOINTS order
    fsr_local: dict[str, np.ndarray]  # FSR point in its foot body coordinates (sole plane)
    fsr_world: dict[str, np.ndarray]  # FSR point in the world at rest
    ankle_local: dict[str, np.ndarray]  # ankle-frame origin in foot body coordinates, per side
    upper_body_mass: float
    upper_body_com: np.ndarray  # world, at rest
    total_mass: float

    @property
    def com(self) -> np.ndarray:
        """Whole-robot COM at rest (world = platform frame)."""
        m = sum(b.mass for b in self.bodies.values())
        total: np.ndarray = sum((b.mass * b.com for b in self.bodies.values()), np.zeros(3))
        return total / m

    def support_polygon(self) -> np.ndarray:
        """Convex hull (counter-clockwise, x-y) of the eight FSR points at rest."""
        return convex_hull(np.array([self.fsr_world[n][:2] for n in FSRS]))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain; returns the hull counter-clockwise."""
    pts = sorted({(float(x), float(y)) for x, y in points})

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _merge(
    parts: list[tuple[float, np.ndarray, np.ndarray]],
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia about the COM of rigidly joined parts (mass, com, inertia@com),
    all in one frame."""
    m = float(sum(p[0] for p in parts))
    c: np.ndarray = sum((p[0] * p[1] for p in parts), np.zeros(3)) / m
    inertia = np.zeros((3, 3))
    for mi, ci, Ii in parts:
        r = ci - c
        inertia += Ii + mi * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return m, c, inertia


def build_geometry(
    posture: Mapping[str, float] | None = None, urdf: Urdf | None = None
) -> PlantGeometry:
    """The model's bodies at ``posture`` (default: :data:`harness.robot.nao.STANDING_POSTURE`)
    with both soles flat on the level platform and the ankle midpoint above its origin."""
    urdf = urdf or load_urdf()
    posture = dict(STANDING_POSTURE if posture is None else posture)
    angles = {**ARMS_DOWN, **posture}
    # Torso upright; its height follows from the soles (which must be parallel to the torso).
    poses = urdf.forward_kinematics("torso", angles)
    for side in ("l", "r"):
        R_sole = poses[f"{side}_sole"][0]
        if not np.allclose(R_sole, np.eye(3), atol=1e-9):
            raise ValueError(
                f"posture leaves the {side} sole tilted against the torso: "
                "hip pitch + knee + ankle pitch and hip roll + ankle roll must sum to zero"
            )
    ankle_mid = 0.5 * (poses["l_ankle"][1] + poses["r_ankle"][1])
    sole_z = 0.5 * (poses["l_sole"][1][2] + poses["r_sole"][1][2])
    shift = -np.array([ankle_mid[0], ankle_mid[1], sole_z])
    poses = {k: (R, p + shift) for k, (R, p) in poses.items()}

    legs = set(urdf.subtree("LPelvis")) | set(urdf.subtree("RPelvis"))
    upper_links = [name for name in urdf.subtree("torso") if name not in legs]
    upper_mass, upper_com = subtree_mass_com(urdf, poses, upper_links)

    bodies: dict[str, Body] = {}

    def add(name: str, parts: list[tuple[float, np.ndarray, np.ndarray]], link: str) -> None:
        R, p = poses[link]
        m, c, inertia_world = _merge(parts)
        bodies[name] = Body(
            name=name,
            mass=m,
            inertia=R.T @ inertia_world @ R,
            com=c,
            rotation=R,
            frame_origin=R.T @ (p - c),
        )

    def link_part(link: str) -> tuple[float, np.ndarray, np.ndarray]:
        inertial = urdf.inertial(link)
        R, p = poses[link]
        return inertial.mass, p + R @ inertial.com, R @ inertial.inertia @ R.T

    # Upper body: a point mass (no rotational inertia of its own), plus the pelvis links.
    add(
        "torso",
        [(upper_mass, upper_com, np.zeros((3, 3))), link_part("LPelvis"), link_part("RPelvis")],
        "torso",
    )
    for i, side in enumerate("LR"):
        for body, links in LEG_LINKS.items():
            add(side + body, [link_part(links[i])], links[i])

    joints: dict[str, JointGeometry] = {}
    for name in JOINTS:
        side, dof = name[0], name[1:]
        uj = urdf.joint(name)
        child = side + LEG_BODY_OF_JOINT[dof]
        parent_kind = PARENT_BODY[LEG_BODY_OF_JOINT[dof]]
        parent = parent_kind if parent_kind == "torso" else side + parent_kind
        Rc, pc = poses[uj.child]
        pb, cb = bodies[parent], bodies[child]
        # The joint point is the child's link origin; its axis is fixed in both link frames
        # (URDF origins of the leg joints carry no rotation), expressed here in body axes.
        axis_world = Rc @ uj.axis
        joints[name] = JointGeometry(
            name=name,
            parent=parent,
            child=child,
            axis=pb.rotation.T @ axis_world,
            in_parent=pb.rotation.T @ (pc - pb.com),
            in_child=cb.rotation.T @ (pc - cb.com),
            angle0=float(angles.get(name, 0.0)),
            lower=uj.lower,
            upper=uj.upper,
            velocity=uj.velocity,
            effort=uj.effort,
        )

    fsr_local: dict[str, np.ndarray] = {}
    fsr_world: dict[str, np.ndarray] = {}
    for name in FSRS:
        foot = bodies[name[0] + "Foot"]
        p = poses[FSR_FRAMES[name]][1]
        fsr_world[name] = p
        fsr_local[name] = foot.rotation.T @ (p - foot.com)
    ankle_local = {side: bodies[side + "Foot"].frame_origin for side in "LR"}
    total = sum(i.mass for i in urdf.links.values() if i is not None)
    return PlantGeometry(
        bodies=bodies,
        joints=joints,
        fsr_local=fsr_local,
        fsr_world=fsr_world,
        ankle_local=ankle_local,
        upper_body_mass=upper_mass,
        upper_body_com=upper_com,
        total_mass=total,
    )


@cache
def standing_geometry() -> PlantGeometry:
    """:func:`build_geometry` at the standing posture (cached)."""
    return build_geometry()


def tipping_angles(geometry: PlantGeometry | None = None) -> dict[str, float]:
    """Quasi-static tipping angles (rad) of the rigid standing robot, atan(d/h).

    d: horizontal distance from the COM to the support edge (the FSR points' hull) in the
    tipping direction, h: COM height above the sole, both at rest. Keys: the platform motion
    that tips the robot: ``pitch+`` (platform pitch positive: front edge down, robot tips
    forward), ``pitch-``, ``roll+`` (left side up: tips to the right), ``roll-``.
    """
    geo = geometry or standing_geometry()
    com = geo.com
    xs = [p[0] for p in geo.fsr_world.values()]
    ys = [p[1] for p in geo.fsr_world.values()]
    h = com[2] - float(np.mean([p[2] for p in geo.fsr_world.values()]))
    return {
        "pitch+": math.atan2(max(xs) - com[0], h),
        "pitch-": math.atan2(com[0] - min(xs), h),
        "roll+": math.atan2(com[1] - min(ys), h),
        "roll-": math.atan2(max(ys) - com[1], h),
    }
