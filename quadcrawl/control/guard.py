r"""The FPFC step's guards: input faults and the strokes' bound on the attitude changes.

Both are written over a :class:`~quadcrawl.mathbackend.backend.MathBackend`, so the NumPy
reference, the CasADi graph and the generated C share them
(:func:`~quadcrawl.control.fpfc.fpfc_step` calls them; the constants they read are
:class:`~quadcrawl.control.parameters.FpfcModel`'s).

**Input faults.** An input sample is valid when every entry lies in its range
(:func:`input_ranges`); a NaN fails every comparison and an infinity every finite bound,
so one closed-interval test per entry catches non-finite and out-of-range values alike.
The ranges come from what the step can mean:

* ``t`` within :data:`MAX_TIME` of the start of the gait (116 days; far below the
  2^53 resolution limit of the phase's ``fmod``);
* ``roll`` and ``pitch`` within :data:`MAX_TILT` (pi/2: beyond it the body is on its side
  and the attitude law has no meaning);
* foot forces within :data:`MAX_FORCE` either way (a sensor range; any finite force is
  only compared with the contact force);
* measured cylinder lengths within the stroke widened by :data:`LENGTH_MARGIN` strokes on
  each side (a reading farther out is no cylinder of this design);
* the two switches in ``[0, 1]``.

On a fault :func:`sanitised` replaces every bad entry by a neutral value (the time by
the previous tick's, so ``dt = 0``; angles by 0; forces by 0; lengths by mid-stroke;
switches by 0) so that no NaN enters the step; the step then holds its state, outputs
zero rates and raises its ``fault`` output. The next valid sample recovers: the state
is the last valid one, and ``dt`` from it is clipped to ``max_dt`` as always.

**Attitude bound.** :func:`leg_travel` is how far each leg can lengthen and shorten
from its nominal mid-stance foothold, straight along the leg frame's z (toward the
ground), before a cylinder leaves its stroke or the foot leaves the workspace of the leg
equations; :func:`bounded_changes` clips the attitude law's length changes to it, so a
tilt of any size commands at most the leg change the strokes can make.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from math import pi
from typing import Any

import numpy as np

from quadcrawl.control.parameters import FpfcModel
from quadcrawl.design.design import LEGS
from quadcrawl.kinematics.equations import (
    CYLINDERS,
    FOOT,
    INVERSE,
    INVERSE_CONDITIONS,
    evaluate,
    slack,
)
from quadcrawl.kinematics.frames import axes_body_to_leg
from quadcrawl.mathbackend.backend import NUMPY, MathBackend
from quadcrawl.mathbackend.operations import both, clip, flag, negation, select

#: Largest |t| the step accepts [s] (116 days).
MAX_TIME = 1.0e7
#: Largest |roll| and |pitch| the step accepts [rad].
MAX_TILT = pi / 2
#: Largest |foot force| the step accepts [N].
MAX_FORCE = 1.0e7
#: How far beyond either end of its stroke a measured length may read, in strokes.
LENGTH_MARGIN = 1.0
#: Scan step and bisection resolution of :func:`leg_travel` [m].
TRAVEL_STEP = 1.0e-3
TRAVEL_TOLERANCE = 1.0e-6


def input_ranges(model: FpfcModel) -> dict[str, tuple[float, float]]:
    """The closed range ``(low, high)`` of every input entry, by name (units of the entry)."""
    ranges: dict[str, tuple[float, float]] = {
        "t": (-MAX_TIME, MAX_TIME), "roll": (-MAX_TILT, MAX_TILT),
        "pitch": (-MAX_TILT, MAX_TILT)}
    for leg in LEGS:
        ranges[f"{leg}_force"] = (-MAX_FORCE, MAX_FORCE)
    for leg in LEGS:
        for name, c in zip(CYLINDERS, model.cylinders_of(leg).as_tuple(), strict=True):
            margin = LENGTH_MARGIN * (c.max - c.min)
            ranges[f"{leg}_{name}"] = (c.min - margin, c.max + margin)
    ranges["use_contact"] = ranges["use_attitude"] = (0.0, 1.0)
    return ranges


def _neutral(model: FpfcModel, name: str, t_prev: Any) -> Any:
    """The value that replaces a bad entry ``name``."""
    if name == "t":
        return t_prev
    for leg in LEGS:
        for cy, c in zip(CYLINDERS, model.cylinders_of(leg).as_tuple(), strict=True):
            if name == f"{leg}_{cy}":
                return 0.5 * (c.min + c.max) + 0.0 * t_prev
    return 0.0 * t_prev


def sanitised(m: MathBackend, model: FpfcModel, inputs: dict[str, Any],
              t_prev: Any) -> tuple[dict[str, Any], Any]:
    """Return the inputs with every bad entry replaced by a neutral value, and the fault flag.

    Args:
        m: The math backend.
        model: The controller's constants (strokes).
        inputs: The input entries by name.
        t_prev: The previous tick's time [s] (the state's ``t_prev``).

    Returns:
        ``(inputs, fault)``: the safe entries by name, and 1.0 where any entry was bad.
    """
    valid: Any = 1.0
    safe = {}
    for name, (low, high) in input_ranges(model).items():
        value = inputs[name]
        ok = both(flag(m, value >= low), flag(m, value <= high))
        valid = both(valid, ok)
        safe[name] = select(m, ok, value, _neutral(model, name, t_prev))
    fault = negation(valid)
    safe["t"] = select(m, fault, t_prev, safe["t"])
    return safe, fault


def _inside(model: FpfcModel, leg: str, points: np.ndarray) -> np.ndarray:
    """Which foot tips (N, 3) [m] of ``leg`` (its leg frame) are in its workspace and strokes."""
    points = model.mirror_of(leg).point(points)
    known = {**model.leg_of(leg).as_dict(), **{n: points[:, k] for k, n in enumerate(FOOT)}}
    with np.errstate(all="ignore"):
        values = evaluate(INVERSE, NUMPY, known)
        inside = np.ones(points.shape[0], dtype=bool)
        for c in INVERSE_CONDITIONS:
            inside &= np.asarray(slack(c, NUMPY, values)) > 0.0
        for n, c in zip(CYLINDERS, model.cylinders_of(leg).as_tuple(), strict=True):
            inside &= (values[n] >= c.min) & (values[n] <= c.max)
    return inside


def _reach(model: FpfcModel, leg: str, point: Sequence[float], direction: float) -> float:
    """Largest move [m] of ``point`` along ``direction`` * leg-frame z that stays inside.

    The moves are scanned in steps of :data:`TRAVEL_STEP` up to the leg's length, so the
    first exit is found (the workspace is not convex along the line), then bisected.
    """
    start = np.asarray(point, dtype=float)
    axis = np.array([0.0, 0.0, direction])

    def inside(moves: np.ndarray) -> np.ndarray:
        return _inside(model, leg, start + moves[:, None] * axis)

    geometry = model.leg_of(leg)
    moves = np.arange(0.0, 4.0 * geometry.L + geometry.L_ft, TRAVEL_STEP)
    outside = np.flatnonzero(~inside(moves))
    if outside.size == 0:
        return float(moves[-1])
    if outside[0] == 0:
        return 0.0
    low, high = float(moves[outside[0] - 1]), float(moves[outside[0]])
    while high - low > TRAVEL_TOLERANCE:
        middle = 0.5 * (low + high)
        low, high = (middle, high) if inside(np.array([middle]))[0] else (low, middle)
    return low


@lru_cache(maxsize=32)
def leg_travel(model: FpfcModel) -> tuple[tuple[float, float], ...]:
    """Per leg (order of ``LEGS``): how far it may ``(shorten, lengthen)`` [m] from mid-stance.

    Both are >= 0: the largest moves of the nominal mid-stance foot tip up and down along
    the leg frame's z that keep the foot in the workspace and every cylinder in its
    stroke (a scan, then a bisection to :data:`TRAVEL_TOLERANCE`).
    """
    out = []
    for leg in LEGS:
        hip = model.gait.hip(leg)
        foot = model.gait.stance_foot(leg)
        point = axes_body_to_leg([f - h for f, h in zip(foot, hip, strict=True)])
        out.append((_reach(model, leg, point, -1.0), _reach(model, leg, point, 1.0)))
    return tuple(out)


def bounded_changes(m: MathBackend, travel: Sequence[tuple[float, float]],
                    changes: Sequence[Any]) -> list[Any]:
    """The leg-length changes [m] (positive: longer) clipped to each leg's travel."""
    return [clip(m, change, -shorten, lengthen)
            for change, (shorten, lengthen) in zip(changes, travel, strict=True)]
