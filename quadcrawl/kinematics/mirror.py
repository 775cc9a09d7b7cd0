"""The one frame change between a leg and the leg the paper draws (the right front leg).

Every foot is given in the paper's leg frame placed at that leg's hip (x forward, z toward
the ground, y to the robot's right), never in a mirrored frame. A leg whose mechanism is
the drawn leg's mirror image sees its foot through a :class:`Mirror`: a left leg mirrored
in y solves the drawn leg's eqs 1-25 at ``(x, -y, z)``, a hind leg mirrored front-to-back
at ``(-x, y, z)``, a left hind leg mirrored twice at ``(-x, -y, z)``. The equations stay
written once (:mod:`quadcrawl.kinematics.equations`); the sign flip itself is
:class:`~quadcrawl.kinematics.frames.Mirror`, and this module applies it to the numeric
path (the CasADi graphs and the SymPy forms apply the same ``Mirror.axes``).

With ``S = diag(sx, sy, 1)`` (its own inverse): ``cy_leg(p) = cy_drawn(S p)``,
``p_leg(cy) = S p_drawn(cy)``, ``J_ik,leg(p) = J_ik,drawn(S p) S`` and a foot force
``F_leg = S F_drawn``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadcrawl.design.design import LEGS, Cylinders, Design, LegGeometry
from quadcrawl.kinematics import leg as drawn
from quadcrawl.kinematics.frames import IDENTITY, Mirror
from quadcrawl.kinematics.joints import JointLimits, joint_limits, joints_from_foot

__all__ = ["IDENTITY", "LegKinematics", "Mirror", "leg_kinematics", "legs_kinematics"]

Array = NDArray[np.float64]




@dataclass(frozen=True)
class LegKinematics:
    """One leg of a design: its geometry, cylinders and mirror, and its kinematics.

    Every method takes and returns feet in that leg's paper frame at its hip [m] and
    cylinder arrays in the order (up, dn, sw) [m], like :mod:`quadcrawl.kinematics.leg`.
    """

    name: str
    geometry: LegGeometry
    cylinders: Cylinders
    mirror: Mirror

    @classmethod
    def of(cls, design: Design, leg: str) -> LegKinematics:
        """The kinematics of leg ``leg`` (``"LF"``, ...) of ``design``."""
        return cls(leg, design.leg_of(leg), design.cylinders_of(leg), Mirror.of(design, leg))

    def _strokes(self, check_strokes: bool) -> Cylinders | None:
        return self.cylinders if check_strokes else None

    def ik(self, foot: ArrayLike, check_strokes: bool = True) -> Array:
        """Cylinder lengths [m] for foot tips [m] (eqs 1-14 of the drawn leg at ``S p``)."""
        return drawn.inverse_kinematics(self.geometry, self.mirror.point(foot),
                                        self._strokes(check_strokes))

    def fk(self, lengths: ArrayLike, check_strokes: bool = True) -> Array:
        """Foot tips [m] for cylinder lengths [m] (``S`` times eqs 15-25 of the drawn leg)."""
        return self.mirror.point(drawn.forward_kinematics(self.geometry, lengths,
                                                          self._strokes(check_strokes)))

    def inverse_solution(self, foot: ArrayLike,
                         check_strokes: bool = False) -> dict[str, Array]:
        """Every quantity of eqs 1-14 (angles of the drawn leg's equations at ``S p``)."""
        return drawn.inverse_solution(self.geometry, self.mirror.point(foot),
                                      self._strokes(check_strokes))

    def joints(self, foot: ArrayLike, check_strokes: bool = True) -> Array:
        """Serial-equivalent joint angles [rad] (abduction, hip, knee, ankle) for a foot [m].

        The drawn leg's angles at ``S p``: the URDF mirrors the leg's chain (its
        abduction axis, its hip's turn; :mod:`quadcrawl.model.urdf`), not its angles.
        """
        return joints_from_foot(self.geometry, self.mirror.point(foot),
                                self._strokes(check_strokes))

    def joint_limits(self) -> JointLimits:
        """The serial equivalent's joint limits of this leg's strokes (mirror-free)."""
        return joint_limits(self.geometry, self.cylinders)

    def ik_jacobian(self, foot: ArrayLike) -> Array:
        """``d cy / d p`` [m/m], shape (..., 3, 3): ``J_drawn(S p) S``."""
        return drawn.ik_jacobian(self.geometry, self.mirror.point(foot)) * np.asarray(
            self.mirror.signs)

    def cylinder_speeds(self, foot: ArrayLike, velocity: ArrayLike) -> Array:
        """Cylinder speeds [m/s] for a foot velocity [m/s]."""
        return drawn.cylinder_speeds(self.geometry, self.mirror.point(foot),
                                     self.mirror.point(velocity))

    def cylinder_forces(self, foot: ArrayLike, force: ArrayLike) -> Array:
        """Rod forces [N] that balance a foot force [N] (leg frame) at ``foot``."""
        return drawn.cylinder_forces(self.geometry, self.mirror.point(foot),
                                     self.mirror.point(force))

    def foot_force(self, foot: ArrayLike, cylinder_forces: ArrayLike) -> Array:
        """Force [N] at the foot tip (leg frame) for rod forces [N]."""
        return self.mirror.point(drawn.foot_force(self.geometry, self.mirror.point(foot),
                                                  cylinder_forces))

    def cylinder_rates(self, foot: ArrayLike, velocity: ArrayLike,
                       acceleration: ArrayLike) -> tuple[Array, Array, Array]:
        """Cylinder lengths [m], speeds [m/s], accelerations [m/s^2] along a foot motion."""
        return drawn.cylinder_rates(self.geometry, self.mirror.point(foot),
                                    self.mirror.point(velocity),
                                    self.mirror.point(acceleration))


def leg_kinematics(design: Design, leg: str) -> LegKinematics:
    """The kinematics of one leg of ``design`` (its geometry, cylinders and mirror)."""
    return LegKinematics.of(design, leg)


def legs_kinematics(design: Design) -> dict[str, LegKinematics]:
    """The kinematics of every leg, by name in the order of :data:`~quadcrawl.design.LEGS`."""
    return {name: LegKinematics.of(design, name) for name in LEGS}
