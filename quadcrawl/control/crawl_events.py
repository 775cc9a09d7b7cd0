r"""The event-driven crawl: the gait phase as a state that waits for safe lift-offs.

With ``gait.timing = "events"`` the FPFC step (:mod:`quadcrawl.control.fpfc`) does not
read the gait at the clock time but at its own gait time :math:`\tau`, advanced by
:math:`\dot\tau = r` with a rate :math:`r \in [0, 1]`. Leg :math:`j` may lift off only when

* the leg that swung before it (the previous lift-off of the cycle) has touched down
  and carries load (normal force above ``fpfc.contact_force``), and
* the three feet that will remain carry load, and the measured centre of mass (the
  body-frame COM of the design turned by the measured roll and pitch) projects inside
  their triangle (forward kinematics of the measured cylinders) by at least
  ``fpfc.liftoff_margin`` (rigid feet can rock the body onto a diagonal: then one of the
  three carries nothing, and lifting the fourth would leave two),

and the gait time may not pass a swing leg's *touch-down deadline* until that leg has
touched down and carries load. The deadline (:func:`touchdown_deadlines`) is read off the
plan: the latest gait time at which the planned centre of mass is still inside the
triangle of the other three feet by ``fpfc.liftoff_margin`` even while the body brakes
(a stop shifts the zero-moment point toward the edge the body moves to). The body sway
crosses the diagonal soon after a front foot lands (50 mm of static margin at the
touch-down of the reference, none 0.2 s later, at 0.2 m/s); a foot that lands late (a
hole, a ground lower than expected) would otherwise leave the robot on two feet while
the body moves on. For the reference the front legs' deadlines are 0.09 s *before*
their planned touch-downs: braking at that speed takes margin.

A hold longer than ``fpfc.stall_timeout_s`` is reported (the step's ``stall_timeout``
output); the lift-off still waits for its support (releasing it after the timeout tilted
the body by up to 6 deg on the random terrains, errata S8). Written over the math backend,
so it is in the generated C.

The rate brakes smoothly: its target is :math:`\min(1, D / T_b)` with :math:`D` the gait
time left to the nearest lift-off that is not yet allowed and :math:`T_b = T_r / 2`, and
:math:`r` follows it at most :math:`1 / T_r` per second, :math:`T_r` the braking time
(``stability.braking_time_s``, default :data:`RAMP_TIME`), so the commands never step;
:math:`\tau` never passes a forbidden lift-off. A linear ramp from 1 to 0 in :math:`T_r`
covers :math:`T_r / 2` of gait time, so a stop begun :math:`T_b` before the held event is
that ramp (a fixed :math:`T_b` shorter than :math:`T_r / 2` would cut a longer ramp short:
the gait time's step is capped at half the gap left). The planned velocities are scaled
by :math:`r` (the chain rule), so the rates fed forward stay consistent with the commands.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from quadcrawl.constants import GRAVITY
from quadcrawl.design.design import BRAKING_TIME, LEGS
from quadcrawl.gait.crawl import CrawlGait, foot_body
from quadcrawl.mathbackend.backend import NUMPY, MathBackend
from quadcrawl.mathbackend.operations import (
    FLAG_ON,
    both,
    clip,
    flag,
    select,
    smaller,
)

#: Time the rate takes at least to go from 0 to 1 or back [s]: the default of the braking
#: time (``design.stability.braking_time``, which a stoppable body sway plans its stops
#: with; the FPFC step passes the design's).
RAMP_TIME = BRAKING_TIME
#: Gait time before a held lift-off over which the rate brakes to zero [s], for the default
#: braking time: half of it, the gait time a linear ramp from 1 to 0 covers (see
#: :func:`brake_distance`).
BRAKE_TIME = RAMP_TIME / 2
#: The gait time left [s] that counts as "no lift-off to wait for".
FAR = 1.0e3
#: Time step [s] over which :func:`touchdown_deadlines` samples the plan.
DEADLINE_STEP = 0.005
#: Samples of :data:`DEADLINE_STEP` a deadline lies at least after its touch-down, so the
#: swing ends and the hole search starts before the gait time stops (it never reaches a
#: deadline, it approaches it).
SEARCH_STEPS = 6
#: Body state entries of the event timing: the gait time [s], its rate and the hold [s].
EVENT_STATE: tuple[str, ...] = ("gait_t", "gait_rate", "stall")


def level_xy(point: Sequence[Any], trig: tuple[Any, Any, Any, Any]) -> tuple[Any, Any]:
    """X and y of a body-frame point in the level frame: rows 1-2 of ``R_y(pitch) R_x(roll)``."""
    sr, cr, sp, cp = trig
    return (cp * point[0] + sp * sr * point[1] + sp * cr * point[2],
            cr * point[1] - sr * point[2])


def triangle_margin(m: MathBackend, point: tuple[Any, Any],
                    corners: Sequence[tuple[Any, Any]]) -> Any:
    """Signed distance [m] of ``point`` inside the triangle ``corners`` (negative outside).

    The smallest distance to the three edges, signed by the triangle's orientation; a
    degenerate triangle (area below 1 mm^2) counts as far outside.
    """
    (ax, ay), (bx, by), (cx, cy) = corners
    area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    sign = select(m, flag(m, area > 0.0), 1.0, -1.0)
    margin: Any = None
    for (px, py), (qx, qy) in (((ax, ay), (bx, by)), ((bx, by), (cx, cy)), ((cx, cy), (ax, ay))):
        length = m.sqrt((qx - px) * (qx - px) + (qy - py) * (qy - py) + 1e-12)
        distance = sign * ((qx - px) * (point[1] - py) - (qy - py) * (point[0] - px)) / length
        margin = distance if margin is None else smaller(m, margin, distance)
    return select(m, flag(m, sign * area > 1e-6), margin, -FAR)


def liftoff_permissions(m: MathBackend, sequence: Sequence[str], feet: dict[str, Any],
                        com: tuple[Any, Any], touched: dict[str, Any],
                        forces: dict[str, Any], contact_force: float, margin: float
                        ) -> dict[str, Any]:
    """Return per leg the flag "it may lift off now" (see the module docstring).

    Args:
        m: The math backend.
        sequence: The legs in the order of their lift-offs.
        feet: Measured feet per leg, level-frame (x, y) [m].
        com: Measured centre of mass, level-frame (x, y) [m].
        touched: Per leg, the flag "touched down since its lift-off".
        forces: Per leg, the measured normal force [N].
        contact_force: Force above which a foot carries load [N].
        margin: The lift-off margin [m].
    """
    out = {}
    for k, leg in enumerate(sequence):
        before = sequence[k - 1]
        others = [other for other in LEGS if other != leg]
        inside = flag(m, triangle_margin(m, com, [feet[o] for o in others]) >= margin)
        for other in others:
            inside = both(inside, flag(m, forces[other] > contact_force))
        out[leg] = both(landed(m, touched[before], forces[before], contact_force), inside)
    return out


def landed(m: MathBackend, touched: Any, force: Any, contact_force: float) -> Any:
    """Flag: a leg has touched down since its lift-off and carries load (force [N])."""
    return both(flag(m, touched > FLAG_ON), flag(m, force > contact_force))


def touchdown_deadlines(gait: CrawlGait, com: Sequence[float], margin: float,
                        braking_time: float = RAMP_TIME) -> dict[str, float]:
    """Per leg, the gait time [s] the body may not pass before the leg has landed.

    The latest time from the leg's planned touch-down on at which the plan's centre of
    mass (``com``, body frame [m]) is inside the triangle of the other three planned feet
    (body frame, level) by at least ``margin`` [m] *while braking*: the margin less the
    shift of the zero-moment point a stop from the plan's speed toward the nearest edge
    causes (COM height times that speed over gravity times the ``braking_time`` [s],
    default :data:`RAMP_TIME`). Sampled
    every :data:`DEADLINE_STEP`, searched back to mid-swing, capped at the next lift-off of
    any leg (which waits for this touch-down anyway). Times are in ``[0, period)``.
    """
    period = gait.period
    out = {}
    for leg in LEGS:
        touch = gait.touch_down(leg)
        window = min((gait.lift_off(o) - touch) % period for o in LEGS)
        if window <= SEARCH_STEPS * DEADLINE_STEP:  # no four-leg phase to wait in
            out[leg] = float((touch + window) % period)
            continue
        times = touch + np.arange(0.0, window + 0.5 * DEADLINE_STEP, DEADLINE_STEP)
        others = [o for o in LEGS if o != leg]
        feet = [np.asarray(foot_body(NUMPY, gait, o, times)[0]) for o in others]
        static = triangle_margin(NUMPY, (com[0], com[1]), [(f[0], f[1]) for f in feet])
        height = com[2] - float(np.mean([f[2] for f in feet]))
        closing = np.maximum(0.0, -np.gradient(static, times))
        braking = static - height * closing / (GRAVITY * braking_time)
        safe = braking >= margin
        last = int(np.argmin(safe)) - 1 if not safe.all() else len(times) - 1
        out[leg] = float(times[max(last, SEARCH_STEPS)] % period)
    return out


def brake_distance(braking_time: float) -> float:
    """Gait time [s] a linear ramp of the rate from 1 to 0 in ``braking_time`` [s] covers."""
    return braking_time / 2


def advance_gait(m: MathBackend, events: Sequence[tuple[float, Any]], period: float, dt: Any,
                 old: dict[str, Any], ramp_time: float = RAMP_TIME
                 ) -> tuple[Any, Any, Any, Any]:
    """Advance the gait time by one tick.

    Args:
        m: The math backend.
        events: The gait times in ``[0, period)`` [s] the gait time may not pass (each
            lift-off, each touch-down deadline), each with its flag "allowed now"
            (:func:`liftoff_permissions`, :func:`landed`).
        period: The gait cycle [s].
        dt: The tick [s].
        old: The previous :data:`EVENT_STATE` entries.
        ramp_time: Time the rate takes at least from 1 to 0 [s] (the braking time); the
            braking starts :func:`brake_distance` of gait time before a held event.

    Returns:
        ``(gait_t, gait_rate, stall, holding)``: the new state and the flag "the phase is
        held back by a lift-off not yet allowed".
    """
    tau, rate = old["gait_t"], old["gait_rate"]
    left: Any = FAR + 0.0 * tau
    for when, allowed in events:
        until = m.fmod(m.fmod(when - tau, period) + period, period)  # in [0, period)
        left = select(m, allowed, left, smaller(m, left, until))
    target = clip(m, left / brake_distance(ramp_time), 0.0, 1.0)
    step = dt / ramp_time
    new_rate = clip(m, target, rate - step, rate + step)
    new_rate = clip(m, new_rate, 0.0, 1.0)
    new_tau = tau + smaller(m, new_rate * dt, 0.5 * left)
    holding = flag(m, target < 1.0)
    stall = select(m, holding, old["stall"] + dt, 0.0 * dt)
    return new_tau, new_rate, stall, holding


def stalled_too_long(m: MathBackend, stall: Any, timeout: float) -> Any:
    """Flag: the phase has held longer than ``timeout`` [s]."""
    return flag(m, stall > timeout)

