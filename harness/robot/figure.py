"""Picture of the plant model drawn from the model's own geometry.

``python -m harness.robot.figure docs/img/model.png`` writes a 3-D stick figure of the
standing model (bodies, joints with their axes, the lumped upper body, COMs, the FSR contact
points, the platform and its pivot) and a top view of the support polygon with the COM
projection and the static tipping angles.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from harness.common.figures import figure_script, save_png
from harness.robot.nao import FSRS

if TYPE_CHECKING:
    from matplotlib.figure import Figure
from harness.robot.geometry import PlantGeometry, standing_geometry, tipping_angles


def joint_points(geo: PlantGeometry) -> dict[str, np.ndarray]:
    """World position of every joint at rest."""
    out = {}
    for name, j in geo.joints.items():
        child = geo.bodies[j.child]
        out[name] = child.com + child.rotation @ j.in_child
    return out


def draw(geo: PlantGeometry | None = None, path: str | Path | None = None) -> Figure:
    """Draw the figure; save it to ``path`` if given; return the matplotlib figure."""
    # a bare Figure (no pyplot): no backend is chosen or changed for the caller
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3-D projection)

    geo = geo or standing_geometry()
    joints = joint_points(geo)
    fig = Figure(figsize=(12.5, 6.4))
    grid = fig.add_gridspec(1, 3, width_ratios=[1.25, 1.0, 0.55])
    ax = fig.add_subplot(grid[0, 0], projection="3d")
    top = fig.add_subplot(grid[0, 1])
    note = fig.add_subplot(grid[0, 2])
    note.axis("off")

    # platform top surface (the platform frame's x-y plane) and its pivot
    xs = np.array([-0.08, 0.12])
    ys = np.array([-0.14, 0.14])
    X, Y = np.meshgrid(xs, ys)
    ax.plot_surface(X, Y, np.zeros_like(X), color="0.85", alpha=0.5, linewidth=0)
    ax.scatter([0], [0], [0], marker="+", s=120, color="k")
    ax.text(0.035, -0.14, -0.015, "+ pivot = platform origin", fontsize=7)

    torso = geo.bodies["torso"]
    for side, colour in (("L", "tab:blue"), ("R", "tab:red")):
        hip = joints[f"{side}HipRoll"]
        chain = [hip, joints[f"{side}KneePitch"], joints[f"{side}AnklePitch"]]
        pts = np.array(chain)
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color=colour, lw=3, ms=4)
        # pelvis: from the hip joint to the upper-body point mass
        seg = np.array([hip, geo.upper_body_com])
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], "-", color="0.3", lw=2)
        # foot: ankle to the four contact points, sole outline through them
        ankle = joints[f"{side}AnkleRoll"]
        fsr = np.array([geo.fsr_world[n] for n in FSRS if n[0] == side])
        for p in fsr:
            ax.plot([ankle[0], p[0]], [ankle[1], p[1]], [ankle[2], p[2]], "-", color=colour, lw=0.8)
        order = [0, 1, 3, 2, 0]  # FL, FR, RR, RL around the sole
        ax.plot(fsr[order, 0], fsr[order, 1], fsr[order, 2], "-", color=colour, lw=1.5)
        ax.scatter(fsr[:, 0], fsr[:, 1], fsr[:, 2], marker="v", s=40, color="k", depthshade=False)
        # joint axes (short arrows)
        for dof in ("HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll"):
            j = geo.joints[side + dof]
            a = geo.bodies[j.parent].rotation @ j.axis * 0.03
            p = joints[side + dof]
            ax.quiver(
                p[0], p[1], p[2], a[0], a[1], a[2], color="tab:green", lw=1, arrow_length_ratio=0.3
            )
    # body COMs (area ~ mass) and the lumped upper body
    for b in geo.bodies.values():
        if b.name == "torso":
            continue
        ax.scatter(*b.com, s=300 * b.mass, color="tab:orange", alpha=0.8, depthshade=False)
    ax.scatter(
        *geo.upper_body_com, s=300 * geo.upper_body_mass, color="tab:purple", depthshade=False
    )
    ax.text(
        *(geo.upper_body_com + np.array([0.0, 0.035, 0.015])),
        f"upper body {geo.upper_body_mass:.3f} kg\n(point mass)",
        fontsize=7,
    )
    com = geo.com
    ax.scatter(*com, s=80, marker="*", color="k", depthshade=False)
    ax.plot([com[0], com[0]], [com[1], com[1]], [0.0, com[2]], ":", color="k", lw=1)
    ax.text(com[0] + 0.01, com[1], com[2], f"COM h = {com[2] * 1e3:.1f} mm", fontsize=7)
    del torso
    ax.set_xlabel("x forward (m)")
    ax.set_ylabel("y left (m)")
    ax.set_zlabel("z up (m)")
    ax.set_xlim(-0.08, 0.12)
    ax.set_ylim(-0.14, 0.14)
    ax.set_zlim(-0.02, 0.42)
    ax.set_box_aspect((0.20, 0.28, 0.44))
    ax.set_xticks([-0.05, 0.0, 0.05, 0.1])
    ax.set_yticks([-0.1, 0.0, 0.1])
    ax.tick_params(labelsize=7)
    ax.view_init(elev=14, azim=-58)
    ax.set_title(
        "standing model: 11 bodies + platform\n"
        "green: joint axes, orange: link COMs (area ~ mass), triangles: FSR\n"
        "contacts, grey: pelvis to the upper-body point mass",
        fontsize=9,
    )

    # top view: support polygon, FSR points, COM projection, tipping angles
    hull = geo.support_polygon()
    closed = np.vstack([hull, hull[:1]])
    top.fill(closed[:, 0], closed[:, 1], color="0.9")
    top.plot(closed[:, 0], closed[:, 1], "-", color="0.5", lw=1)
    for side, colour in (("L", "tab:blue"), ("R", "tab:red")):
        fsr = np.array([geo.fsr_world[n] for n in FSRS if n[0] == side])
        top.plot(fsr[[0, 1, 3, 2, 0], 0], fsr[[0, 1, 3, 2, 0], 1], "-", color=colour)
        for n in FSRS:
            if n[0] == side:
                p = geo.fsr_world[n]
                top.plot(p[0], p[1], "v", color="k")
                top.annotate(n, (p[0], p[1]), textcoords="offset points", xytext=(4, 3), fontsize=7)
        ankle = joints[f"{side}AnkleRoll"]
        top.plot(ankle[0], ankle[1], "o", mfc="none", color=colour)
    top.plot(com[0], com[1], "*", color="k", ms=12)
    # distances d from the COM projection to the support edges (tipping levers)
    xs_f = [geo.fsr_world[n][0] for n in FSRS]
    ys_f = [geo.fsr_world[n][1] for n in FSRS]
    arrow = {"arrowstyle": "<->", "color": "tab:purple", "lw": 1}
    for x_end in (max(xs_f), min(xs_f)):
        top.annotate("", (x_end, com[1] + 0.004), (com[0], com[1] + 0.004), arrowprops=arrow)
    for y_end in (max(ys_f), min(ys_f)):
        top.annotate("", (com[0] + 0.004, y_end), (com[0] + 0.004, com[1]), arrowprops=arrow)
    top.annotate(
        f"COM ({com[0] * 1e3:.1f}, {com[1] * 1e3:.1f}) mm",
        (com[0], com[1]),
        textcoords="offset points",
        xytext=(8, -14),
        fontsize=8,
    )
    tips = {k: math.degrees(v) for k, v in tipping_angles(geo).items()}
    d = {
        "pitch+": max(xs_f) - com[0],
        "pitch-": com[0] - min(xs_f),
        "roll+": com[1] - min(ys_f),
        "roll-": max(ys_f) - com[1],
    }
    lines = ["static tipping angle", "atan(d/h),", f"h = {com[2] * 1e3:.1f} mm", ""]
    labels = {
        "pitch+": "pitch + (fwd)",
        "pitch-": "pitch - (back)",
        "roll+": "roll + (right)",
        "roll-": "roll - (left)",
    }
    for key, label in labels.items():
        lines.append(f"{label}")
        lines.append(f"  d = {d[key] * 1e3:.1f} mm: {tips[key]:.2f}°")
    lines += [
        "",
        f"total mass {sum(b.mass for b in geo.bodies.values()):.4f} kg",
        f"upper body {geo.upper_body_mass:.4f} kg",
        "purple arrows: d",
    ]
    note.text(0.0, 0.5, "\n".join(lines), fontsize=9, family="monospace", va="center")
    top.set_aspect("equal")
    top.set_xlim(-0.06, 0.10)
    top.set_ylim(-0.11, 0.11)
    top.set_xlabel("x forward (m)")
    top.set_ylabel("y left (m)")
    top.set_title("support polygon (FSR contact points), open circles: ankles", fontsize=9)
    top.grid(alpha=0.3)
    fig.tight_layout()
    if path is not None:
        save_png(fig, path, dpi=130, tight=False)
    return fig


if __name__ == "__main__":
    sys.exit(figure_script(draw, "draw the plant model", "docs/img/model.png"))
