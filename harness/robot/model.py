"""The Exudyn multibody system of the plant: NAO legs standing on a roll-pitch platform.

:func:`build_model` turns a :class:`~harness.robot.geometry.PlantGeometry` and
:class:`PlantSettings` into an assembled ``MainSystem`` and returns the item indices the
plant component needs. Nothing that acts inside the solver's Newton iterations calls Python:
the items are built-in C++ items, and the servo torque law is an Exudyn symbolic user
function (an expression tree evaluated in C++):

* platform: a rigid body whose six coordinates are tied to ground by coordinate constraints;
  the roll and pitch constraints' offsets are named symbolic Reals
  (``ModelHandles.platform_refs``) that the stepper sets before every solver step
  (prescribed motion);
* joints: ``ObjectJointRevoluteZ`` between the bodies, each with an
  ``ObjectConnectorTorsionalSpringDamper`` (the position servo) whose torque law reads the
  servo reference from a named symbolic Real (``ModelHandles.servo_refs``);
* feet: per FSR point an ``ObjectContactSphereTriangle`` (small sphere at the FSR point
  against one large triangle in the platform's top surface: unilateral, compliant, no
  friction) and per foot an ``ObjectJointGeneric`` that locks the sole centre's in-plane
  translation relative to the platform (no slip) and leaves lift-off and tilt free.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from harness.robot.exudyn_loader import CreateSymbolicUserFunction, ei, exu
from harness.robot.geometry import G, PlantGeometry
from harness.robot.nao import FSRS


class SymbolicReal(Protocol):
    """A named ``exudyn.symbolic.Real``: a value that a symbolic user function reads."""

    def SetValue(self, value: float) -> None: ...  # noqa: N802 - Exudyn's name


# Rotations that turn a marker's z axis onto a joint axis (revolute joints act about z).
_Z_TO_X = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # Ry(+90°)
_Z_TO_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # Rx(-90°)

SPHERE_RADIUS = 0.002  # m, contact sphere at each FSR point (its surface touches the sole)


@dataclass(frozen=True)
class PlantSettings:
    """Numerical and physical settings of the plant model (SI units)."""

    step_size: float = 0.01  # solver step, s
    newton_tolerance: float = 1e-4  # relative Newton tolerance
    contact_stiffness: float = 1.0e5  # N/m per FSR contact point
    contact_damping: float = 500.0  # N·s/m per FSR contact point
    servo_stiffness: float = 300.0  # N·m/rad, PD position servo
    servo_damping: float = 3.0  # N·m·s/rad
    stop_stiffness: float = 100.0  # N·m/rad, mechanical end stop beyond the joint limits
    spectral_radius: float = 0.8  # generalized-alpha numerical damping at infinite frequency
    pivot: tuple[float, float, float] = (0.0, 0.0, 0.0)  # platform frame, m
    platform_mass: float = 10.0  # kg; irrelevant for prescribed motion, only conditions M
    fine: bool = False  # 4x finer step and tolerance (convergence reference)

    def effective(self) -> PlantSettings:
        """The settings the solver runs with: ``fine`` divides step and tolerance by 4."""
        if not self.fine:
            return self
        return replace(
            self,
            step_size=self.step_size / 4.0,
            newton_tolerance=self.newton_tolerance / 4.0,
            fine=False,
        )


@dataclass
class ModelHandles:
    """Indices of the items the plant component reads or drives."""

    mbs: exu.MainSystem
    system_container: exu.SystemContainer
    platform_node: int
    platform_constraints: tuple[int, int]  # roll, pitch coordinate constraints
    body_nodes: dict[str, int]  # robot body name -> node
    servos: dict[str, int]  # joint -> torsional spring-damper
    contacts: dict[str, int]  # FSR -> contact object
    contact_data_nodes: dict[str, int]
    servo_data_nodes: dict[str, int]  # joint -> data node holding its continuous rotation
    # joint -> the servo's reference angle, a named symbolic Real in its torque law: set with
    # ``SetValue``, far cheaper than the item's ``offset`` (docs/decisions.md, "The loop's speed")
    servo_refs: dict[str, SymbolicReal] = field(default_factory=dict)
    # roll, pitch: the offsets of the platform constraints, named symbolic Reals likewise
    platform_refs: tuple[SymbolicReal, ...] = ()
    settings: PlantSettings = field(default_factory=PlantSettings)
    # symbolic user functions must outlive the system (they hold the expression trees)
    keep_alive: list[object] = field(default_factory=list)


def static_penetration(geometry: PlantGeometry, stiffness: float) -> float:
    """Mean contact compression under the robot's weight, m."""
    return geometry.total_mass * G / (len(FSRS) * stiffness)


def build_model(geometry: PlantGeometry, settings: PlantSettings) -> ModelHandles:
    """Create and assemble the Exudyn system (platform level, robot at the standing posture
    with the contacts compressed by the static load)."""
    s = settings
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    pivot = np.asarray(s.pivot, dtype=float)

    # the platform hangs on coordinate constraints to a ground coordinate
    ground_node = mbs.AddNode(ei.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    ground_coord = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))

    # ---- platform: node at the pivot, top surface through the world origin at rest ----
    inertia_p = s.platform_mass * 0.05
    platform_node = mbs.AddNode(
        ei.NodeRigidBodyRxyz(referenceCoordinates=[*pivot.tolist(), 0.0, 0.0, 0.0])
    )
    platform = mbs.AddObject(
        ei.ObjectRigidBody(
            nodeNumber=platform_node,
            mass=s.platform_mass,
            inertia=[inertia_p, inertia_p, inertia_p, 0.0, 0.0, 0.0],
        )
    )
    # coordinate k of the platform node = offset_k (0 but for roll and pitch)
    keep_alive: list[object] = []
    constraints = []
    for k in range(6):
        mk = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=platform_node, coordinate=k))
        constraints.append(
            mbs.AddObject(ei.ObjectConnectorCoordinate(markerNumbers=[ground_coord, mk]))
        )
    # roll and pitch: the offset is a named symbolic Real, set before every solver step
    platform_refs = []
    for k, label in ((3, "platform_roll"), (4, "platform_pitch")):
        ref = exu.symbolic.Real(label, 0.0)
        offset = CreateSymbolicUserFunction(
            mbs,
            _reference_offset(ref),
            "offsetUserFunction",
            itemTypeName="ObjectConnectorCoordinate",
        )
        mbs.SetObjectParameter(constraints[k], "offsetUserFunction", offset)
        platform_refs.append(ref)
        keep_alive.extend((ref, offset))
    top = -pivot  # platform-frame origin in platform body coordinates
    platform_top = mbs.AddMarker(ei.MarkerBodyRigid(bodyNumber=platform, localPosition=top))

    # ---- robot bodies, lowered so that the contacts start at the static compression ----
    lift = np.array([0.0, 0.0, -static_penetration(geometry, s.contact_stiffness)])
    body_nodes: dict[str, int] = {}
    body_objects: dict[str, int] = {}
    for name, b in geometry.bodies.items():
        angles = rotxyz(b.rotation)
        node = mbs.AddNode(
            ei.NodeRigidBodyRxyz(referenceCoordinates=[*(b.com + lift).tolist(), *angles])
        )
        inertia = b.inertia
        obj = mbs.AddObject(
            ei.ObjectRigidBody(
                nodeNumber=node,
                mass=b.mass,
                inertia=[
                    inertia[0, 0],
                    inertia[1, 1],
                    inertia[2, 2],
                    inertia[1, 2],
                    inertia[0, 2],
                    inertia[0, 1],
                ],
            )
        )
        body_nodes[name] = node
        body_objects[name] = obj
    for obj in body_objects.values():
        m_mass = mbs.AddMarker(ei.MarkerBodyMass(bodyNumber=obj))
        mbs.AddLoad(ei.LoadMassProportional(markerNumber=m_mass, loadVector=[0.0, 0.0, -G]))

    # ---- joints with position servos ----
    servos: dict[str, int] = {}
    servo_data: dict[str, int] = {}
    servo_refs: dict[str, SymbolicReal] = {}
    for name, j in geometry.joints.items():
        A = _Z_TO_X if abs(j.axis[0]) > 0.5 else _Z_TO_Y
        m0 = mbs.AddMarker(
            ei.MarkerBodyRigid(
                bodyNumber=body_objects[j.parent],
                localHT=exu.HT(rotation=A, translation=j.in_parent),
            )
        )
        m1 = mbs.AddMarker(
            ei.MarkerBodyRigid(
                bodyNumber=body_objects[j.child], localHT=exu.HT(rotation=A, translation=j.in_child)
            )
        )
        mbs.AddObject(ei.ObjectJointRevoluteZ(markerNumbers=[m0, m1]))
        # the data node keeps the joint angle (Exudyn's continuous-rotation reconstruction),
        # which gives all joint angles in one read of the data vector
        servo_data[name] = mbs.AddNode(
            ei.NodeGenericData(initialCoordinates=[j.angle0], numberOfDataCoordinates=1)
        )
        servos[name] = mbs.AddObject(
            ei.ObjectConnectorTorsionalSpringDamper(
                markerNumbers=[m0, m1],
                nodeNumber=servo_data[name],
                stiffness=s.servo_stiffness,
                damping=s.servo_damping,
                offset=j.angle0,
            )
        )
        servo_refs[name] = exu.symbolic.Real(f"ref_{name}", j.angle0)
        torque = CreateSymbolicUserFunction(
            mbs,
            _servo_torque(j.effort, j.lower, j.upper, s.stop_stiffness, servo_refs[name]),
            "springTorqueUserFunction",
            itemTypeName="ObjectConnectorTorsionalSpringDamper",
        )
        mbs.SetObjectParameter(servos[name], "springTorqueUserFunction", torque)
        keep_alive.append(torque)
        keep_alive.append(servo_refs[name])

    # ---- foot contacts ----
    size = 1.0  # m, triangle far larger than any foot position on the platform
    triangle = exu.Vector3DList([[-size, -size, 0.0], [size, -size, 0.0], [0.0, 2.0 * size, 0.0]])
    gap0 = -1e-5  # start in contact: the first Jacobian must see the contact springs
    contacts: dict[str, int] = {}
    data_nodes: dict[str, int] = {}
    for name in FSRS:
        foot = body_objects[name[0] + "Foot"]
        R_foot = geometry.bodies[name[0] + "Foot"].rotation
        centre = geometry.fsr_local[name] + R_foot.T @ np.array([0.0, 0.0, SPHERE_RADIUS])
        m_sphere = mbs.AddMarker(ei.MarkerBodyRigid(bodyNumber=foot, localPosition=centre))
        data = mbs.AddNode(
            ei.NodeGenericData(initialCoordinates=[gap0, 0.0, 0.0, 0.0], numberOfDataCoordinates=4)
        )
        contacts[name] = mbs.AddObject(
            ei.ObjectContactSphereTriangle(
                markerNumbers=[m_sphere, platform_top],
                nodeNumber=data,
                sphereRadius=SPHERE_RADIUS,
                trianglePoints=triangle,
                includeEdges=0,
                contactStiffness=s.contact_stiffness,
                contactDamping=s.contact_damping,
            )
        )
        data_nodes[name] = data

    # ---- no slip: each sole centre locked in the platform plane (x, y of the platform).
    # The feet's yaw needs no lock: two pinned points fix the robot's yaw and the legs have
    # no yaw joint; locking it too is a redundant constraint (singular Jacobian).
    for side in "LR":
        foot_name = side + "Foot"
        fb = geometry.bodies[foot_name]
        pts = np.array([geometry.fsr_world[n] for n in FSRS if n[0] == side])
        centre_world = pts.mean(axis=0)
        m_plat = mbs.AddMarker(
            ei.MarkerBodyRigid(bodyNumber=platform, localPosition=top + centre_world)
        )
        m_foot = mbs.AddMarker(
            ei.MarkerBodyRigid(
                bodyNumber=body_objects[foot_name],
                localHT=exu.HT(
                    rotation=fb.rotation.T, translation=fb.rotation.T @ (centre_world - fb.com)
                ),
            )
        )
        mbs.AddObject(
            ei.ObjectJointGeneric(
                markerNumbers=[m_plat, m_foot], constrainedAxes=[1, 1, 0, 0, 0, 0]
            )
        )

    mbs.Assemble()
    handles = ModelHandles(
        mbs=mbs,
        system_container=SC,
        platform_node=platform_node,
        platform_constraints=(constraints[3], constraints[4]),
        body_nodes=body_nodes,
        servos=servos,
        contacts=contacts,
        contact_data_nodes=data_nodes,
        servo_data_nodes=servo_data,
        servo_refs=servo_refs,
        platform_refs=(platform_refs[0], platform_refs[1]),
        settings=s,
        keep_alive=keep_alive,
    )
    return handles


def _reference_offset(reference: object) -> Callable[..., object]:
    """Offset law of a platform constraint: the named symbolic Real ``reference``."""

    def offset(mbs, t, itemNumber, lOffset):
        return reference

    return offset


def _servo_torque(
    effort: float, lower: float, upper: float, stop_stiffness: float, reference: object
) -> Callable[..., object]:
    """Servo torque law of one joint, recorded as an Exudyn symbolic user function (evaluated
    in C++, no Python inside Newton).

    ``rotation`` is the joint angle, ``reference`` (a named symbolic Real that the plant sets
    before each solver step; the item's ``offset`` argument is not used) the servo target,
    the return value the torque
    that the joint's spring-damper exerts against ``rotation``: the proportional part is
    limited to the joint's torque limit (the motor's), the damping part is not (a saturated
    damping term leaves a light link undamped between two saturated servos and Newton fails
    on it); outside the joint limits a stiff mechanical end stop adds its torque.
    """
    esym = exu.symbolic

    def torque(mbs, t, itemNumber, rotation, angularVelocity, stiffness, damping, offset):
        p = esym.min(esym.max(stiffness * (rotation - reference), -effort), effort)
        stop = stop_stiffness * (esym.min(rotation - lower, 0.0) + esym.max(rotation - upper, 0.0))
        return p + damping * angularVelocity + stop

    return torque


def rotxyz(R: np.ndarray) -> list[float]:
    """Tait-Bryan xyz angles of R = Rx(a) Ry(b) Rz(c) (Exudyn's Rxyz node convention)."""
    b = math.asin(max(-1.0, min(1.0, R[0, 2])))
    a = math.atan2(-R[1, 2], R[2, 2])
    c = math.atan2(-R[0, 1], R[0, 0])
    return [a, b, c]


def solver_settings(
    settings: PlantSettings, start_time: float, steps: int
) -> exu.SimulationSettings:
    """Exudyn simulation settings for ``steps`` fixed steps from ``start_time``."""
    s = settings
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.startTime = start_time
    ti.endTime = start_time + steps * s.step_size
    ti.numberOfSteps = steps
    # Fixed steps: the stepper counts solver steps to find the communication points.
    ti.adaptiveStep = False
    ti.automaticStepSize = False
    ti.verboseMode = 0
    ti.stepInformation = 0
    # Contacts opening or closing inside a step are resolved by repeating Newton with the new
    # contact set (discontinuous iteration). A contact also recommends a smaller step to
    # find its instant; with fixed steps that recommendation would end the run, so it is off.
    ti.discontinuous.useRecommendedStepSize = False
    ti.newton.useModifiedNewton = True
    # Refresh the Jacobian as soon as an iteration reduces the residual by less than 5x
    # (default: 2x): a moving platform slowly outdates it (docs/model.md, "Numerical settings
    # and why").
    ti.newton.modifiedNewtonContractivity = 0.2
    ti.newton.relativeTolerance = s.newton_tolerance
    ti.newton.absoluteTolerance = 1e-10
    ti.generalizedAlpha.spectralRadius = s.spectral_radius
    ti.generalizedAlpha.computeInitialAccelerations = True
    ss.solution.file.write = False
    ss.solution.file.writeInitialValues = False
    ss.solution.sensors.active = False
    ss.show.statistics = False
    ss.show.computationTime = False
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    ss.parallel.numberOfThreads = 1
    return ss
