"""NAO H25 V5 leg names and limits shared by the plant, the sensors and the controllers.

Numbers from the URDF ``nao_v50.urdf`` and Aldebaran's tables (docs/model.md); the plant reads the
masses, COMs and inertias from the URDF itself.
"""

from __future__ import annotations

JOINTS: tuple[str, ...] = (
    "LHipRoll",
    "LHipPitch",
    "LKneePitch",
    "LAnklePitch",
    "LAnkleRoll",
    "RHipRoll",
    "RHipPitch",
    "RKneePitch",
    "RAnklePitch",
    "RAnkleRoll",
)

# FSR contact names: foot (L/R) + front/rear (F/R) + left/right (L/R) of that foot.
FSRS: tuple[str, ...] = ("LFL", "LFR", "LRL", "LRR", "RFL", "RFR", "RRL", "RRR")

# Left-leg joint limits (rad) and speed limits (rad/s); the right leg is mirrored in roll.
JOINT_LIMITS_LEFT: dict[str, tuple[float, float]] = {
    "HipRoll": (-0.379, 0.790),
    "HipPitch": (-1.536, 0.484),
    "KneePitch": (-0.092, 2.113),
    "AnklePitch": (-1.189, 0.923),
    "AnkleRoll": (-0.398, 0.769),
}
SPEED_LIMITS: dict[str, float] = {
    "HipRoll": 4.16,
    "HipPitch": 6.40,
    "KneePitch": 6.40,
    "AnklePitch": 6.40,
    "AnkleRoll": 4.16,
}


def joint_limits(joint: str) -> tuple[float, float]:
    """Limits of a full joint name such as ``RAnkleRoll`` (roll limits mirrored on the right)."""
    side, dof = joint[0], joint[1:]
    lo, hi = JOINT_LIMITS_LEFT[dof]
    if side == "R" and dof.endswith("Roll"):
        return -hi, -lo
    return lo, hi


# Standing posture (rad): knee bent so that the hip-ankle distance is the paper's 0.2019 m,
# hip and ankle pitch share the bend so that the trunk stays upright and the soles flat
# (hip pitch + knee + ankle pitch = 0 exactly, or the soles would not be parallel to the
# trunk and the standing model would start with its feet tilted).
STANDING_POSTURE: dict[str, float] = {
    "LHipRoll": 0.0,
    "LHipPitch": -0.09925,
    "LKneePitch": 0.1985,
    "LAnklePitch": -0.09925,
    "LAnkleRoll": 0.0,
    "RHipRoll": 0.0,
    "RHipPitch": -0.09925,
    "RKneePitch": 0.1985,
    "RAnklePitch": -0.09925,
    "RAnkleRoll": 0.0,
}

# FSR positions (x forward, y left) in their own ankle frame, sole plane (m), from the URDF
# (``LFoot/FSR/*_sensor_fixedjoint`` and ``RFoot/...``). F/R = front/rear, L/R = left/right.
FSR_POSITIONS: dict[str, tuple[float, float]] = {
    "LFL": (0.07025, 0.0299),
    "LFR": (0.07025, -0.0231),
    "LRL": (-0.03025, 0.0299),
    "LRR": (-0.02965, -0.0191),
    "RFL": (0.07025, 0.0231),
    "RFR": (0.07025, -0.0299),
    "RRL": (-0.03025, 0.0191),
    "RRR": (-0.02965, -0.0299),
}
SOLE_BELOW_ANKLE = 0.04511  # m, sole plane below the ankle joint axis


# Platform frame: origin on the platform's top surface directly below the midpoint of the two
# ankle joints at the standing posture; x forward, y left, z up (normal of the top surface).
# The roll and pitch axes of the platform pass through this origin (the pivot) by default.
