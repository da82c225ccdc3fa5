"""The level-pelvis IK family (``ik = 1``): the paper's Eq. 1 in the closed double-support loop.

:func:`controller.ik.ik_targets` dispatches here for ``family = LEVEL``; this module holds
the geometry. (The other family, ``PARALLEL``, is the knees-fixed parallelogram of
:mod:`controller.ik`.)

**What an offset means.** o = [o_p, o_r] is the platform tilt (pitch, roll) that the posture
compensates: on a platform held at pitch o_p and roll o_r (``R = Rx(roll) Ry(pitch)``) the
IK posture of o has its pelvis level in the world and its upper body upright above the
standing centre of pressure. Hence o_p > 0 leans the legs backward and o_r > 0 leans them
to the left, as before, and a balance controller's offset follows the platform's angle.

**The posture** (derivation and figure in ``docs/model.md``, "Inverse kinematics"):

1. *Torso orientation.* The two legs are roll–pitch–pitch–pitch–roll chains whose feet are
   fixed flat on the platform. Each leg's three pitch axes are parallel, normal to the plane
   of that leg; at the hip that normal is perpendicular to the pelvis's forward axis, at the
   foot to the sole's. So a pelvis pitched against the soles forces both leg planes to be
   parallel, which needs equal ankle rolls (the paper's Δq_ARr = Δq_ALr) and a hip roll equal
   to the ankle roll. The reachable torso orientations are then R_t = Rx(φ) Ry(β) Rx(φ)
   (platform frame), with ankle roll = hip roll = −φ and the sum of a leg's pitch joints −β.
   φ and β follow in closed form from "the torso is upright on a platform tilted by o"
   (R_platform(o) R_t e_z = e_z): for pure roll φ = −o_r/2, for pure pitch β = −o_p.
2. *Torso position.* The standing torso is turned by R_t about the standing COM's
   projection on the sole plane (so that the upper body stays above it), moved along the
   legs' plane normal until both hips lie in their legs' planes (the closure of the loop),
   and lowered along the plane until the longer leg has its standing hip–ankle distance
   l_AH = 0.2019 m (a max of the two legs' needs rounded over REACH_ROUNDING, so that the
   knee that starts to bend as the roll passes zero does not jolt). The uphill leg is then
   shorter, and its knee and hip pitch follow
   from the law of cosines in its plane: Eq. 1's arccos terms, with the shortening that the
   closed loop dictates (2·l_HH·sin(φ) in pure roll) instead of l_HH·sin(Δq_Ar).
3. *Joint limits.* Where the posture of o would put a joint within LIMIT_MARGIN of its
   limits (platform front up while tilted in roll: the uphill ankle pitch), the trunk
   leans further into the slope about the upper body's COM (legs and pelvis move back under
   it) by the smallest angle that keeps every joint inside; where no lean helps, the offset
   is shortened toward zero to the last one a lean still makes feasible. This correction
   is computed exactly on a 1° grid of offsets and interpolated (:func:`correction`),
   so that the targets are continuous in o: a controller never sees a jump.
4. *Servo feedforward.* The plant's servos are springs (SERVO_STIFFNESS): a loaded joint
   stands short of its target by load/stiffness. Tilted far in roll the COM projects beyond
   the downhill foot's centre, that foot carries the weight and the uphill one nothing, and
   the legs' unequal deflections tilt the unloaded sole (0.56°–0.77° at 32° of roll and on
   both axes). The targets are therefore the posture plus −(static load − standing load) /
   stiffness per joint (:func:`static_loads`, on the correction's grid, interpolated): the
   servos then stand at the posture itself, and the zero offset is still the standing
   posture. :func:`level_posture` is the posture, :func:`level_targets` the targets.

Everything comes from the URDF the plant is built from (:mod:`harness.robot.geometry`); the
zero offset gives the standing posture exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from harness.robot.geometry import ARMS_DOWN, G
from harness.robot.nao import JOINTS, STANDING_POSTURE
from harness.robot.urdf import load_urdf, target_limits

# The widest offset the IK is asked for: beyond 45° no posture of this model stands.
OFFSET_BOUND = math.radians(45.0)
LEAN_MAX = 0.45  # rad, the largest extra trunk lean of step 3
# rad kept between a target and its joint limit: the servo deflects under load, and a target
# on the limit would lean on the mechanical end stop
LIMIT_MARGIN = 0.02
# m: the longer leg's reach is a rounded max of the two legs' (see posture); the downhill
# leg may straighten by half of it beyond the standing reach (its knee stays above 0.1 rad)
REACH_ROUNDING = 1.2e-3


@dataclass(frozen=True)
class LegGeometry:
    """What the IK needs of the model, platform frame at the standing posture (m)."""

    thigh: float  # hip–knee
    tibia: float  # knee–ankle
    hip: dict[str, np.ndarray]  # hip joint point in torso coordinates, per side
    ankle: dict[str, np.ndarray]  # ankle joint point, platform frame (fixed: the feet stay)
    torso: np.ndarray  # torso origin at the standing posture, platform frame
    pivot: np.ndarray  # standing COM projected on the sole plane
    upper_com: np.ndarray  # upper body's COM in torso coordinates
    reach: float  # standing hip–ankle distance l_AH


def _leg_geometry() -> LegGeometry:
    from harness.robot.geometry import standing_geometry

    urdf = load_urdf()
    geo = standing_geometry()
    torso = geo.bodies["torso"]
    # The torso body's reference point is its COM; its URDF frame origin sits at frame_origin
    # in body coordinates, and the torso is upright (body axes = platform axes) at rest.
    origin = torso.com + torso.rotation @ torso.frame_origin
    hip = {s: np.array(urdf.joint(f"{s}HipYawPitch").xyz, dtype=float) for s in "LR"}
    feet = {s: geo.bodies[f"{s}Foot"] for s in "LR"}
    ankle = {s: feet[s].com + feet[s].rotation @ geo.ankle_local[s] for s in "LR"}
    reach = {s: float(np.linalg.norm(origin + hip[s] - ankle[s])) for s in "LR"}
    return LegGeometry(
        thigh=float(np.linalg.norm(urdf.joint("LKneePitch").xyz)),
        tibia=float(np.linalg.norm(urdf.joint("LAnklePitch").xyz)),
        hip=hip,
        ankle=ankle,
        torso=origin,
        pivot=np.array([geo.com[0], geo.com[1], 0.0]),
        upper_com=geo.upper_body_com - origin,
        reach=min(reach.values()),
    )


LEG = _leg_geometry()


class _Backend:
    """The few functions the posture needs, for plain floats (one posture per servo step)
    or for NumPy arrays (the correction grid, thousands of postures at once)."""

    def __init__(self, lib: Any, minimum: Any, maximum: Any, where: Any) -> None:
        self.cos, self.sin, self.sqrt = lib.cos, lib.sin, lib.sqrt
        self.acos = lib.acos if lib is math else np.arccos
        self.atan2 = lib.atan2 if lib is math else np.arctan2
        self.hypot = lib.hypot
        self.minimum, self.maximum, self.where = minimum, maximum, where


FLOATS = _Backend(math, min, max, lambda c, a, b: a if c else b)
ARRAYS = _Backend(np, np.minimum, np.maximum, np.where)


def _rot_x(v: tuple, c: Any, s: Any) -> tuple:
    return v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]


def _rot_y(v: tuple, c: Any, s: Any) -> tuple:
    return c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]


def _add(a: tuple, b: tuple, k: Any = 1.0) -> tuple:
    return a[0] + k * b[0], a[1] + k * b[1], a[2] + k * b[2]


def _dot(a: tuple, b: tuple) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def torso_angles(offset_pitch: Any, offset_roll: Any, xp: _Backend = FLOATS) -> tuple[Any, Any]:
    """(φ, β) of R_t = Rx(φ) Ry(β) Rx(φ) that is upright on the platform tilted by the offset.

    With w = R_platform(o)ᵀ e_z, the torso's z axis in the platform frame, Rx(φ)ᵀ w must be
    Ry(β) Rx(φ) e_z = (cos φ sin β, −sin φ, cos φ cos β): the y row gives tan φ = −w_y/(1+w_z).
    """
    sp, cp = xp.sin(offset_pitch), xp.cos(offset_pitch)
    sr, cr = xp.sin(offset_roll), xp.cos(offset_roll)
    w = (-sp * cr, sr, cp * cr)
    phi = -xp.atan2(w[1], 1.0 + w[2])
    beta = xp.atan2(w[0], -xp.sin(phi) * w[1] + xp.cos(phi) * w[2])
    return phi, beta


def _vec(v: np.ndarray) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


# The model's numbers as plain floats: the IK runs at every servo step of a controller.
_A, _B = LEG.thigh, LEG.tibia
_HIP = {s: _vec(LEG.hip[s]) for s in "LR"}
_ANKLE = {s: _vec(LEG.ankle[s]) for s in "LR"}
_PIVOT = _vec(LEG.pivot)
_TORSO_ARM = _vec(LEG.torso - LEG.pivot)
_UPPER = _vec(LEG.upper_com)
_REACH2 = LEG.reach**2


def _leg_pitch(v: tuple, xp: _Backend) -> tuple[Any, Any]:
    """Knee and ankle pitch of a leg whose hip is at ``v`` from its ankle (platform frame)."""
    length = xp.minimum(xp.sqrt(_dot(v, v)), _A + _B)
    cos_inner = (_A * _A + _B * _B - length * length) / (2.0 * _A * _B)
    knee = math.pi - xp.acos(xp.maximum(-1.0, xp.minimum(1.0, cos_inner)))
    # the hip–ankle vector in the leg's plane: its lean, plus the knee triangle's angle
    lean = xp.atan2(v[0], xp.hypot(v[1], v[2]))
    triangle = xp.atan2(_A * xp.sin(knee), _B + _A * xp.cos(knee))
    return knee, -(lean + triangle)


def posture(phi: Any, beta: Any, lean: Any = 0.0, xp: _Backend = FLOATS) -> tuple:
    """The 10 joint angles (JOINTS order) of torso angles (φ, β) with an extra trunk lean.

    Steps 1-2 of the module text, and the lean of step 3; floats or arrays (``xp``).
    """
    cf, sf = xp.cos(phi), xp.sin(phi)
    beta = beta + lean
    cb, sb = xp.cos(beta), xp.sin(beta)

    def rotate(v: tuple) -> tuple:  # R_t = Rx(φ) Ry(β) Rx(φ), lean included
        return _rot_x(_rot_y(_rot_x(v, cf, sf), cb, sb), cf, sf)

    normal = (0.0 * cf, cf, sf)  # the legs' plane normal, Rx(φ) e_y
    if xp is ARRAYS or lean:
        # The lean turns the torso by `lean` about the plane normal through the upper body's
        # COM: Rx(φ) Ry(lean) Rx(−φ) Rx(φ) Ry(β) Rx(φ) = Rx(φ) Ry(β + lean) Rx(φ). The COM
        # point q is where the pivot turn of step 2 put it, so the torso origin is q − R u.
        cl, sl = xp.cos(beta - lean), xp.sin(beta - lean)
        q = _add(_PIVOT, _rot_x(_rot_y(_rot_x(_add(_TORSO_ARM, _UPPER), cf, sf), cl, sl), cf, sf))
        p = _add(q, rotate(_UPPER), -1.0)
    else:
        p = _add(_PIVOT, rotate(_TORSO_ARM))
    hips = {s: rotate(_HIP[s]) for s in "LR"}
    # closure: both hips in their legs' planes (one condition; the other leg then holds too)
    gap = _dot(_add(_add(p, hips["L"]), _ANKLE["L"], -1.0), normal)
    p = _add(p, normal, -gap)
    # lower along the plane until the longer leg has the standing reach
    z = rotate((0.0, 0.0, 1.0))
    down = _add(z, normal, -_dot(z, normal))
    down = _add((0.0, 0.0, 0.0), down, 1.0 / xp.sqrt(_dot(down, down)))
    needed = []  # per leg, the sink that gives it the standing reach (< 0: it would rise)
    for side in "LR":
        d = _add(_add(p, hips[side]), _ANKLE[side], -1.0)
        dz = _dot(d, down)
        needed.append(dz - xp.sqrt(xp.maximum(dz * dz - _dot(d, d) + _REACH2, 0.0)))
    # The longer leg sets the sink: max(s_L, s_R), rounded over REACH_ROUNDING. The exact
    # max has a kink where the uphill leg changes sides (roll through zero), and the knee
    # that starts to bend there jolts the contact forces (2.8 N in one step at 20°); rounded,
    # the downhill leg straightens by at most REACH_ROUNDING/2 beyond the standing reach.
    # Equal legs (pure pitch) are exact: (s + s + √(0 + w²) − w)/2 = s.
    gap_legs = needed[0] - needed[1]
    w = REACH_ROUNDING
    sink = 0.5 * (needed[0] + needed[1] + xp.sqrt(gap_legs * gap_legs + w * w) - w)
    p = _add(p, down, -sink)
    legs = {}
    for side in "LR":
        knee, ankle_pitch = _leg_pitch(_add(_add(p, hips[side]), _ANKLE[side], -1.0), xp)
        # HipRoll, HipPitch, KneePitch, AnklePitch, AnkleRoll (the JOINTS order per leg)
        legs[side] = (-phi, -beta - knee - ankle_pitch, knee, ankle_pitch, -phi)
    return (*legs["L"], *legs["R"])


LIMITS = target_limits()
_LOWER = tuple(LIMITS[j][0] for j in JOINTS)
_UPPER_LIMIT = tuple(LIMITS[j][1] for j in JOINTS)


def limit_margin(angles: tuple, xp: _Backend = FLOATS) -> Any:
    """Smallest distance (rad) of the joint angles (JOINTS order) inside their limits;
    negative outside."""
    out = None
    for q, lo, hi in zip(angles, _LOWER, _UPPER_LIMIT, strict=True):
        m = xp.minimum(q - lo, hi - q)
        out = m if out is None else xp.minimum(out, m)
    return out


def _lean_for(phi: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per posture, the smallest extra trunk lean that keeps every joint LIMIT_MARGIN inside
    its limits, and whether one exists (arrays).

    Scanned outward in steps of 0.05 rad, both signs at each step (the margin is not
    monotonic in the lean: too much of it runs the hip pitch into its limit), then bisected
    to 1e-6 rad within the first feasible step.
    """
    n = phi.shape[0]
    found = np.zeros(n)  # signed first feasible step, 0 while none
    for k in range(1, round(LEAN_MAX / 0.05) + 1):
        todo = np.flatnonzero(found == 0.0)
        if not todo.size:
            break
        for sign in (1.0, -1.0):
            lean = sign * 0.05 * k
            ok = limit_margin(posture(phi[todo], beta[todo], lean, ARRAYS), ARRAYS) >= LIMIT_MARGIN
            hit = todo[ok & (found[todo] == 0.0)]
            found[hit] = lean
    has = found != 0.0
    sign = np.sign(found[has])
    lo, hi = np.abs(found[has]) - 0.05, np.abs(found[has])  # infeasible at lo, feasible at hi
    ph, be = phi[has], beta[has]
    for _ in range(16):
        mid = 0.5 * (lo + hi)
        ok = limit_margin(posture(ph, be, sign * mid, ARRAYS), ARRAYS) >= LIMIT_MARGIN
        lo, hi = np.where(ok, lo, mid), np.where(ok, mid, hi)
    lean = np.zeros(n)
    lean[has] = sign * hi
    return lean, has


def exact_correction(
    offset_pitch: np.ndarray, offset_roll: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(scale, lean) of step 3 at each offset (arrays): the posture is that of scale·o with
    the lean."""
    p, r = np.asarray(offset_pitch, float), np.asarray(offset_roll, float)
    phi, beta = torso_angles(p, r, ARRAYS)
    scale, lean = np.ones(p.shape), np.zeros(p.shape)
    need = limit_margin(posture(phi, beta, 0.0, ARRAYS), ARRAYS) < LIMIT_MARGIN
    lean_need, leaned = _lean_for(phi[need], beta[need])
    lean[need] = lean_need
    # shorten the rest toward zero to the last offset that a lean can still make feasible
    rest = np.flatnonzero(need)[~leaned]
    if rest.size:
        pr, rr = p.ravel()[rest], r.ravel()[rest]
        lo, hi, lo_lean = np.zeros(rest.size), np.ones(rest.size), np.zeros(rest.size)
        for _ in range(14):  # scale to 6e-5
            mid = 0.5 * (lo + hi)
            phi, beta = torso_angles(pr * mid, rr * mid, ARRAYS)
            ok0 = limit_margin(posture(phi, beta, 0.0, ARRAYS), ARRAYS) >= LIMIT_MARGIN
            lean_mid, ok_lean = _lean_for(phi, beta)
            ok = ok0 | ok_lean
            lo_lean = np.where(ok, np.where(ok0, 0.0, lean_mid), lo_lean)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        scale.ravel()[rest], lean.ravel()[rest] = lo, lo_lean
    return scale, lean


def _axis_limit(axis: int, sign: float) -> float:
    """Largest |o| along one axis whose posture needs no step-3 correction (≤ OFFSET_BOUND)."""

    def ok(x: float) -> bool:
        o = [0.0, 0.0]
        o[axis] = sign * x
        return limit_margin(posture(*torso_angles(*o))) >= LIMIT_MARGIN

    if ok(OFFSET_BOUND):
        return OFFSET_BOUND
    lo, hi = 0.0, OFFSET_BOUND
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


# [[o_p_min, o_p_max], [o_r_min, o_r_max]]: per axis, the offsets whose IK posture keeps every
# joint within its limits with no correction (the hip roll caps roll, the ankle pitch pitch).
OFFSET_LIMITS = np.array(  # of this family
    [[-_axis_limit(axis, -1.0), _axis_limit(axis, 1.0)] for axis in (0, 1)], dtype=float
)


GRID_STEP = math.radians(1.0)  # rad, spacing of the grid on which step 3 is interpolated
_GRID_FIRST = [int(v) for v in np.floor(OFFSET_LIMITS[:, 0] / GRID_STEP)]  # its corner's index
_grid: tuple[list, list, list] | None = None


def correction_grid() -> tuple[np.ndarray, np.ndarray]:
    """Scale and lean of step 3 on the 1° grid covering OFFSET_LIMITS (computed once)."""
    global _grid
    if _grid is None:
        last = np.ceil(OFFSET_LIMITS[:, 1] / GRID_STEP).astype(int)
        i = np.arange(_GRID_FIRST[0], last[0] + 1)
        j = np.arange(_GRID_FIRST[1], last[1] + 1)
        P, R = np.meshgrid(i * GRID_STEP, j * GRID_STEP, indexing="ij")
        scale, lean = exact_correction(P, R)
        plain = (scale == 1.0) & (lean == 0.0)
        cells = plain[:-1, :-1] & plain[1:, :-1] & plain[:-1, 1:] & plain[1:, 1:]
        # Python lists: the per-step lookup indexes them faster than arrays
        _grid = (scale.tolist(), lean.tolist(), cells.tolist())
    return np.array(_grid[0]), np.array(_grid[1])


def correction(offset_pitch: float, offset_roll: float) -> tuple[float, float]:
    """(scale, lean) of step 3, bilinear between its exact values on a 1° grid of offsets.

    Exact at the grid points and continuous everywhere: the exact correction switches from
    "lean" to "shorten" at a boundary, and solving it per step would make the targets jump
    where the two meet.
    """
    if _grid is None:
        correction_grid()
    assert _grid is not None
    scale, lean, plain = _grid
    x = offset_pitch / GRID_STEP - _GRID_FIRST[0]
    y = offset_roll / GRID_STEP - _GRID_FIRST[1]
    i = min(max(math.floor(x), 0), len(plain) - 1)
    j = min(max(math.floor(y), 0), len(plain[0]) - 1)
    if plain[i][j]:
        return 1.0, 0.0
    fx, fy = x - i, y - j
    w = ((1 - fx) * (1 - fy), (1 - fx) * fy, fx * (1 - fy), fx * fy)
    cells = ((i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1))
    return (
        sum(wk * scale[a][b] for wk, (a, b) in zip(w, cells, strict=True)),
        sum(wk * lean[a][b] for wk, (a, b) in zip(w, cells, strict=True)),
    )


# ---- servo deflection feedforward ------------------------------------------------------------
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
        i = np.arange(_GRID_FIRST[0], last[0] + 1)
        j = np.arange(_GRID_FIRST[1], last[1] + 1)
        P, R = np.meshgrid(i * GRID_STEP, j * GRID_STEP, indexing="ij")
        p, r = (P * scale).ravel(), (R * scale).ravel()
        phi, beta = torso_angles(p, r, ARRAYS)
        angles = np.stack(posture(phi, beta, lean.ravel(), ARRAYS), 1)
        angles = np.clip(angles, _LOWER, _UPPER_LIMIT)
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
    x = offset_pitch / GRID_STEP - _GRID_FIRST[0]
    y = offset_roll / GRID_STEP - _GRID_FIRST[1]
    i = min(max(math.floor(x), 0), len(grid) - 2)
    j = min(max(math.floor(y), 0), len(grid[0]) - 2)
    fx, fy = x - i, y - j
    a, b, c, d = grid[i][j], grid[i][j + 1], grid[i + 1][j], grid[i + 1][j + 1]
    w = ((1 - fx) * (1 - fy), (1 - fx) * fy, fx * (1 - fy), fx * fy)
    return tuple(w[0] * a[k] + w[1] * b[k] + w[2] * c[k] + w[3] * d[k] for k in range(len(a)))


@lru_cache(maxsize=4096)
def _solve(offset_pitch: float, offset_roll: float) -> tuple[float, ...]:
    scale, lean = correction(offset_pitch, offset_roll)
    phi, beta = torso_angles(offset_pitch * scale, offset_roll * scale)
    angles = posture(phi, beta, lean)
    # between grid points the interpolated correction may leave a joint a little short of
    # its margin; the limits themselves are never crossed
    return tuple(
        min(max(q, lo), hi) for q, lo, hi in zip(angles, _LOWER, _UPPER_LIMIT, strict=True)
    )


def level_posture(offset_pitch: float, offset_roll: float) -> dict[str, float]:
    """The 10 joint angles (rad) of the posture of an offset already within
    :data:`OFFSET_LIMITS`: the geometry of steps 1-3, the loop closed exactly."""
    if offset_pitch == 0.0 and offset_roll == 0.0:
        return dict(STANDING_POSTURE)
    return dict(zip(JOINTS, _solve(float(offset_pitch), float(offset_roll)), strict=True))


@lru_cache(maxsize=4096)
def _targets(offset_pitch: float, offset_roll: float) -> tuple[float, ...]:
    angles = _solve(offset_pitch, offset_roll)
    ff = feedforward(offset_pitch, offset_roll)
    return tuple(
        min(max(q + f, lo), hi)
        for q, f, lo, hi in zip(angles, ff, _LOWER, _UPPER_LIMIT, strict=True)
    )


def level_targets(offset_pitch: float, offset_roll: float) -> dict[str, float]:
    """The 10 joint targets (rad) of an offset already within :data:`OFFSET_LIMITS`: its
    posture plus the servo feedforward, so that the loaded servos stand at the posture."""
    if offset_pitch == 0.0 and offset_roll == 0.0:
        return dict(STANDING_POSTURE)
    return dict(zip(JOINTS, _targets(float(offset_pitch), float(offset_roll)), strict=True))


def link_poses(targets: dict[str, float]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Pose (R, p) in the platform frame of every URDF link of a posture whose left sole
    lies flat where it stands (forward kinematics; used by the tests and the figure)."""
    from harness.robot.geometry import ARMS_DOWN

    urdf = load_urdf()
    angles = {**ARMS_DOWN, **STANDING_POSTURE}
    standing_sole = urdf.forward_kinematics("torso", angles)["l_sole"][1] + LEG.torso
    poses = urdf.forward_kinematics("torso", {**angles, **targets})
    R_sole, p_sole = poses["l_sole"]
    R0, p0 = R_sole.T, standing_sole - R_sole.T @ p_sole  # the torso in the platform frame
    return {link: (R0 @ R, p0 + R0 @ p) for link, (R, p) in poses.items()}
