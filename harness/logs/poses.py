"""Poses of the platform and of every plant body at each communication point of a trial.

The plant's bodies are Exudyn ``NodeRigidBodyRxyz`` nodes: six coordinates each, the
displacement of the body's reference point (its COM) and the Tait-Bryan xyz angles, so
that R = Rx(a)·Ry(b)·Rz(c) (:func:`harness.robot.model.rotxyz`). A
:class:`PoseRecorder` keeps a copy of the plant's ODE2 coordinate vector per recorded
step (one call, about a microsecond) and turns them into positions and quaternions once,
vectorized, after the run: reading each node's pose through Exudyn at every step would
cost 24 item calls per step. :class:`PoseTrial` is a :class:`~harness.trials.trial.Trial` that
records them and adds them to its time series as ``pose_<frame>_{x,y,z}_m`` and
``pose_<frame>_q{w,x,y,z}`` columns (world frame: x forward, y left, z up).

Frames: ``platform`` (the platform frame: origin on the top surface, at rest the world
frame; with the default pivot this is the platform body's own pose) and the 11 robot bodies
by their model names (``torso``, ``LHip`` ... ``RFoot``), each at its COM with the URDF
link's axes, which is the pose of the plant's body.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from harness.robot.geometry import standing_geometry
from harness.trials.trial import Trial, TrialResult

if TYPE_CHECKING:
    from harness.robot.plant import PlantComponent
    from harness.trials.scenario import Scenario

PLATFORM_FRAME = "platform"
WORLD_FRAME = "world"
# Robot bodies in the model's build order, then the platform.
BODY_FRAMES: tuple[str, ...] = tuple(standing_geometry().bodies)
FRAMES: tuple[str, ...] = (PLATFORM_FRAME, *BODY_FRAMES)
POSE_FIELDS: tuple[str, ...] = ("x_m", "y_m", "z_m", "qw", "qx", "qy", "qz")


def pose_columns(frame: str) -> list[str]:
    """The time-series columns of one frame's pose: position (m), then quaternion w, x, y, z."""
    return [f"pose_{frame}_{f}" for f in POSE_FIELDS]


def has_poses(frame: pd.DataFrame) -> bool:
    """Whether a trial's time series carries the pose columns of every frame."""
    return all(c in frame.columns for name in FRAMES for c in pose_columns(name))


def quaternion_xyz(angles: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of R = Rx(a)·Ry(b)·Rz(c) for rows of (a, b, c).

    The product of the three axis quaternions, with no matrix in between (so no branch of
    a matrix-to-quaternion conversion can lose precision)."""
    a, b, c = (0.5 * angles[:, k] for k in range(3))
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    # qx(a) * qy(b) = (ca cb, sa cb, ca sb, sa sb)
    w1, x1, y1, z1 = ca * cb, sa * cb, ca * sb, sa * sb
    # (w1, x1, y1, z1) * (cc, 0, 0, sc)
    return np.column_stack(
        [w1 * cc - z1 * sc, x1 * cc + y1 * sc, y1 * cc - x1 * sc, w1 * sc + z1 * cc]
    )


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


class PoseRecorder:
    """An observer of the master (``record(t)``, ``clear()``, ``every``) that keeps the
    plant's coordinates at every communication point."""

    every = 1

    def __init__(self, plant: PlantComponent) -> None:
        self.plant = plant
        self.times: list[float] = []
        self.coordinates: list[np.ndarray] = []

    def record(self, t: float) -> None:
        # The plant is built by the time the master records its first row.
        self.times.append(t)
        self.coordinates.append(self.plant.handles.mbs.systemData.GetODE2Coordinates())

    def clear(self) -> None:
        self.times = []
        self.coordinates = []

    def to_dataframe(self) -> pd.DataFrame:
        """``time_s`` and the pose columns of every frame, one row per recorded step."""
        handles = self.plant.handles
        assert handles is not None
        from harness.robot.exudyn_loader import exu

        mbs = handles.mbs
        ref = np.asarray(mbs.systemData.GetODE2Coordinates(exu.ConfigurationType.Reference))
        q = np.asarray(self.coordinates, dtype=float).reshape(len(self.coordinates), len(ref))
        q = q + ref
        nodes = {PLATFORM_FRAME: handles.platform_node, **handles.body_nodes}
        # The platform frame sits at -pivot in the platform body (its node is at the pivot).
        top = -np.asarray(handles.settings.pivot, dtype=float)
        columns: dict[str, Any] = {"time_s": np.asarray(self.times, dtype=float)}
        for frame in FRAMES:
            i = mbs.GetNodeODE2Index(nodes[frame])
            position = q[:, i : i + 3]
            quat = quaternion_xyz(q[:, i + 3 : i + 6])
            if frame == PLATFORM_FRAME and np.any(top):
                position = position + np.einsum("nij,j->ni", _matrices(quat), top)
            names = pose_columns(frame)
            for k in range(3):
                columns[names[k]] = position[:, k]
            for k in range(4):
                columns[names[3 + k]] = quat[:, k]
        return pd.DataFrame(columns)


def _matrices(quat: np.ndarray) -> np.ndarray:
    return np.array([quaternion_matrix(row) for row in quat])


class PoseTrial(Trial):
    """A trial whose time series also holds the pose of the platform and every body."""

    def build(self, scenario: Scenario, seed: int):  # type: ignore[override]
        m, duration = super().build(scenario, seed)
        self.recorder = PoseRecorder(self.plant)
        m.observers.append(self.recorder)
        return m, duration

    def run(self, scenario: Scenario, seed: int = 0, timeseries: bool = True) -> TrialResult:
        result = super().run(scenario, seed, timeseries=True)
        poses = self.recorder.to_dataframe()
        frame = result.timeseries
        assert frame is not None
        if len(poses) != len(frame) or not np.array_equal(
            poses["time_s"].to_numpy(), frame["time_s"].to_numpy(float)
        ):  # pragma: no cover - both observers record at the same calls
            raise RuntimeError("pose recording and time series disagree on the steps")
        result.timeseries = pd.concat([frame, poses.drop(columns="time_s")], axis=1)
        if not timeseries:
            result.timeseries = None
        return result


def run_pose_trial(controller: str, scenario: Scenario, seed: int = 0) -> TrialResult:
    """:func:`harness.trials.trial.run_trial` with the poses in the time series."""
    from harness.trials.trial import check_seed

    check_seed(seed)
    trial = PoseTrial(controller)
    try:
        return trial.run(scenario, seed)
    finally:
        trial.close()
