"""Leg kinematics, numeric: the fast NumPy batch path and the Jacobians.

All positions are in the paper's leg frame (origin at the hip, x forward, z toward the
ground, y to the robot's right; see :mod:`quadcrawl.kinematics.frames` for the body frame).
Cylinder arrays are ordered (up, dn, sw). Every function accepts one point of shape (3,)
or a batch of shape (..., 3) and returns the same leading shape.

Nothing here returns a NaN: a point outside the workspace raises
:class:`~quadcrawl.errors.WorkspaceError` naming the violated condition, by how much and
at which sample of the batch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadcrawl.design.design import Cylinders, LegGeometry
from quadcrawl.errors import WorkspaceError
from quadcrawl.kinematics.equations import (
    CYLINDERS,
    FOOT,
    FORWARD,
    FORWARD_CONDITIONS,
    FORWARD_INPUT_CONDITIONS,
    INVERSE,
    INVERSE_CONDITIONS,
    Condition,
    evaluate,
    slack,
)
from quadcrawl.mathbackend.backend import NUMPY

Array = NDArray[np.float64]


def _as_points(values: ArrayLike, what: str) -> Array:
    points = np.asarray(values, dtype=float)
    if points.shape[-1:] != (3,):
        raise WorkspaceError(f"{what} must have shape (..., 3)", math.nan, "",
                             detail=f"got shape {points.shape}")
    bad = ~np.isfinite(points).all(axis=-1)
    if bad.any():
        index = int(np.flatnonzero(bad.reshape(-1))[0])
        raise WorkspaceError(f"{what} must be finite", math.nan, "", index,
                             detail=f"got {points.reshape(-1, 3)[index].tolist()}")
    return points


def _check(conditions: Sequence[Condition], values: dict[str, Any]) -> None:
    """Raise WorkspaceError for the first condition that fails at any sample."""
    for c in conditions:
        s = np.atleast_1d(np.asarray(slack(c, NUMPY, values), dtype=float))
        failing = ~(s > 0.0)
        if failing.any():
            worst = int(np.argmin(np.where(np.isnan(s), -np.inf, s)))
            excess = -float(s[worst])  # NaN: no amount; -inf: too large to compute
            raise WorkspaceError(c.name, excess, c.unit, worst if s.size > 1 else None)


def _stroke_conditions(cylinders: Cylinders) -> tuple[Condition, ...]:
    out = []
    for name, cylinder in zip(CYLINDERS, cylinders.as_tuple(), strict=True):
        lo, hi = cylinder.min, cylinder.max
        out.append(Condition(f"{name} >= {lo:g} m (stroke min)", "m",
                             lambda m, c, lo=lo: c - lo + 1e-12, (name,)))
        out.append(Condition(f"{name} <= {hi:g} m (stroke max)", "m",
                             lambda m, c, hi=hi: hi - c + 1e-12, (name,)))
    return tuple(out)


def _run(steps: Sequence[Any], leg: LegGeometry, names: Sequence[str], points: Array,
         before: Sequence[Condition], after: Sequence[Condition]) -> dict[str, Any]:
    flat = points.reshape(-1, 3)
    known = {**leg.as_dict(), **{n: flat[:, i] for i, n in enumerate(names)}}
    # A huge input overflows to inf, which the conditions then refuse: no warning first.
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        _check(before, known)
        values = evaluate(steps, NUMPY, known)
        _check(after, values)
    return values


def inverse_solution(leg: LegGeometry, foot: ArrayLike,
                     cylinders: Cylinders | None = None) -> dict[str, Array]:
    """Every quantity of eqs 1-14 for foot tips ``foot`` [m], flattened to shape (N,).

    Args:
        leg: The leg geometry.
        foot: Foot tip(s) in the paper's leg frame [m], shape (3,) or (..., 3).
        cylinders: If given, the strokes are checked too.

    Raises:
        WorkspaceError: A point is outside the workspace.
    """
    points = _as_points(foot, "foot tip")
    # The lengths must be ones the FK takes back: at a flat mount triangle's edge (beta a
    # rounding above 0) the cosine rule of eqs 15-17 rounds to exactly 1.
    after = (INVERSE_CONDITIONS + FORWARD_INPUT_CONDITIONS
             + (_stroke_conditions(cylinders) if cylinders else ()))
    return _run(INVERSE, leg, FOOT, points, (), after)


def forward_solution(leg: LegGeometry, lengths: ArrayLike,
                     cylinders: Cylinders | None = None) -> dict[str, Array]:
    """Every quantity of eqs 15-25 for cylinder lengths [m], flattened to shape (N,)."""
    points = _as_points(lengths, "cylinder lengths")
    before = (_stroke_conditions(cylinders) if cylinders else ()) + FORWARD_INPUT_CONDITIONS
    return _run(FORWARD, leg, CYLINDERS, points, before, FORWARD_CONDITIONS)


def _stack(values: dict[str, Array], names: Sequence[str], shape: tuple[int, ...]) -> Array:
    return np.stack([values[n] for n in names], axis=-1).reshape(shape)


def inverse_kinematics(leg: LegGeometry, foot: ArrayLike,
                       cylinders: Cylinders | None = None) -> Array:
    """Cylinder lengths (up, dn, sw) [m] that put the foot tip at ``foot`` (eqs 1-14).

    Args:
        leg: The leg geometry.
        foot: Foot tip(s) in the paper's leg frame [m], shape (3,) or (..., 3).
        cylinders: If given, lengths outside the strokes raise too.

    Raises:
        WorkspaceError: A point is outside the workspace.
    """
    shape = np.shape(foot)
    return _stack(inverse_solution(leg, foot, cylinders), CYLINDERS, shape)


def forward_kinematics(leg: LegGeometry, lengths: ArrayLike,
                       cylinders: Cylinders | None = None) -> Array:
    """Foot tip [m] in the paper's leg frame for cylinder lengths (up, dn, sw) [m] (eqs 15-25).

    Raises:
        WorkspaceError: The lengths are outside the strokes (if ``cylinders`` is given),
            cannot close the mount triangles, or put the foot outside the workspace.
    """
    shape = np.shape(lengths)
    return _stack(forward_solution(leg, lengths, cylinders), FOOT, shape)


def _jacobians(function: Any, points: Array) -> Array:
    """Evaluate a 3x3-valued CasADi function at N points; ``map`` stacks them as 3 x 3N."""
    flat = points.reshape(-1, 3)
    n = flat.shape[0]
    stacked = np.asarray(function.map(n)(flat.T))
    jac = stacked.reshape(3, n, 3).transpose(1, 0, 2)
    return jac.reshape((*points.shape[:-1], 3, 3))


def ik_jacobian(leg: LegGeometry, foot: ArrayLike) -> Array:
    """``J = d cy / d p`` [m/m] at foot tips ``foot``; shape (..., 3, 3).

    Cylinder speeds are ``J @ v`` for a foot velocity ``v`` in the leg frame.
    """
    points = _as_points(foot, "foot tip")
    inverse_solution(leg, points)  # workspace check
    from quadcrawl.kinematics import casadi_functions  # CasADi loads with the first Jacobian

    return _jacobians(casadi_functions.ik_jacobian_function(leg), points)


def fk_jacobian(leg: LegGeometry, lengths: ArrayLike) -> Array:
    """``J = d p / d cy`` [m/m] at cylinder lengths; shape (..., 3, 3)."""
    points = _as_points(lengths, "cylinder lengths")
    forward_solution(leg, points)
    from quadcrawl.kinematics import casadi_functions

    return _jacobians(casadi_functions.fk_jacobian_function(leg), points)


def cylinder_speeds(leg: LegGeometry, foot: ArrayLike, foot_velocity: ArrayLike) -> Array:
    """Cylinder speeds [m/s] for a foot velocity [m/s] at ``foot`` (``J_ik v``)."""
    return np.einsum("...ij,...j->...i", ik_jacobian(leg, foot), np.asarray(foot_velocity))


def foot_force(leg: LegGeometry, foot: ArrayLike, cylinder_forces: ArrayLike) -> Array:
    """Force [N] the leg exerts at the foot tip for cylinder rod forces [N] (static, J^T).

    By virtual work ``f . d(cy) = F . dp`` with ``d(cy) = J_ik dp``, so ``F = J_ik^T f``.
    Positive rod force pushes the cylinder longer; ``F`` is in the paper's leg frame.
    """
    jac = ik_jacobian(leg, foot)
    return np.einsum("...ji,...j->...i", jac, np.asarray(cylinder_forces, dtype=float))


def cylinder_forces(leg: LegGeometry, foot: ArrayLike, force: ArrayLike) -> Array:
    """Rod forces [N] that balance a foot force [N] at ``foot`` (``f = J_fk^T F``)."""
    jac = ik_jacobian(leg, foot)
    return np.linalg.solve(np.swapaxes(jac, -1, -2), np.asarray(force, dtype=float)[..., None])[
        ..., 0]


def cylinder_rates(leg: LegGeometry, foot: ArrayLike, velocity: ArrayLike,
                   acceleration: ArrayLike) -> tuple[Array, Array, Array]:
    """Cylinder lengths [m], speeds [m/s] and accelerations [m/s^2] along a foot motion.

    Args:
        leg: The leg geometry.
        foot: Foot tip position [m] in the leg frame, shape (..., 3).
        velocity: Foot velocity [m/s], same shape.
        acceleration: Foot acceleration [m/s^2], same shape.
    """
    points = _as_points(foot, "foot tip")
    inverse_solution(leg, points)
    v = _as_points(velocity, "foot velocity").reshape(-1, 3)
    a = _as_points(acceleration, "foot acceleration").reshape(-1, 3)
    flat = points.reshape(-1, 3)
    from quadcrawl.kinematics import casadi_functions

    mapped = casadi_functions.ik_rates_function(leg).map(flat.shape[0])
    results = mapped(flat.T, v.T, a.T)
    return tuple(np.asarray(r).T.reshape(points.shape) for r in results)  # type: ignore[return-value]
