"""Picture of the level-pelvis IK (controller.ik_level) from forward kinematics of its postures.

``python -m controller.ik_figure docs/img/ik.png`` draws, in the world frame, the legs, the
pelvis and the upper body's COM of the IK postures of three platform tilts: 30° of roll
(front view), 38° of pitch front down (side view) and 30° of pitch front up with 30° of
roll (side view, where step 3's trunk lean keeps the uphill ankle inside its limit).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from controller.ik_level import LEG, correction, level_posture, link_poses
from harness.common.figures import figure_script, save_png
from harness.robot.initial import platform_rotation

if TYPE_CHECKING:
    from matplotlib.figure import Figure

CHAIN = ("Hip", "Tibia", "AnklePitch")  # hip joint, knee, ankle: the URDF links' origins
CASES = (
    ("roll 30°, front view", 30.0, 0.0, 1),
    ("pitch 38° (front down), side view", 0.0, 38.0, 0),
    ("pitch −30°, roll 30°, side view", 30.0, -30.0, 0),
)


def draw(path: str | Path | None = None) -> Figure:
    """Draw the figure; save it to ``path`` if given; return the matplotlib figure."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12.0, 4.8))
    axes = fig.subplots(1, len(CASES))
    for ax, (title, roll_deg, pitch_deg, axis) in zip(axes, CASES, strict=True):
        roll, pitch = math.radians(roll_deg), math.radians(pitch_deg)
        R = platform_rotation(roll, pitch)
        # the posture (what the loaded servos stand at), not the targets with their feedforward
        targets = level_posture(pitch, roll)
        poses = link_poses(targets)

        def world(p: np.ndarray, R: np.ndarray = R, axis: int = axis) -> tuple[float, float]:
            w = R @ p
            return float(w[axis]), float(w[2])

        # platform top, the vertical through the pivot
        edge = np.array([[-0.16, 0.0, 0.0], [0.16, 0.0, 0.0]])
        if axis == 1:
            edge = edge[:, [1, 0, 2]]
        xs, zs = zip(*(world(p) for p in edge), strict=True)
        ax.plot(xs, zs, "-", color="0.5", lw=4)
        px, pz = world(LEG.pivot)
        ax.plot([px, px], [pz, pz + 0.38], ":", color="k", lw=1)
        for side, colour in (("L", "tab:blue"), ("R", "tab:red")):
            pts = [world(poses[f"{side}{link}"][1]) for link in CHAIN]
            pts.append(world(poses[f"{side.lower()}_sole"][1]))
            x, z = zip(*pts, strict=True)
            ax.plot(x, z, "-o", color=colour, lw=3, ms=4, label=f"{side} leg")
        hips = [world(poses[f"{s}Hip"][1]) for s in "LR"]
        ax.plot(*zip(*hips, strict=True), "-", color="0.2", lw=3, label="pelvis")
        R_t, p_t = poses["torso"]
        upper = world(p_t + R_t @ LEG.upper_com)
        mid = np.mean(hips, axis=0)
        ax.plot([mid[0], upper[0]], [mid[1], upper[1]], "-", color="0.6", lw=2)
        ax.plot(*upper, "o", color="tab:purple", ms=12, label="upper-body COM")
        _, lean = correction(pitch, roll)
        knees = ", ".join(f"{s} {targets[f'{s}KneePitch']:.2f}" for s in "LR")
        text = f"knee (rad): {knees}"
        if lean:
            text += f"\ntrunk lean {math.degrees(lean):.1f}° (step 3)"
        ax.text(0.02, 0.02, text, transform=ax.transAxes, fontsize=8, va="bottom")
        ax.set_title(title, fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlim(-0.17, 0.17)
        ax.set_ylim(-0.12, 0.42)
        ax.set_xlabel(("x forward" if axis == 0 else "y left") + " (m, world)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("z up (m, world)")
    axes[0].legend(fontsize=7, loc="upper right")
    fig.suptitle(
        "Level-pelvis IK (ik = 1) of the platform's own tilt: pelvis level, upper body above "
        "the standing COM's projection (dotted), uphill leg shortened by its knee",
        fontsize=10,
    )
    fig.tight_layout()
    if path is not None:
        save_png(fig, path, dpi=120, tight=False)
    return fig


if __name__ == "__main__":
    sys.exit(figure_script(draw, "draw the IK postures", "docs/img/ik.png"))
