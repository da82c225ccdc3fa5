"""Observables of the plant at a communication point, read from the Exudyn state.

This runs at every communication step, right after the solver's step, so it reads Exudyn's
item outputs with few operations rather than deriving them with NumPy from the state vector
(measured: docs/decisions.md, "The loop's speed (issue 19)").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from harness.robot.exudyn_loader import exu
from harness.robot.geometry import PlantGeometry
from harness.robot.model import SPHERE_RADIUS, ModelHandles
from harness.robot.nao import FSRS, JOINTS

_ROTATION = exu.OutputVariableType.RotationMatrix
_FORCE = exu.OutputVariableType.Force
_ANGULAR_VELOCITY = exu.OutputVariableType.AngularVelocityLocal


@dataclass
class Observation:
    """The plant's outputs at one instant (platform frame unless said otherwise)."""

    fsr: np.ndarray  # (8,) normal forces, N, FSRS order
    q: np.ndarray  # (10,) joint angles, JOINTS order
    qd: np.ndarray  # (10,) joint rates
    platform_roll: float
    platform_pitch: float
    cop: np.ndarray  # (2,) or NaN when no contact carries load
    com: np.ndarray  # (3,)
    feet_distance: float
    trunk_tilt: float  # trunk axis vs platform normal
    trunk_vertical_tilt: float  # trunk axis vs world vertical
    foot_tilt: tuple[float, float]  # L, R: sole normal vs platform normal
    fsr_points: np.ndarray  # (8, 3) contact points
    finite: bool


class StateReader:
    """Computes :class:`Observation` from the current Exudyn state.

    The per-step cost matters (it is paid at every communication step, with the caches
    cold after the solver's step), so the reader makes few, larger operations: every point
    it reports (platform origin, contact points, ankles, COM) is one affine map of the ODE2
    coordinates and four node orientations (a constant matrix built here); joint rates and
    contact forces are the servos' and contacts' own outputs.
    """

    def __init__(self, handles: ModelHandles, geometry: PlantGeometry) -> None:
        mbs = handles.mbs
        self.mbs = mbs
        sd = mbs.systemData
        n2 = len(sd.GetODE2Coordinates())
        ref = np.asarray(sd.GetODE2Coordinates(exu.ConfigurationType.Reference))
        self._rot_nodes = [
            handles.platform_node,
            handles.body_nodes["torso"],
            handles.body_nodes["LFoot"],
            handles.body_nodes["RFoot"],
        ]
        plat = mbs.GetNodeODE2Index(handles.platform_node)
        self._roll_idx, self._pitch_idx = plat + 3, plat + 4  # reference angles are zero
        # z = [ODE2 coordinates, the four orientations row by row (4 x 9), 1]
        rot0 = n2  # first orientation entry in z
        one = n2 + 36
        points: list[np.ndarray] = []  # rows of the affine map, 3 per point

        def position(node) -> np.ndarray:
            i = mbs.GetNodeODE2Index(node)
            rows = np.zeros((3, n2 + 37))
            for r in range(3):
                rows[r, i + r] = 1.0
                rows[r, one] = ref[i + r]
            return rows

        def rotated(which: int, local: np.ndarray) -> np.ndarray:
            rows = np.zeros((3, n2 + 37))
            for r in range(3):
                for c in range(3):
                    rows[r, rot0 + 9 * which + 3 * r + c] = local[c]
            return rows

        top = -np.asarray(handles.settings.pivot, dtype=float)
        points.append(position(handles.platform_node) + rotated(0, top))  # platform origin
        up = np.array([0.0, 0.0, SPHERE_RADIUS])
        for name in FSRS:  # contact sphere centres (their x, y = the contact points)
            side = name[0]
            foot = geometry.bodies[side + "Foot"]
            local = geometry.fsr_local[name] + foot.rotation.T @ up
            node = handles.body_nodes[side + "Foot"]
            points.append(position(node) + rotated(2 if side == "L" else 3, local))
        for which, side in ((2, "L"), (3, "R")):  # ankle-frame origins
            node = handles.body_nodes[side + "Foot"]
            points.append(position(node) + rotated(which, geometry.ankle_local[side]))
        total = sum(b.mass for b in geometry.bodies.values())
        com = cast(  # the mass-weighted sum of the bodies' position maps
            np.ndarray,
            sum(
                b.mass / total * position(handles.body_nodes[name])
                for name, b in geometry.bodies.items()
            ),
        )
        points.append(com)
        self._map = np.vstack(points)  # (36, n2 + 37)
        self._z = np.zeros(n2 + 37)
        self._z[one] = 1.0
        self._n2 = n2
        data_index = _data_offsets(mbs)
        self._q_data = np.array([data_index[int(handles.servo_data_nodes[j])] for j in JOINTS])
        self._servos = [handles.servos[j] for j in JOINTS]
        self._contacts = [handles.contacts[n] for n in FSRS]

    def read(self) -> Observation:
        mbs = self.mbs
        sd = mbs.systemData
        node_out = mbs.GetNodeOutput
        obj_out = mbs.GetObjectOutput
        coords = sd.GetODE2Coordinates()
        R4 = np.array([node_out(n, _ROTATION) for n in self._rot_nodes])  # (4, 9) row-major
        z = self._z
        z[: self._n2] = coords
        z[self._n2 : self._n2 + 36] = R4.ravel()
        world = (self._map @ z).reshape(12, 3)
        Rp = R4[0].reshape(3, 3)
        normal = Rp[:, 2]
        local = (world[1:] - world[0]) @ Rp  # platform frame: 8 contacts, 2 ankles, COM
        # joint angles: the servos' continuous-rotation data; rates and forces: item outputs
        q = sd.GetDataCoordinates()[self._q_data]
        qd = np.array([obj_out(k, _ANGULAR_VELOCITY) for k in self._servos])
        fsr = np.array([obj_out(k, _FORCE) for k in self._contacts]) @ normal
        total = float(fsr.sum())
        pts = local[:8]
        # The true CoP from the compressive forces only: a compliant contact's damping can
        # pull for a moment as a point lifts off, and with the load nearly gone such a
        # negative force in the sum flung the CoP metres away. Clamped, the CoP is always a
        # convex combination of the contact points, inside the support polygon.
        load = np.maximum(fsr, 0.0)
        pressed = float(load.sum())
        cop = (load @ pts[:, :2]) / pressed if pressed > 1e-9 else np.full(2, np.nan)
        # z axes of torso and feet: the third column of each orientation
        trunk_axis = R4[1, 2::3]
        foot_cos = R4[2:, 2::3] @ normal
        finite = math.isfinite(float(coords.sum()) + float(qd.sum()) + total)
        return Observation(
            fsr=fsr,
            q=q,
            qd=qd,
            platform_roll=float(coords[self._roll_idx]),
            platform_pitch=float(coords[self._pitch_idx]),
            cop=cop,
            com=local[10],
            feet_distance=abs(float(local[8, 1] - local[9, 1])),
            trunk_tilt=_acos(float(trunk_axis @ normal)),
            trunk_vertical_tilt=_acos(float(trunk_axis[2])),
            foot_tilt=(_acos(float(foot_cos[0])), _acos(float(foot_cos[1]))),
            fsr_points=pts,
            finite=finite,
        )


def _data_offsets(mbs: exu.MainSystem) -> dict[int, int]:
    """Index of each data node's first coordinate in the system's data vector (Exudyn numbers
    the data coordinates of the nodes in node order)."""
    out = {}
    offset = 0
    for node in range(mbs.systemData.NumberOfNodes()):
        item = mbs.GetNode(node)
        if item["nodeType"] == "GenericData":
            out[node] = offset
            offset += int(item["numberOfDataCoordinates"])
    return out


def _acos(x: float) -> float:
    return math.acos(max(-1.0, min(1.0, x)))
