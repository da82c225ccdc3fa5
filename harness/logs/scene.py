"""The robot and the platform in Foxglove's own schemas: transforms and a 3-D scene.

Messages are the published Foxglove protobuf schemas (``foxglove-schemas-protobuf``), so
Foxglove's 3-D panel draws them with no configuration and any protobuf reader can decode
them. Three channels join the JSON channels of :mod:`harness.logs.mcap_log`:

=====================  ==============================================================
``/tf``                ``foxglove.FrameTransforms`` every step: ``world`` to ``platform``
                       and to each of the 11 bodies (:mod:`harness.logs.poses`)
``/scene/robot``       ``foxglove.SceneUpdate`` once at the start: one entity per frame,
                       its id the frame's name, locked to that frame: boxes and spheres
                       sized from the URDF and the model (:func:`robot_entities`)
``/scene/markers``     ``foxglove.SceneUpdate`` every step: the FSR points, coloured and
                       sized by their force; the true, filtered and desired CoP and the
                       stable region, drawn on the platform's top surface
=====================  ==============================================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from harness.logs.poses import BODY_FRAMES, FRAMES, PLATFORM_FRAME, WORLD_FRAME
from harness.robot.geometry import G, PlantGeometry, standing_geometry
from harness.robot.nao import FSRS
from harness.trials.reward import STABLE_HALF_WIDTHS_M

TF_TOPIC = "/tf"
ROBOT_TOPIC = "/scene/robot"
MARKERS_TOPIC = "/scene/markers"

# Not in the model (the contact triangle is 2 m wide): a platform drawn 0.30 m square,
# 10 mm thick, large enough to hold both feet at any tilt the robot survives.
PLATFORM_SIZE_M = (0.30, 0.30, 0.01)
# A dot a millimetre above the platform's top so that the surface does not hide it.
ABOVE_TOP_M = 0.001

_RGBA = tuple[float, float, float, float]
PLATFORM_COLOUR: _RGBA = (0.62, 0.62, 0.62, 0.6)
SIDE_COLOUR: dict[str, _RGBA] = {"L": (0.12, 0.47, 0.71, 0.9), "R": (0.84, 0.15, 0.16, 0.9)}
TORSO_COLOUR: _RGBA = (0.30, 0.30, 0.30, 0.9)
COP_COLOURS: dict[str, _RGBA] = {
    "true": (0.0, 0.0, 0.0, 1.0),
    "filtered": (1.0, 0.5, 0.05, 1.0),
    "desired": (0.17, 0.63, 0.17, 1.0),
}


@dataclass(frozen=True)
class Box:
    """A box in its frame's coordinates: centre, edge lengths, colour."""

    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    colour: _RGBA


@dataclass(frozen=True)
class Ball:
    centre: tuple[float, float, float]
    diameter: float
    colour: _RGBA


def equivalent_box(mass: float, inertia: np.ndarray) -> np.ndarray:
    """Edge lengths of the uniform box with this mass and (diagonal) inertia about its COM:
    I_xx = m (b² + c²) / 12 and so on, solved for a, b, c."""
    d = np.diag(inertia)
    return np.sqrt(np.clip(6.0 * (d.sum() - 2.0 * d) / mass, 0.0, None))


def robot_shapes(geometry: PlantGeometry | None = None) -> dict[str, list[Box | Ball]]:
    """The drawn shapes of every frame, in that frame's coordinates (m).

    Each leg link is the uniform box with its URDF mass and the diagonal of its inertia in
    link axes (the off-diagonal terms are left out: a picture, not the dynamics), centred at
    its COM; the foot's box is moved up to stand on the sole plane. The torso body holds the
    lumped upper body: a bar between the hip joints, and above it a box centred on the point
    mass. The platform is a slab under its top surface."""
    geo = geometry or standing_geometry()
    shapes: dict[str, list[Box | Ball]] = {
        PLATFORM_FRAME: [Box((0.0, 0.0, -PLATFORM_SIZE_M[2] / 2), PLATFORM_SIZE_M, PLATFORM_COLOUR)]
    }
    for name in BODY_FRAMES:
        body = geo.bodies[name]
        if name == "torso":
            continue
        size = equivalent_box(body.mass, body.inertia)
        centre = np.zeros(3)
        if name.endswith("Foot"):
            sole_z = float(np.mean([geo.fsr_local[n][2] for n in FSRS if n[0] == name[0]]))
            centre[2] = sole_z + size[2] / 2
        shapes[name] = [Box(_t(centre), _t(size), SIDE_COLOUR[name[0]])]
    torso = geo.bodies["torso"]
    hips = [geo.joints[f"{s}HipRoll"].in_parent for s in "LR"]
    width = float(abs(hips[0][1] - hips[1][1]))
    pelvis = 0.5 * (hips[0] + hips[1])
    point_mass = torso.rotation.T @ (geo.upper_body_com - torso.com)
    bar = Box(_t(pelvis), (0.04, width + 0.04, 0.03), TORSO_COLOUR)
    # The upper body: a box whose centre is the point mass and whose bottom rests on the
    # pelvis bar (so a uniform box of that size has the model's upper-body COM).
    height = 2.0 * float(point_mass[2] - (pelvis[2] + 0.015))
    trunk = Box(_t(point_mass), (0.07, width + 0.04, height), TORSO_COLOUR)
    shapes["torso"] = [bar, trunk]
    return {frame: shapes[frame] for frame in FRAMES}


def _t(v: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _stamp(t_ns: int) -> Timestamp:
    return Timestamp(seconds=t_ns // 1_000_000_000, nanos=t_ns % 1_000_000_000)


def _colour(c: _RGBA) -> Color:
    return Color(r=c[0], g=c[1], b=c[2], a=c[3])


def _pose(centre: Sequence[float]) -> Pose:
    return Pose(
        position=Vector3(x=centre[0], y=centre[1], z=centre[2]),
        orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
    )


def _primitive(shape: Box | Ball) -> CubePrimitive | SpherePrimitive:
    if isinstance(shape, Box):
        sx, sy, sz = shape.size
        return CubePrimitive(
            pose=_pose(shape.centre), size=Vector3(x=sx, y=sy, z=sz), color=_colour(shape.colour)
        )
    d = shape.diameter
    return SpherePrimitive(
        pose=_pose(shape.centre), size=Vector3(x=d, y=d, z=d), color=_colour(shape.colour)
    )


def robot_scene(t_ns: int = 0, geometry: PlantGeometry | None = None) -> SceneUpdate:
    """One entity per frame (id = frame name), locked to its frame, never expiring."""
    entities = []
    for frame, shapes in robot_shapes(geometry).items():
        prims = [_primitive(s) for s in shapes]
        entities.append(
            SceneEntity(
                timestamp=_stamp(t_ns),
                frame_id=frame,
                id=frame,
                frame_locked=True,
                cubes=[p for p in prims if isinstance(p, CubePrimitive)],
                spheres=[p for p in prims if isinstance(p, SpherePrimitive)],
            )
        )
    return SceneUpdate(entities=entities)


def frame_transforms(t_ns: int, poses: np.ndarray) -> FrameTransforms:
    """``world`` to every frame of :data:`harness.logs.poses.FRAMES`; ``poses`` is (n_frames, 7):
    x, y, z, qw, qx, qy, qz per frame."""
    stamp = _stamp(t_ns)
    return FrameTransforms(
        transforms=[
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=WORLD_FRAME,
                child_frame_id=frame,
                translation=Vector3(x=p[0], y=p[1], z=p[2]),
                rotation=Quaternion(w=p[3], x=p[4], y=p[5], z=p[6]),
            )
            for frame, p in zip(FRAMES, poses.tolist(), strict=True)
        ]
    )


# The FSR dots grow from 4 mm to 16 mm and turn from blue to red as the force goes from 0 to a
# quarter of the robot's weight (a standing robot puts an eighth on each point).
FSR_MIN_DIAMETER_M = 0.004
FSR_MAX_DIAMETER_M = 0.016


def fsr_style(force: float, weight: float) -> tuple[float, _RGBA]:
    """Diameter (m) and colour of an FSR dot for a force (N)."""
    s = min(max(force / (weight / 4.0), 0.0), 1.0) if math.isfinite(force) else 0.0
    diameter = FSR_MIN_DIAMETER_M + s * (FSR_MAX_DIAMETER_M - FSR_MIN_DIAMETER_M)
    return diameter, (s, 0.15, 1.0 - s, 1.0)


def markers_scene(
    t_ns: int,
    fsr: Sequence[float],
    cops: dict[str, tuple[float, float]],
    geometry: PlantGeometry | None = None,
) -> SceneUpdate:
    """FSR points (in their foot's frame) and the CoPs with the stable region (platform).

    ``fsr``: the 8 forces in :data:`harness.robot.nao.FSRS` order (N); ``cops``: ``true``,
    ``filtered`` and ``desired`` CoP (x, y) in the platform frame (m), NaN when unknown."""
    geo = geometry or standing_geometry()
    weight = geo.total_mass * G
    stamp = _stamp(t_ns)
    entities = []
    for side in "LR":
        spheres = []
        for name, force in zip(FSRS, fsr, strict=True):
            if name[0] != side:
                continue
            diameter, colour = fsr_style(float(force), weight)
            spheres.append(_primitive(Ball(_t(geo.fsr_local[name]), diameter, colour)))
        entities.append(
            SceneEntity(
                timestamp=stamp,
                frame_id=f"{side}Foot",
                id=f"fsr_{side}",
                frame_locked=True,
                spheres=spheres,
            )
        )
    dots = []
    for label, (x, y) in cops.items():
        if math.isfinite(x) and math.isfinite(y):
            size = 0.010 if label == "true" else 0.007
            dots.append(_primitive(Ball((x, y, ABOVE_TOP_M), size, COP_COLOURS[label])))
    x_d, y_d = cops["desired"]
    hx, hy = STABLE_HALF_WIDTHS_M
    corners = [
        (x_d - hx, y_d - hy),
        (x_d + hx, y_d - hy),
        (x_d + hx, y_d + hy),
        (x_d - hx, y_d + hy),
    ]
    region = LinePrimitive(
        type=LinePrimitive.LINE_LOOP,
        pose=_pose((0.0, 0.0, 0.0)),
        thickness=0.002,
        scale_invariant=False,
        points=[Point3(x=x, y=y, z=ABOVE_TOP_M) for x, y in corners],
        color=_colour(COP_COLOURS["desired"]),
    )
    entities.append(
        SceneEntity(
            timestamp=stamp,
            frame_id=PLATFORM_FRAME,
            id="cop",
            frame_locked=True,
            spheres=dots,
            lines=[region],
        )
    )
    return SceneUpdate(entities=entities)
