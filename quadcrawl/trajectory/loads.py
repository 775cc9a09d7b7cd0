r"""Quasi-static loads of a plan: the robot's weight over its stance feet, and the rod forces.

The model is deliberately simple (feasibility, not simulation):

* The whole robot's weight :math:`W = m g` (body, payload and the four legs,
  :attr:`~quadcrawl.design.design.Design.total_mass`: an upper bound of what the stance
  cylinders carry) acts at the centre of mass :math:`c`: the mass-weighted mean of the
  body's and the payload's centres of mass and of each leg's mass at its hip, in the body
  frame.
* The ground pushes each stance foot straight up by :math:`f_i` (flat ground, no
  friction forces), with the body at rest: static equilibrium of the support polygon,
  :math:`\sum f_i = W` and :math:`\sum f_i (x_i, y_i) = W (c_x, c_y)`. On three feet this
  is one solution; on four, the least-squares (minimum-norm) one, a statically
  indeterminate support shared as evenly as the equilibrium allows. A negative
  :math:`f_i` means the centre of mass is outside the support (a stability matter,
  reported by the margins), and its magnitude is still checked.
* Each stance leg balances its foot force through its cylinders by the transpose of the
  IK Jacobian, :func:`~quadcrawl.kinematics.leg.cylinder_forces` (virtual work); swing
  legs carry nothing (their own weight and inertia are left out).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from quadcrawl.constants import GRAVITY
from quadcrawl.design.design import LEGS, Design
from quadcrawl.kinematics.frames import axes_body_to_leg
from quadcrawl.kinematics.leg import cylinder_forces
from quadcrawl.trajectory.plan import GaitPlan

Array = NDArray[np.float64]


def centre_of_mass(design: Design) -> Array:
    """The robot's centre of mass in the body frame [m], shape (3,) (legs at their hips)."""
    m = design.leg_masses
    leg = m.hip + m.thigh + m.shank + m.foot
    points = [np.asarray(design.body.com, float), np.asarray(design.payload.com, float),
              *(np.asarray(design.hips.of(name), float) for name in LEGS)]
    masses = np.array([design.body.mass, design.payload.mass, *(leg for _ in LEGS)])
    return np.einsum("k,kj->j", masses, np.stack(points)) / masses.sum()


def stance_forces(design: Design, plan: GaitPlan) -> Array:
    """Vertical ground force on each foot [N], shape (T, 4); 0 on a swinging foot.

    Static equilibrium of the support polygon (see the module): per sample, the
    minimum-norm ``f`` with ``A f = W (1, c_x, c_y)``, ``A`` the rows ``1, x_i, y_i`` of
    the stance feet in the body frame.
    """
    weight = design.total_mass * GRAVITY
    centre = centre_of_mass(design)
    target = weight * np.array([1.0, centre[0], centre[1]])
    feet = np.asarray(plan.foot_body.position)
    contact = np.asarray(plan.contact)
    forces = np.zeros(contact.shape)
    for pattern in np.unique(contact, axis=0):
        rows = np.all(contact == pattern, axis=1)
        legs = np.flatnonzero(pattern)
        if legs.size == 0:
            continue
        xy = feet[rows][:, legs, :2]  # (n, k, 2)
        system = np.concatenate([np.ones((*xy.shape[:2], 1)), xy], axis=2)  # (n, k, 3)
        solved = np.linalg.pinv(np.swapaxes(system, 1, 2)) @ target  # (n, k)
        block = forces[rows]
        block[:, legs] = solved
        forces[rows] = block
    return forces


def rod_forces(design: Design, plan: GaitPlan, leg: str, foot_force: Array) -> Array:
    """Rod forces (up, dn, sw) [N], shape (T, 3), that hold ``leg``'s foot force.

    Args:
        design: The robot.
        plan: The plan (its leg-frame feet).
        leg: The leg.
        foot_force: The ground's upward force on the foot [N], shape (T,)
            (:func:`stance_forces`).

    Raises:
        WorkspaceError: A foot of the plan is outside the workspace.
    """
    i = LEGS.index(leg)
    pushed = np.zeros((foot_force.shape[0], 3))
    pushed[:, 2] = -foot_force  # the leg pushes the ground down (body frame)
    return cylinder_forces(design.leg, plan.foot_leg.position[:, i], _to_leg(pushed))


def _to_leg(vectors: Array) -> Array:
    """Body-frame vectors (T, 3) in the paper's leg frame (y and z reversed)."""
    return np.stack(axes_body_to_leg([vectors[:, 0], vectors[:, 1], vectors[:, 2]]), axis=-1)
