"""The Pinocchio model of a design, built from its URDF; joints mapped by name.

The model has a free-flyer root joint: ``q = [x, y, z, qx, qy, qz, qw, joints...]`` with the
body pose in the world (REP-103), so :func:`pinocchio.centerOfMass` counts the body and the
payload (a fixed-base model would leave the root link's mass out). Joint coordinates are
found by name (``LF_knee`` ...) through :meth:`RobotModel.joint_index`; Pinocchio orders
them by the URDF tree (alphabetically here), PyBullet by declaration, and neither order is
relied on.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import QuadcrawlError
from quadcrawl.kinematics.frames import body_to_leg
from quadcrawl.kinematics.mirror import legs_kinematics
from quadcrawl.model.urdf import JOINTS, foot_frame, joint_name, leg_limits, urdf_text

Array = NDArray[np.float64]

#: Size of the free-flyer block at the start of ``q``: position (3) and quaternion (4).
FREE_FLYER_NQ = 7


def robot_urdf(design: Design) -> str:
    """Return the design's URDF, each leg's joint limits from its own cylinder strokes."""
    return urdf_text(design, leg_limits(design))


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A design's Pinocchio model with its name-to-index maps.

    Attributes:
        design: The robot design.
        urdf: The URDF text the model was built from.
        model: The Pinocchio model (free-flyer root).
        joint_q: ``q`` index of each leg joint by URDF name (read-only).
        foot_frames: Pinocchio frame id of each foot tip, in the order of ``LEGS``.
    """

    design: Design
    urdf: str
    model: pin.Model = field(repr=False)
    joint_q: Mapping[str, int] = field(repr=False)
    foot_frames: tuple[int, ...] = field(repr=False)
    _data: pin.Data = field(repr=False)

    @property
    def total_mass(self) -> float:
        """Total mass of the model [kg]."""
        return float(pin.computeTotalMass(self.model))

    def joint_index(self, leg: str, joint: str) -> int:
        """Index in ``q`` of one joint (``joint`` in :data:`~quadcrawl.model.urdf.JOINTS`)."""
        return self.joint_q[joint_name(leg, joint)]

    def neutral(self, body_position: ArrayLike = (0.0, 0.0, 0.0)) -> Array:
        """Return a configuration with the body at ``body_position`` [m], level, joints at zero."""
        q = pin.neutral(self.model)
        q[:3] = np.asarray(body_position, dtype=float)
        return q

    def configuration(self, body_position: ArrayLike, angles: ArrayLike) -> Array:
        """Return configurations ``q`` from body positions [m] and joint angles [rad].

        Args:
            body_position: World position of the body origin, (3,) or (N, 3); the body
                is level and does not yaw.
            angles: Joint angles (abduction, hip, knee, ankle) per leg in the order of
                ``LEGS``, shape (4, 4) or (N, 4, 4).

        Returns:
            ``q`` of shape (nq,) or (N, nq).
        """
        position = np.asarray(body_position, dtype=float)
        joints = np.asarray(angles, dtype=float)
        single = joints.ndim == 2
        position = np.atleast_2d(position)
        joints = joints.reshape(-1, len(LEGS), len(JOINTS))
        q = np.tile(pin.neutral(self.model), (joints.shape[0], 1))
        q[:, :3] = position
        for i, leg in enumerate(LEGS):
            for j, joint in enumerate(JOINTS):
                q[:, self.joint_index(leg, joint)] = joints[:, i, j]
        return q[0] if single else q

    def configuration_from_feet(self, body_position: ArrayLike, feet_body: ArrayLike,
                                check_strokes: bool = True) -> Array:
        """Return configurations that put the foot tips at ``feet_body`` (body frame) [m].

        Args:
            body_position: World body origin, (3,) or (N, 3) [m].
            feet_body: Foot tips in the body frame, (4, 3) or (N, 4, 3) [m], legs in the
                order of ``LEGS``.
            check_strokes: Also check the cylinder strokes.

        Raises:
            WorkspaceError: A foot is outside its leg's workspace.
        """
        feet = np.asarray(feet_body, dtype=float)
        single = feet.ndim == 2
        feet = feet.reshape(-1, len(LEGS), 3)
        kinematics = legs_kinematics(self.design)
        angles = np.stack([
            kinematics[leg].joints(body_to_leg(feet[:, i], self.design.hips.of(leg)),
                                   check_strokes)
            for i, leg in enumerate(LEGS)], axis=1)
        q = self.configuration(np.atleast_2d(body_position), angles)
        return q[0] if single else q

    def center_of_mass(self, q: ArrayLike) -> Array:
        """Whole-robot centre of mass [m] in the world, (3,) or (N, 3) for ``q`` (N, nq)."""
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        out = np.array([pin.centerOfMass(self.model, self._data, qi, False)
                        for qi in configurations])
        return out[0] if np.ndim(q) == 1 else out

    def foot_positions(self, q: ArrayLike) -> Array:
        """World foot tips [m] (4, 3) of one configuration, legs in the order of ``LEGS``."""
        pin.framesForwardKinematics(self.model, self._data, np.asarray(q, dtype=float))
        return np.array([self._data.oMf[f].translation for f in self.foot_frames])


def _build(design: Design) -> RobotModel:
    urdf = robot_urdf(design)
    try:
        model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as error:
        raise QuadcrawlError(f"Pinocchio could not load the URDF of {design.source}: "
                             f"{error}") from error
    joint_q = {}
    for leg in LEGS:
        for joint in JOINTS:
            name = joint_name(leg, joint)
            if not model.existJointName(name):
                raise QuadcrawlError(f"the URDF of {design.source} has no joint {name!r}")
            joint_q[name] = int(model.joints[model.getJointId(name)].idx_q)
    feet = tuple(int(model.getFrameId(foot_frame(leg))) for leg in LEGS)
    return RobotModel(design, urdf, model, MappingProxyType(joint_q), feet, model.createData())


@functools.lru_cache(maxsize=16)
def robot_model(design: Design) -> RobotModel:
    """Build (or reuse) the Pinocchio model of ``design``, cached per design.

    Raises:
        QuadcrawlError: Pinocchio rejects the generated URDF.
        WorkspaceError: A cylinder stroke cannot close its mount triangle.
    """
    return _build(design)
