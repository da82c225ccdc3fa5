"""Step 4 of the level-pelvis IK (:mod:`controller.ik_level`): the servo feedforward.

The plant's position servos are springs: a loaded joint stands short of its target by
load/stiffness. Tilted far in roll the COM projects beyond the downhill foot's centre, that
foot carries the weight and the uphill one nothing, and the legs' unequal deflections tilt
the unloaded sole. The targets are therefore the posture plus −(static load − standing
load)/stiffness per joint (:func:`static_loads`, on the correction's 1° grid, interpolated):
the servos then stand at the posture itself, and the zero offset is still the standing
posture. Measurements in ``docs/decisions.md`` ("Controllers").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from controller.ik_level import (
    ARRAYS,
    GRID_FIRST,
    GRID_STEP,
    LEG,
    LOWER_LIMITS,
    OFFSET_LIMITS,
    UPPER_LIMITS,
    correction_grid,
    level_posture,
    posture,
    torso_angles,
)
from harness.robot.geometry import ARMS_DOWN, G
from harness.robot.nao import JOINTS, STANDING_POSTURE
from harness.robot.urdf import load_urdf

# The plant's position servos are springs (harness.robot.model.PlantSettings.servo_stiffness):
# under its static load a joint stands short of its target by load/stiffness. Tilted far, the
# COM's projection lies beyond the downhill foot's centre: that foot carries the weight, the
# uphill one almost nothing, and the two legs' unequal deflections (sums of 3 and −3 mrad in
# their pitch joints at 32° of roll) tilt the unloaded sole by 0.6–0.8°. The targets therefore
# add the change of each joint's static load from the standing posture, divided by the servo
# stiffness: the servos then reach the posture itself (the standing deflection is kept, so
# that the zero offset is still the standing posture).
SERVO_STIFFNESS = 300.0  # N·m/rad, the plant's default servo gain the feedforward assumes
_LEG_JOINTS = ("HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")


def _lumped(urdf: Any, link: str) -> tuple[float, np.ndarray]:
    """Mass and COM (link frame) of a link with its fixed-joint children."""
    inertial = urdf.links.get(link)
    mass = 0.0 if inertial is None else inertial.mass
    moment = np.zeros(3) if inertial is None else inertial.mass * inertial.com
    for j in urdf.children(link):
        if j.type == "fixed":
            m, c = _lumped(urdf, j.child)
            mass += m
            moment += m * (j.xyz + j.rotation @ c)
    return mass, (moment / mass if mass else np.zeros(3))


@dataclass(frozen=True)
class _Chain:
    """One leg from the torso: per joint (HipYawPitch, fixed at 0, then the five servos) its
    origin, origin rotation and axis, and the lumped mass and COM of the body it moves."""

    xyz: np.ndarray  # (6, 3)
    rotation: np.ndarray  # (6, 3, 3)
    axis: np.ndarray  # (6, 3)
    mass: np.ndarray  # (6,)
    com: np.ndarray  # (6, 3), child link frame
    sole: tuple[np.ndarray, np.ndarray]  # the sole frame in the last link's frame (R, p)
    fsr_centre: np.ndarray  # (3,) the foot's FSR centre, platform frame at rest


def _chains() -> tuple[dict[str, _Chain], float, np.ndarray]:
    """The legs' chains, and the mass and torso-frame COM of everything above them (torso,
    head, arms in ARMS_DOWN, both pelvis links: rigid with the torso)."""
    from harness.robot.geometry import ARMS_DOWN, standing_geometry
    from harness.robot.nao import FSRS

    urdf = load_urdf()
    geo = standing_geometry()
    chains, leg_links = {}, set()
    for s in "LR":
        joints = [urdf.joint(f"{s}HipYawPitch")] + [urdf.joint(s + j) for j in _LEG_JOINTS]
        parts = [_lumped(urdf, j.child) for j in joints]
        foot = joints[-1].child
        sole = next(j for j in urdf.children(foot) if j.child == f"{s.lower()}_sole")
        chains[s] = _Chain(
            xyz=np.array([j.xyz for j in joints]),
            rotation=np.array([j.rotation for j in joints]),
            axis=np.array([j.axis for j in joints]),
            mass=np.array([p[0] for p in parts]),
            com=np.array([p[1] for p in parts]),
            sole=(sole.rotation, sole.xyz),
            fsr_centre=np.mean([geo.fsr_world[n] for n in FSRS if n[0] == s], axis=0),
        )
        for j in joints[1:]:
            leg_links.update(urdf.subtree(j.child))
    poses = urdf.forward_kinematics("torso", ARMS_DOWN)
    upper = [link for link in poses if link not in leg_links and urdf.links.get(link)]
    mass = sum(urdf.links[link].mass for link in upper)
    moment = sum(
        urdf.links[link].mass * (poses[link][1] + poses[link][0] @ urdf.links[link].com)
        for link in upper
    )
    return chains, mass, moment / mass


_CHAINS, _UPPER_MASS, _UPPER_COM = _chains()
_STANDING_SOLE = (
    load_urdf().forward_kinematics("torso", {**ARMS_DOWN, **STANDING_POSTURE})["l_sole"][1]
    + LEG.torso
)


def _rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations by ``angle`` (N,) about a unit ``axis``."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def static_loads(
    angles: np.ndarray, offset_pitch: np.ndarray, offset_roll: np.ndarray
) -> np.ndarray:
    """Static servo torques (N, 10; JOINTS order) of postures ``angles`` (N, 10) standing on
    platforms tilted by the offsets (N,): the moments about each joint axis of the gravity
    of the links it carries and of its foot's contact forces.

    The double-support loop is statically indeterminate; the contact forces taken are those
    the plant's feet can carry: the normal load split between the feet by where the COM
    projects along gravity (all of it on the downhill foot, its centre of pressure there,
    once that projection lies beyond the foot's centre), the tangential loads (the plant pins
    each sole's centre in the platform plane) split so that the joint torques have the least
    sum of squares.
    """
    n = angles.shape[0]
    frames = {}
    for side, q0 in (("L", 0), ("R", 5)):
        ch = _CHAINS[side]
        R, p = np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3))
        pts, axes, coms = [], [], []
        for k in range(6):
            p = p + np.einsum("nij,j->ni", R, ch.xyz[k])
            R = R @ ch.rotation[k]
            if k:
                R = R @ _rodrigues(ch.axis[k], angles[:, q0 + k - 1])
            pts.append(p)
            axes.append(np.einsum("nij,j->ni", R, ch.axis[k]))
            coms.append(p + np.einsum("nij,j->ni", R, ch.com[k]))
        sole_R = R @ ch.sole[0]
        sole_p = p + np.einsum("nij,j->ni", R, ch.sole[1])
        frames[side] = (np.stack(pts, 1), np.stack(axes, 1), np.stack(coms, 1), sole_R, sole_p)
    # torso frame -> platform frame: the left sole lies flat where it stands (link_poses)
    R_sole, p_sole = frames["L"][3], frames["L"][4]
    R0 = np.transpose(R_sole, (0, 2, 1))
    p0 = _STANDING_SOLE - np.einsum("nij,nj->ni", R0, p_sole)

    def to_platform(v: np.ndarray) -> np.ndarray:  # (N, k, 3) points
        return np.einsum("nij,nkj->nki", R0, v) + p0[:, None, :]

    cr, sr = np.cos(offset_roll), np.sin(offset_roll)
    cp, sp = np.cos(offset_pitch), np.sin(offset_pitch)
    g = -G * np.stack([-sp * cr, sr, cp * cr], 1)  # gravity in the platform frame, (N, 3)
    masses, points = (
        [np.full(n, _UPPER_MASS)],
        [to_platform(_UPPER_COM[None, None, :].repeat(n, 0))[:, 0]],
    )
    legs = {}
    for side in "LR":
        pts, axes, coms = frames[side][:3]
        pts, coms = to_platform(pts[:, 1:]), to_platform(coms)
        axes = np.einsum("nij,nkj->nki", R0, axes[:, 1:])
        legs[side] = (pts, axes, coms)
        # body 0 (the pelvis link) is rigid with the torso and counted in the upper body
        masses += [np.full(n, m) for m in _CHAINS[side].mass[1:]]
        points += [coms[:, k] for k in range(1, 6)]
    mass = sum(masses)
    com = sum(m[:, None] * r for m, r in zip(masses, points, strict=True)) / mass[:, None]
    gravity = np.concatenate(  # the whole robot's gravity wrench about the origin (moment; force)
        [np.cross(com, mass[:, None] * g), mass[:, None] * g], 1
    )
    # the contact-independent part: gravity of the links each joint carries, and the
    # columns that map a foot wrench (moment about the origin; force) to the joint torques
    carried, jac = {}, {}
    for side in "LR":
        pts, axes, coms = legs[side]
        m = _CHAINS[side].mass
        t, cols = [], []
        for k in range(5):
            moment = sum(np.cross(coms[:, i] - pts[:, k], m[i] * g) for i in range(k + 1, 6))
            t.append(np.einsum("ni,ni->n", axes[:, k], moment))
            cols.append(np.concatenate([axes[:, k], np.cross(axes[:, k], -pts[:, k])], 1))
        carried[side], jac[side] = np.stack(t, 1), np.stack(cols, 2)  # (N, 5), (N, 6, 5)
    # the normal load of the left foot and its centre of pressure
    cop = com - (com[:, 2] / g[:, 2])[:, None] * g
    y_l, y_r = _CHAINS["L"].fsr_centre[1], _CHAINS["R"].fsr_centre[1]
    share = np.clip((cop[:, 1] - y_r) / (y_l - y_r), 0.0, 1.0)
    y_cop = np.where(share >= 1.0, cop[:, 1], y_l)
    normal = share * mass * -g[:, 2]
    zero = np.zeros(n)
    base = np.stack([y_cop * normal, -cop[:, 0] * normal, zero, zero, zero, normal], 1)
    centre_l, centre_r = _CHAINS["L"].fsr_centre, _CHAINS["R"].fsr_centre
    ex = np.array([0.0, 0.0, -centre_l[1], 1.0, 0.0, 0.0])  # a pin force along x on the left sole
    ey = np.array([0.0, 0.0, centre_l[0], 0.0, 1.0, 0.0])

    def torques(w_left: np.ndarray) -> np.ndarray:
        w_right = -gravity - w_left
        return np.concatenate(
            [
                carried["L"] + np.einsum("nik,ni->nk", jac["L"], w_left),
                carried["R"] + np.einsum("nik,ni->nk", jac["R"], w_right),
            ],
            1,
        )

    def yaw(w_left: np.ndarray) -> np.ndarray:  # the right foot's yaw moment its pin cannot carry
        w = -gravity - w_left
        return w[:, 2] - (centre_r[0] * w[:, 4] - centre_r[1] * w[:, 3])

    t0, r0 = torques(base), yaw(base)
    tx, ty = torques(base + ex) - t0, torques(base + ey) - t0
    rx, ry = yaw(base + ex) - r0, yaw(base + ey) - r0
    dot = lambda a, b: np.einsum("nk,nk->n", a, b)  # noqa: E731
    kkt = np.stack(
        [
            np.stack([dot(tx, tx), dot(tx, ty), rx], 1),
            np.stack([dot(tx, ty), dot(ty, ty), ry], 1),
            np.stack([rx, ry, zero], 1),
        ],
        1,
    )
    rhs = -np.stack([dot(tx, t0), dot(ty, t0), r0], 1)
    fx, fy, _ = np.linalg.solve(kkt, rhs[..., None])[..., 0].T
    return t0 + fx[:, None] * tx + fy[:, None] * ty


_FF_GRID: list | None = None


def feedforward_grid() -> np.ndarray:
    """The feedforward (rad, JOINTS order) on the correction's 1° grid (computed once):
    −(static load − standing load)/SERVO_STIFFNESS of each grid offset's posture."""
    global _FF_GRID
    if _FF_GRID is None:
        scale, lean = correction_grid()
        last = np.ceil(OFFSET_LIMITS[:, 1] / GRID_STEP).astype(int)
        i = np.arange(GRID_FIRST[0], last[0] + 1)
        j = np.arange(GRID_FIRST[1], last[1] + 1)
        P, R = np.meshgrid(i * GRID_STEP, j * GRID_STEP, indexing="ij")
        p, r = (P * scale).ravel(), (R * scale).ravel()
        phi, beta = torso_angles(p, r, ARRAYS)
        angles = np.stack(posture(phi, beta, lean.ravel(), ARRAYS), 1)
        angles = np.clip(angles, LOWER_LIMITS, UPPER_LIMITS)
        # the platform is at the grid offset itself (the posture may be of a shortened one)
        loads = static_loads(angles, P.ravel(), R.ravel())
        standing = np.array([[STANDING_POSTURE[q] for q in JOINTS]])
        loads0 = static_loads(standing, np.zeros(1), np.zeros(1))
        ff = -(loads - loads0) / SERVO_STIFFNESS
        _FF_GRID = ff.reshape((*P.shape, len(JOINTS))).tolist()
    return np.array(_FF_GRID)


def feedforward(offset_pitch: float, offset_roll: float) -> tuple[float, ...]:
    """The servo feedforward (rad, JOINTS order) at an offset, bilinear on its 1° grid."""
    if _FF_GRID is None:
        feedforward_grid()
    assert _FF_GRID is not None
    grid = _FF_GRID
    x = offset_pitch / GRID_STEP - GRID_FIRST[0]
    y = offset_roll / GRID_STEP - GRID_FIRST[1]
    i = min(max(math.floor(x), 0), len(grid) - 2)
    j = min(max(math.floor(y), 0), len(grid[0]) - 2)
    fx, fy = x - i, y - j
    a, b, c, d = grid[i][j], grid[i][j + 1], grid[i + 1][j], grid[i + 1][j + 1]
    w = ((1 - fx) * (1 - fy), (1 - fx) * fy, fx * (1 - fy), fx * fy)
    return tuple(w[0] * a[k] + w[1] * b[k] + w[2] * c[k] + w[3] * d[k] for k in range(len(a)))


@lru_cache(maxsize=4096)
def _targets(offset_pitch: float, offset_roll: float) -> tuple[float, ...]:
    posture_of = level_posture(offset_pitch, offset_roll)
    angles = [posture_of[j] for j in JOINTS]
    ff = feedforward(offset_pitch, offset_roll)
    return tuple(
        min(max(q + f, lo), hi)
        for q, f, lo, hi in zip(angles, ff, LOWER_LIMITS, UPPER_LIMITS, strict=True)
    )


def level_targets(offset_pitch: float, offset_roll: float) -> dict[str, float]:
    """The 10 joint targets (rad) of an offset already within :data:`OFFSET_LIMITS`: its
    posture plus the servo feedforward, so that the loaded servos stand at the posture."""
    if offset_pitch == 0.0 and offset_roll == 0.0:
        return dict(STANDING_POSTURE)
    return dict(zip(JOINTS, _targets(float(offset_pitch), float(offset_roll)), strict=True))
