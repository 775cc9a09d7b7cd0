"""The simulated robot in PyBullet: loading, joints by name, actuation and sensors.

:class:`SimRobot` loads a design's URDF (:func:`quadcrawl.model.mass_model.robot_urdf`)
into one PyBullet client with the inertias of the file, finds every joint and link **by
name** (PyBullet numbers joints in declaration order, Pinocchio alphabetically; neither
order is used), and talks to it in batches: one ``getJointStates`` and one
``getContactPoints`` per tick for the sensors, one velocity-motor and one torque
``setJointMotorControlArray`` for the actuators (the servo model of
:mod:`quadcrawl.simulation.servo` computes both).

Sensors are those of a real robot: body roll and pitch (an IMU, REP-103), the normal
force on each foot (summed over its contact points), and the cylinder lengths (from the
joint encoders through eqs 9-14, in the servo model). Ground truth (body position, centre
of mass, foot tips) is read separately for the metrics.

Joint vectors are flat, legs in the order of :data:`~quadcrawl.design.design.LEGS`, joints
in the order of :data:`~quadcrawl.model.urdf.JOINTS` (16 entries).
"""

from __future__ import annotations

import math
import struct
import tempfile
from operator import itemgetter
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import SimulationError
from quadcrawl.model.mass_model import robot_urdf
from quadcrawl.model.urdf import BODY_LINK, JOINTS, foot_frame, joint_name
from quadcrawl.simulation.pybullet_import import pybullet
from quadcrawl.simulation.settings import CONTACTS, DEFAULT_CONTACT
from quadcrawl.simulation.support_metrics import READINGS

Array = NDArray[np.float64]

#: Friction coefficient of the rubber feet (PyBullet multiplies it with the ground's).
FOOT_FRICTION = 1.0
#: A foot closer to the ground than this touches it, loaded or not [m].
TOUCH_DISTANCE = 0.005
#: PyBullet's joint motor call and its modes, looked up once (the loop calls it per tick).
_set_motors = pybullet.setJointMotorControlArray
_VELOCITY, _TORQUE = pybullet.VELOCITY_CONTROL, pybullet.TORQUE_CONTROL
#: A joint state's angle and applied motor torque (``getJointStates``).
_ANGLE, _TORQUE_OF = itemgetter(0), itemgetter(3)


def check_contact(contact: str) -> str:
    """Return ``contact`` if it is a contact model of :data:`CONTACTS`.

    Raises:
        SimulationError: It is not.
    """
    if contact not in CONTACTS:
        raise SimulationError(f"contact: expected one of {', '.join(CONTACTS)}, got "
                              f"{contact!r}")
    return contact


def _foot_segment(leg: str) -> str:
    return f"{leg}_foot_segment"


def euler_roll_pitch(quaternion: tuple[float, float, float, float]) -> tuple[float, float]:
    """Roll and pitch [rad] of a body orientation (x, y, z, w), REP-103 Z-Y-X Euler angles."""
    x, y, z, w = quaternion
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sine = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if sine > 1.0 else -1.0 if sine < -1.0 else sine)
    return roll, pitch


def tilt_of(quaternion: tuple[float, float, float, float]) -> float:
    """Angle [rad] between the body z axis and the world z axis."""
    x, y, _, _ = quaternion
    cosine = 1.0 - 2.0 * (x * x + y * y)
    return math.acos(1.0 if cosine > 1.0 else -1.0 if cosine < -1.0 else cosine)


class SimRobot:
    """A design's robot in one PyBullet client.

    Args:
        client: The PyBullet client id.
        design: The robot design.
        body_position: World position of the body origin at the start [m].
        angles: Initial joint angles [rad], 16 entries (legs of ``LEGS``, joints of
            ``JOINTS``).
        contact: ``"rigid"`` feet, or ``"compliant"`` rubber pads of the design's
            ``feet.stiffness`` and ``feet.damping`` (:data:`CONTACTS`).

    Attributes:
        client: The PyBullet client id.
        design: The robot design.
        body: PyBullet body id.
        joints: PyBullet joint index of each of the 16 joints, in our order.
        feet: PyBullet link index carrying each foot sphere, legs in ``LEGS`` order.
        tips: PyBullet link index of each foot tip frame.
    """

    def __init__(self, client: int, design: Design, body_position: ArrayLike,
                 angles: ArrayLike, contact: str = DEFAULT_CONTACT):
        self.client = client
        self.design = design
        with tempfile.TemporaryDirectory(prefix="quadcrawl-urdf-") as folder:
            path = Path(folder, "robot.urdf")
            path.write_text(robot_urdf(design), encoding="utf-8")
            try:
                self.body = pybullet.loadURDF(
                    str(path), [float(v) for v in np.asarray(body_position)],
                    flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
            except pybullet.error as error:
                raise SimulationError(f"PyBullet could not load the URDF of {design.source}: "
                                      f"{error}") from error
        joints, links = self._names()
        try:
            self.joints = [joints[joint_name(leg, j)] for leg in LEGS for j in JOINTS]
            self.feet = [links[_foot_segment(leg)] for leg in LEGS]
            self.tips = [links[foot_frame(leg)] for leg in LEGS]
        except KeyError as error:
            raise SimulationError(f"the URDF of {design.source} has no joint or link "
                                  f"{error}") from error
        self._foot_of = {link: i for i, link in enumerate(self.feet)}
        self._pack_joints = struct.Struct(f"{len(self.joints)}d").pack_into
        self._links = list(range(pybullet.getNumJoints(self.body, physicsClientId=client)))
        self._masses = np.array([pybullet.getDynamicsInfo(self.body, k, physicsClientId=client)[0]
                                 for k in [-1, *self._links]])
        self._base_inertial = np.array(
            pybullet.getDynamicsInfo(self.body, -1, physicsClientId=client)[3])
        #: Velocity gains of the motors: PyBullet's default, 1 (see :meth:`apply`).
        self._unit_gains = [1.0] * len(self.joints)
        self.forces = [0.0] * len(LEGS)
        self.contacts: tuple[Any, ...] = ()
        self.touching = [False] * len(LEGS)
        self.body_contact = False
        self.reset(body_position, angles)
        check_contact(contact)
        pads = ({"contactStiffness": design.feet.stiffness,
                 "contactDamping": design.feet.damping} if contact == "compliant" else {})
        for link in self.feet:
            pybullet.changeDynamics(self.body, link, lateralFriction=FOOT_FRICTION,
                                    physicsClientId=client, **pads)

    def _names(self) -> tuple[dict[str, int], dict[str, int]]:
        joints, links = {}, {BODY_LINK: -1}
        for j in range(pybullet.getNumJoints(self.body, physicsClientId=self.client)):
            info = pybullet.getJointInfo(self.body, j, physicsClientId=self.client)
            joints[info[1].decode("utf-8")] = j
            links[info[12].decode("utf-8")] = j
        return joints, links

    def reset(self, body_position: ArrayLike, angles: ArrayLike) -> None:
        """Place the body (level, no yaw) and set the joint angles [rad], at rest."""
        q = np.asarray(angles, dtype=float).reshape(-1)
        if q.shape != (len(self.joints),) or not np.all(np.isfinite(q)):
            raise SimulationError(f"initial joint angles: expected {len(self.joints)} finite "
                                  f"values, got shape {np.shape(angles)}")
        origin = np.asarray(body_position, dtype=float)
        pybullet.resetBasePositionAndOrientation(
            self.body, (origin + self._base_inertial).tolist(), (0.0, 0.0, 0.0, 1.0),
            physicsClientId=self.client)
        pybullet.resetBaseVelocity(self.body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                   physicsClientId=self.client)
        for joint, angle in zip(self.joints, q, strict=True):
            pybullet.resetJointState(self.body, joint, float(angle), 0.0,
                                     physicsClientId=self.client)

    # --- per tick ------------------------------------------------------------------------
    # These calls pass their arguments by position (PyBullet's order, the client id last
    # after the defaults), which PyBullet parses faster than keywords.

    def read_joints(self, angles: Any, torques: Any) -> None:
        """Write joint angles [rad] and last motor torques [N m] into two 16-arrays.

        Any writable buffers of 16 float64 (NumPy or ctypes arrays), packed in place.
        """
        states = pybullet.getJointStates(self.body, self.joints, self.client)
        pack = self._pack_joints
        pack(angles, 0, *map(_ANGLE, states))
        pack(torques, 0, *map(_TORQUE_OF, states))

    def read_contacts(self) -> list[float]:
        """Normal force [N] on each foot (legs of ``LEGS``).

        Also sets :attr:`contacts` (the tick's contact points, PyBullet's tuples, for
        :meth:`contact_readings`), :attr:`touching` (feet with a contact point closer than
        :data:`TOUCH_DISTANCE`, loaded or not) and :attr:`body_contact` (the body box
        touches something).
        """
        forces = [0.0, 0.0, 0.0, 0.0]
        touching = [False, False, False, False]
        body_contact = False
        foot_of = self._foot_of
        # bodyA, bodyB (any), linkIndexA (any), linkIndexB (any), client
        contacts = pybullet.getContactPoints(self.body, -1, -2, -2, self.client)
        for contact in contacts:
            leg = foot_of.get(contact[3])
            if leg is not None:
                forces[leg] += contact[9]
                if contact[8] < TOUCH_DISTANCE:
                    touching[leg] = True
            elif contact[3] == -1:
                body_contact = True
        self.contacts = contacts
        self.forces = forces
        self.touching = touching
        self.body_contact = body_contact
        return forces

    def contact_readings(self, contacts: Any) -> list[float]:
        """The contact readings of one tick's contact points (:attr:`contacts`).

        :data:`~quadcrawl.simulation.support_metrics.READINGS` numbers: per foot the
        normal force [N], then per foot the ground's force on it in the world [N], then
        the sums of vertical force times the contact points' world x and y [N m]. A
        foot's force is the normal force along the contact normal (which points from the
        ground to the foot) minus the two friction forces along their directions
        (PyBullet reports the friction the ground feels). Summed point by point in
        PyBullet's order, so the normal forces equal :meth:`read_contacts`'s.
        """
        foot_of = self._foot_of
        readings = [0.0] * READINGS
        for contact in contacts:
            leg = foot_of.get(contact[3])
            if leg is None:
                continue
            _, _, _, _, _, _, point, normal, _, fn, f1, d1, f2, d2 = contact
            readings[leg] += fn
            base = 4 + 3 * leg
            fz = fn * normal[2] - f1 * d1[2] - f2 * d2[2]
            readings[base] += fn * normal[0] - f1 * d1[0] - f2 * d2[0]
            readings[base + 1] += fn * normal[1] - f1 * d1[1] - f2 * d2[1]
            readings[base + 2] += fz
            readings[16] += fz * point[0]
            readings[17] += fz * point[1]
        return readings

    def base_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """Position [m] of the base's centre of mass and orientation (x, y, z, w)."""
        return pybullet.getBasePositionAndOrientation(self.body, self.client)

    def apply(self, targets: list[float], limits: list[float], torques: list[float]) -> None:
        """Velocity motors with targets [rad/s] and limits [N m], plus explicit torques [N m].

        Each argument is a list of 16 floats. Both calls pass every argument by position,
        so PyBullet matches no keyword: (body, joints, mode, targetPositions,
        targetVelocities, forces, positionGains, velocityGains, client). A velocity motor
        reads only its target, its velocity gain (PyBullet's default, 1, given as
        :attr:`_unit_gains`) and its force; a torque command only its force, so the other
        slots repeat a list of the right length, which PyBullet checks and then ignores.
        """
        body, joints, client, gains = self.body, self.joints, self.client, self._unit_gains
        _set_motors(body, joints, _VELOCITY, targets, targets, limits, gains, gains, client)
        _set_motors(body, joints, _TORQUE, torques, torques, torques, gains, gains, client)

    # --- ground truth ----------------------------------------------------------------------

    def body_origin(self) -> Array:
        """World position [m] of the body frame's origin (the base link's, not its COM)."""
        return self.origin_of(*self.base_pose())

    def origin_of(self, position: Any, orientation: Any) -> Array:
        """The body frame's origin [m] for a base pose (:meth:`base_pose`)."""
        rotation = np.array(pybullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        return np.asarray(position) - rotation @ self._base_inertial

    def center_of_mass(self) -> Array:
        """World position [m] of the whole robot's centre of mass."""
        base = np.asarray(self.base_pose()[0])
        states = pybullet.getLinkStates(self.body, self._links, physicsClientId=self.client)
        return self.mass_centre_of(np.array([base, *(s[0] for s in states)]))

    def mass_centre_of(self, points: Array) -> Array:
        """The centre of mass [m] of the base's and every link's centre ``points`` (n, 3)."""
        return self._masses @ points / self._masses.sum()

    def foot_tips(self) -> Array:
        """World positions [m] of the four foot tips (sphere centres), shape (4, 3)."""
        states = pybullet.getLinkStates(self.body, self.tips, physicsClientId=self.client)
        return np.array([s[4] for s in states])

    @property
    def n_links(self) -> int:
        """Number of links besides the base."""
        return len(self._links)

    def read_links(self, base: Any, centres: Array, tips: Array) -> None:
        """One ``getLinkStates`` for the ground truth of a sample, written in place.

        Args:
            base: Position [m] of the base's centre of mass (:meth:`base_pose`).
            centres: Receives the base's and every link's centre of mass [m], shape
                (1 + :attr:`n_links`, 3), the points of :meth:`mass_centre_of`.
            tips: Receives the four foot tips [m] (:meth:`foot_tips`), shape (4, 3).
        """
        # no link velocities, no forward kinematics (the states of the last step), client
        states = pybullet.getLinkStates(self.body, self._links, 0, 0, self.client)
        centres[0] = base
        centres[1:] = [s[0] for s in states]
        tips[:] = [states[link][4] for link in self.tips]

    @property
    def mass(self) -> float:
        """Total mass of the simulated robot [kg]."""
        return float(self._masses.sum())
