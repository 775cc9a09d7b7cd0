r"""Joint angles of the leg's serial equivalent, for the URDF and Pinocchio.

The paper's sagittal mechanism is a closed chain; its foot tip is (eqs 21-25)

.. math::

    p = R_x(\theta_{sw})^T [L_p \cos\theta,\ 0,\ L_p \sin\theta]^T,\quad
    \theta = (\gamma_l + \gamma_s)/2,\ \alpha = (\gamma_s - \gamma_l)/2,\
    L_p = 4 L \cos\alpha + L_{ft}

in the paper's leg frame. The same point is reached by a serial chain, written in the
REP-103 body axes (x forward, y left, z up) at the hip:

* ``abduction``: rotation about body +x by :math:`q_0 = \theta_{sw}`;
* ``hip``: rotation about +y by :math:`q_1 = \gamma_l` (positive turns x forward-down),
  then a thigh of length 2 L along x;
* ``knee``: rotation about +y by :math:`q_2 = \gamma_s - \gamma_l = 2\alpha`, then a
  shank of length 2 L along x (absolute angle :math:`\gamma_s`);
* ``ankle``: rotation about +y by :math:`q_3 = -\alpha`, then the foot segment of length
  :math:`L_{ft}` along x (absolute angle :math:`\theta`).

Proof: the thigh and shank end at
:math:`2L(e(\gamma_l) + e(\gamma_s)) = 4L\cos\alpha\, e(\theta)` with
:math:`e(\gamma) = [\cos\gamma, 0, -\sin\gamma]` (body axes); the foot adds
:math:`L_{ft} e(\theta)`, so the sagittal point is :math:`L_p e(\theta)`, which is
``leg_to_body`` of the paper's :math:`[L_p\cos\theta, 0, L_p\sin\theta]`; the abduction
:math:`R_x^{body}(\theta_{sw})` maps :math:`[x, 0, -z]` to
:math:`[x, z\sin\theta_{sw}, -z\cos\theta_{sw}]`, which is ``leg_to_body`` of eq 25.
On the robot the pantograph keeps the foot segment along :math:`\theta`; in the serial
model the ankle is a joint whose angle is always :math:`-q_2/2`.

The angles come from :func:`~quadcrawl.kinematics.leg.forward_solution` and
:func:`~quadcrawl.kinematics.leg.inverse_solution`; nothing here re-derives the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadcrawl.design.design import Cylinders, LegGeometry
from quadcrawl.errors import WorkspaceError
from quadcrawl.kinematics.equations import CYLINDERS, FORWARD, evaluate
from quadcrawl.kinematics.leg import forward_solution, inverse_solution

if TYPE_CHECKING:  # CasADi loads where the joint limits are swept, not at import
    import casadi

Array = NDArray[np.float64]

#: Joint names of one leg's serial equivalent, in ``q`` order along the chain.
JOINTS: tuple[str, str, str, str] = ("abduction", "hip", "knee", "ankle")

__all__ = ["JOINTS", "JointLimits", "joint_limits", "joints_from_foot", "joints_from_lengths"]


def _angles(solution: dict[str, Array], shape: tuple[int, ...]) -> Array:
    gamma_l = solution["gamma_l"]
    gamma_s = solution["gamma_s"]
    knee = gamma_s - gamma_l
    q = np.stack([solution["theta_sw"], gamma_l, knee, -knee / 2], axis=-1)
    return q.reshape((*shape[:-1], 4))


def joints_from_lengths(leg: LegGeometry, lengths: ArrayLike,
                        cylinders: Cylinders | None = None) -> Array:
    """Serial-equivalent joint angles [rad] for cylinder lengths (up, dn, sw) [m].

    Args:
        leg: The leg geometry.
        lengths: Cylinder lengths [m], shape (3,) or (..., 3).
        cylinders: If given, the strokes are checked too.

    Returns:
        Angles (abduction, hip, knee, ankle) [rad], shape (4,) or (..., 4).

    Raises:
        WorkspaceError: The lengths are outside the workspace (or the strokes).
    """
    shape = np.shape(lengths)
    return _angles(forward_solution(leg, lengths, cylinders), shape)


def joints_from_foot(leg: LegGeometry, foot: ArrayLike,
                     cylinders: Cylinders | None = None) -> Array:
    """Serial-equivalent joint angles [rad] that put the foot tip at ``foot``.

    Args:
        leg: The leg geometry.
        foot: Foot tip(s) in the paper's leg frame [m], shape (3,) or (..., 3).
        cylinders: If given, the strokes are checked too.

    Returns:
        Angles (abduction, hip, knee, ankle) [rad], shape (4,) or (..., 4).

    Raises:
        WorkspaceError: A foot tip is outside the workspace (or the strokes).
    """
    shape = np.shape(foot)
    return _angles(inverse_solution(leg, foot, cylinders), shape)


@dataclass(frozen=True)
class JointLimits:
    r"""Joint limits of the serial equivalent implied by the cylinders.

    The abduction and hip ranges are exact images of the strokes (each angle is a
    monotonic function of one cylinder, eqs 17-20). The knee and ankle angles depend on
    two cylinders; their ranges are the bounding interval over the stroke box, clipped
    to the mechanism's own range :math:`0 < \alpha < \pi/2` (eq 22 conditions).
    Efforts and velocities are bounds from the rod forces and speeds and the largest
    :math:`|d\,cy / d\gamma|` (lever arm) and :math:`|d\gamma / d\,cy|` over the strokes.

    Attributes:
        lower: Lower limits (abduction, hip, knee, ankle) [rad].
        upper: Upper limits [rad].
        effort: Largest joint torques [N m].
        velocity: Largest joint rates [rad/s].
    """

    lower: tuple[float, float, float, float]
    upper: tuple[float, float, float, float]
    effort: tuple[float, float, float, float]
    velocity: tuple[float, float, float, float]

    def rows(self) -> list[tuple[float, float, float, float]]:
        """Per joint (lower, upper, effort, velocity), the input of ``urdf_text``."""
        return list(zip(self.lower, self.upper, self.effort, self.velocity, strict=True))


_ANGLE_OF = {"cy_up": "gamma_l", "cy_dn": "gamma_s", "cy_sw": "theta_sw"}


def _angle_functions(leg: LegGeometry) -> dict[str, casadi.Function]:
    """Per cylinder, its angle (eqs 15-20) and d angle / d length, as CasADi functions."""
    import casadi

    from quadcrawl.mathbackend.backend import CASADI

    lengths = {name: casadi.SX.sym(name) for name in CYLINDERS}
    values = evaluate(FORWARD[:6], CASADI, {**leg.as_dict(), **lengths})
    out = {}
    for cylinder, angle in _ANGLE_OF.items():
        expr = values[angle]
        out[cylinder] = casadi.Function(angle, [lengths[cylinder]],
                                        [expr, casadi.jacobian(expr, lengths[cylinder])])
    return out


def _sweep(function: casadi.Function, low: float, high: float,
           name: str) -> tuple[Array, Array]:
    lengths = np.linspace(low, high, 65)
    angle, rate = (np.asarray(v, dtype=float).ravel() for v in function.map(65)(lengths))
    if not (np.isfinite(angle).all() and np.isfinite(rate).all() and (rate != 0).all()):
        raise WorkspaceError(f"{name} stroke {low:g}-{high:g} m closes its mount triangle "
                             "(eqs 15-17)", math.nan, "m", detail="check the stroke and the D_*")
    return angle, np.abs(rate)


def joint_limits(leg: LegGeometry, cylinders: Cylinders) -> JointLimits:
    """Joint limits of the serial equivalent from the cylinders (see :class:`JointLimits`).

    Raises:
        WorkspaceError: A stroke cannot close its mount triangle (eqs 15-17).
    """
    functions = _angle_functions(leg)
    sweeps = {name: _sweep(functions[name], c.min, c.max, name)
              for name, c in zip(CYLINDERS, cylinders.as_tuple(), strict=True)}
    force = {name: c.max_force for name, c in zip(CYLINDERS, cylinders.as_tuple(), strict=True)}
    speed = {name: c.max_speed for name, c in zip(CYLINDERS, cylinders.as_tuple(), strict=True)}
    (gamma_l, rate_l), (gamma_s, rate_s), (theta_sw, rate_sw) = (
        sweeps["cy_up"], sweeps["cy_dn"], sweeps["cy_sw"])
    knee_lo = max(float(gamma_s.min() - gamma_l.max()), 0.0)
    knee_hi = min(float(gamma_s.max() - gamma_l.min()), float(np.pi))
    torque_sw = force["cy_sw"] / float(rate_sw.min())
    torque_up = force["cy_up"] / float(rate_l.min())
    torque_dn = force["cy_dn"] / float(rate_s.min())
    speed_sw = speed["cy_sw"] * float(rate_sw.max())
    speed_up = speed["cy_up"] * float(rate_l.max())
    speed_dn = speed["cy_dn"] * float(rate_s.max())
    return JointLimits(
        lower=(float(theta_sw.min()), float(gamma_l.min()), knee_lo, -knee_hi / 2),
        upper=(float(theta_sw.max()), float(gamma_l.max()), knee_hi, -knee_lo / 2),
        effort=(torque_sw, torque_up + torque_dn, torque_dn, torque_dn),
        velocity=(speed_sw, speed_up, speed_up + speed_dn, (speed_up + speed_dn) / 2),
    )
