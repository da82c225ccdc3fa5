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
4. *Servo feedforward* (:mod:`controller.ik_servo`): the targets add each joint's static
   load change over the servo stiffness, so that the loaded servos stand at the posture.
   :func:`level_posture` here is the posture, :func:`controller.ik_servo.level_targets`
   the targets.

Everything comes from the URDF the plant is built from (:mod:`harness.robot.geometry`); the
zero offset gives the standing posture exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from harness.robot.geometry import ARMS_DOWN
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
LOWER_LIMITS = tuple(LIMITS[j][0] for j in JOINTS)
UPPER_LIMITS = tuple(LIMITS[j][1] for j in JOINTS)


def limit_margin(angles: tuple, xp: _Backend = FLOATS) -> Any:
    """Smallest distance (rad) of the joint angles (JOINTS order) inside their limits;
    negative outside."""
    out = None
    for q, lo, hi in zip(angles, LOWER_LIMITS, UPPER_LIMITS, strict=True):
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
GRID_FIRST = [int(v) for v in np.floor(OFFSET_LIMITS[:, 0] / GRID_STEP)]  # its corner's index
_grid: tuple[list, list, list] | None = None


def correction_grid() -> tuple[np.ndarray, np.ndarray]:
    """Scale and lean of step 3 on the 1° grid covering OFFSET_LIMITS (computed once)."""
    global _grid
    if _grid is None:
        last = np.ceil(OFFSET_LIMITS[:, 1] / GRID_STEP).astype(int)
        i = np.arange(GRID_FIRST[0], last[0] + 1)
        j = np.arange(GRID_FIRST[1], last[1] + 1)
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
    x = offset_pitch / GRID_STEP - GRID_FIRST[0]
    y = offset_roll / GRID_STEP - GRID_FIRST[1]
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


@lru_cache(maxsize=4096)
def _solve(offset_pitch: float, offset_roll: float) -> tuple[float, ...]:
    scale, lean = correction(offset_pitch, offset_roll)
    phi, beta = torso_angles(offset_pitch * scale, offset_roll * scale)
    angles = posture(phi, beta, lean)
    # between grid points the interpolated correction may leave a joint a little short of
    # its margin; the limits themselves are never crossed
    return tuple(
        min(max(q, lo), hi) for q, lo, hi in zip(angles, LOWER_LIMITS, UPPER_LIMITS, strict=True)
    )


def level_posture(offset_pitch: float, offset_roll: float) -> dict[str, float]:
    """The 10 joint angles (rad) of the posture of an offset already within
    :data:`OFFSET_LIMITS`: the geometry of steps 1-3, the loop closed exactly."""
    if offset_pitch == 0.0 and offset_roll == 0.0:
        return dict(STANDING_POSTURE)
    return dict(zip(JOINTS, _solve(float(offset_pitch), float(offset_roll)), strict=True))


def link_poses(targets: dict[str, float]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Pose (R, p) in the platform frame of every URDF link of a posture whose left sole
    lies flat where it stands (forward kinematics; used by the tests and the figure)."""

    urdf = load_urdf()
    angles = {**ARMS_DOWN, **STANDING_POSTURE}
    standing_sole = urdf.forward_kinematics("torso", angles)["l_sole"][1] + LEG.torso
    poses = urdf.forward_kinematics("torso", {**angles, **targets})
    R_sole, p_sole = poses["l_sole"]
    R0, p0 = R_sole.T, standing_sole - R_sole.T @ p_sole  # the torso in the platform frame
    return {link: (R0 @ R, p0 + R0 @ p) for link, (R, p) in poses.items()}
