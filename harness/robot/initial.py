"""The plant's initial state: the standing equilibrium, optionally tilted with the platform.

The model is assembled at the standing posture with evenly compressed contacts, which is
close to but not at equilibrium (the servos must deflect under the load, the rear contacts
carry more than the front ones). :func:`settle` integrates it on the level platform until it
rests, with the solver settings of the trials, so that every trial and every episode starts
from the same equilibrium of the discretized model instead of from a transient.
"""

from __future__ import annotations

import math

import numpy as np

from harness.robot.exudyn_loader import exu
from harness.robot.model import ModelHandles, rotxyz, solver_settings
from harness.robot.urdf import rot_x, rot_y, rot_z

SETTLE_TIME = 2.0  # s; the slowest standing mode decays in about 0.2 s

SystemState = list  # Exudyn's [ODE2, ODE2_t, ODE1, AE, data] lists


def settle(handles: ModelHandles, seconds: float = SETTLE_TIME) -> SystemState:
    """Integrate the assembled model at rest on the level platform and return the final
    state with all velocities set to zero."""
    mbs = handles.mbs
    s = handles.settings
    steps = max(1, round(seconds / s.step_size))
    ss = solver_settings(s, 0.0, steps)
    solver = exu.MainSolverImplicitSecondOrder()
    if not solver.SolveSystem(mbs, ss):
        raise exu.SolverError("the standing plant model did not settle (solver failed)")
    state = [np.array(v, dtype=float) for v in mbs.systemData.GetSystemState()]
    state[1][:] = 0.0
    return state


def set_state(handles: ModelHandles, state: SystemState) -> None:
    """Make ``state`` the initial and the current configuration."""
    sd = handles.mbs.systemData
    lists = [np.asarray(v, dtype=float) for v in state]
    sd.SetSystemState(lists, exu.ConfigurationType.Initial)
    sd.SetSystemState(lists, exu.ConfigurationType.Current)
    zeros = np.zeros(len(lists[0]))
    sd.SetODE2Coordinates_tt(zeros, exu.ConfigurationType.Initial)
    sd.SetODE2Coordinates_tt(zeros, exu.ConfigurationType.Current)


def platform_rotation(roll: float, pitch: float) -> np.ndarray:
    """Orientation of the platform: R = Rx(roll) Ry(pitch) (roll gimbal outside)."""
    return rot_x(roll) @ rot_y(pitch)


def platform_angular_velocity(
    roll: float, pitch: float, roll_rate: float, pitch_rate: float
) -> np.ndarray:
    """World angular velocity of the platform R = Rx(roll) Ry(pitch) at the given rates."""
    # w = e_x roll_rate + Rx(roll) e_y pitch_rate
    return np.array([roll_rate, math.cos(roll) * pitch_rate, math.sin(roll) * pitch_rate])


def rotated_state(
    handles: ModelHandles,
    state: SystemState,
    roll: float,
    pitch: float,
    roll_rate: float = 0.0,
    pitch_rate: float = 0.0,
) -> SystemState:
    """``state`` (robot at rest on the level platform) carried along with the platform to the
    pose (roll, pitch) and moving with it at (roll_rate, pitch_rate), as a rigid whole."""
    if roll == 0.0 and pitch == 0.0 and roll_rate == 0.0 and pitch_rate == 0.0:
        return [np.array(v) for v in state]
    mbs = handles.mbs
    pivot = np.asarray(handles.settings.pivot, dtype=float)
    ref = np.asarray(mbs.systemData.GetODE2Coordinates(exu.ConfigurationType.Reference))
    q = np.array(state[0], dtype=float)
    v = np.array(state[1], dtype=float)
    Rp = platform_rotation(roll, pitch)
    wp = platform_angular_velocity(roll, pitch, roll_rate, pitch_rate)
    for node in handles.body_nodes.values():
        i = mbs.GetNodeODE2Index(node)
        p = ref[i : i + 3] + q[i : i + 3]
        angles = ref[i + 3 : i + 6] + q[i + 3 : i + 6]
        R = rot_x(angles[0]) @ rot_y(angles[1]) @ rot_z(angles[2])
        p_new = pivot + Rp @ (p - pivot)
        R_new = Rp @ R
        a_new = np.array(rotxyz(R_new))
        q[i : i + 3] = p_new - ref[i : i + 3]
        q[i + 3 : i + 6] = a_new - ref[i + 3 : i + 6]
        v[i : i + 3] = np.cross(wp, p_new - pivot)
        v[i + 3 : i + 6] = _rates_from_omega(a_new, wp)
    j = mbs.GetNodeODE2Index(handles.platform_node)
    q[j + 3 : j + 5] = (roll, pitch)
    v[j + 3 : j + 5] = (roll_rate, pitch_rate)
    out = [np.array(x) for x in state]
    out[0], out[1] = q, v
    return out


def _rates_from_omega(angles: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Tait-Bryan xyz angle rates that give the world angular velocity ``w``."""
    a, b = angles[0], angles[1]
    G = np.array(
        [
            [1.0, 0.0, math.sin(b)],
            [0.0, math.cos(a), -math.sin(a) * math.cos(b)],
            [0.0, math.sin(a), math.cos(a) * math.cos(b)],
        ]
    )
    return np.linalg.solve(G, w)
