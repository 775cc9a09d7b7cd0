"""The gait a design walks: the crawl of its ``[gait]`` table, with a body sway if asked.

:func:`plan_sway` finds a body sway (:mod:`quadcrawl.stability.sway`) and closes the
loop: the legs' share of the centre of mass depends on the sway, so it optimises with
the Pinocchio offsets of the previous sway (twice by default) and reports success only
if the Pinocchio margins of the final sway meet the requirement at every sample of a
grid four times denser than the optimiser's (and at every support event).

The sway is a function of the gait's phase (its spline has a fixed number of knots per
cycle, the feet move alike at every period), so its samples are counted per cycle:
``rate`` sets them, bounded to :data:`MIN_SWAY_SAMPLES` .. :data:`MAX_SWAY_SAMPLES`
(:func:`sway_rate`). A short period still gets enough samples for the check to agree
with the optimiser, and a long one costs no more than the reference robot's 4 s cycle
at 250 Hz.
:func:`design_gait` is the one place every consumer (trajectory, export, simulation,
report) takes the design's gait from; it keeps the sway in the disk cache
(:mod:`quadcrawl.stability.gait_cache`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcrawl.design.design import Design
from quadcrawl.errors import TrajectoryError
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.model.mass_model import RobotModel, robot_model
from quadcrawl.stability.gait_cache import cached_sway
from quadcrawl.stability.margins import (
    DEFAULT_RATE,
    MarginTrace,
    com_acceleration,
    com_trajectory,
    com_velocity,
    cycle_schedule,
    schedule_margins,
    stop_point_of,
    zmp_of,
)
from quadcrawl.stability.support import SupportSchedule
from quadcrawl.stability.sway import Sway, optimise_sway

Array = NDArray[np.float64]

#: Slack [m] of the final check of a sway against the required margin (float rounding).
CHECK_TOLERANCE = 1e-9
#: The sway is checked at this many times the optimiser's sampling rate.
CHECK_DENSITY = 4
#: Fewest samples per cycle of the sway's constraints (a 0.01 s period at 100 Hz would
#: have one, and the check of the dense grid would fail where the optimiser had none).
MIN_SWAY_SAMPLES = 64
#: Most samples per cycle of the sway's constraints: 31 per knot span of the default
#: spline, more than its curve resolves (a 60 s period at 100 Hz would be 6000, a minute of
#: IPOPT for the same sway).
MAX_SWAY_SAMPLES = 1000


@dataclass(frozen=True, eq=False)
class SwayResult:
    """A body sway checked with Pinocchio.

    Attributes:
        sway: The last optimised sway (its ``gait`` carries the body offset).
        margins: Pinocchio margins of the swayed gait on the check's dense grid, every
            one >= the requirement (the static margin, or the ZMP's with ``zmp``).
        iterations: Optimisations run (the legs' centre-of-mass share updated between).
    """

    sway: Sway
    margins: MarginTrace
    iterations: int

    @property
    def gait(self) -> CrawlGait:
        """The gait with the sway as its body offset."""
        return self.sway.gait


def _offsets(model: RobotModel, schedule: SupportSchedule, sway: Sway | None,
             zmp: bool) -> tuple[Array, Array | None]:
    """Offsets of the constrained point from the body origin without the sway's own part.

    Static: the centre of mass relative to the body origin. ZMP: the cart-table ZMP
    relative to the body origin plus the sway's ``lever * s''`` (the optimiser subtracts
    it again for the new sway), and the levers.
    """
    com = com_trajectory(model, schedule)
    if not zmp:
        return com[:, :2] - schedule.body[:, :2], None
    point, lever = zmp_of(com, com_acceleration(model, schedule.gait, schedule.times))
    offsets = point - schedule.body[:, :2]
    if sway is not None:
        period = schedule.gait.period
        offsets = offsets + lever[:, None] * np.asarray(
            sway.curve.derivative(2)(np.mod(schedule.times, period)))
    return offsets, lever


def sway_rate(rate: float, period: float) -> float:
    """The sampling rate [Hz] of a sway's constraints: ``rate`` within the per-cycle bounds.

    ``round(rate * period)`` samples per cycle, clipped to [:data:`MIN_SWAY_SAMPLES`,
    :data:`MAX_SWAY_SAMPLES`]; ``rate`` itself when within (the reference robot's 4 s at
    100 Hz: 400).
    """
    count = round(rate * period)
    bounded = min(max(count, MIN_SWAY_SAMPLES), MAX_SWAY_SAMPLES)
    return rate if bounded == count else bounded / period


def _stop_offsets(model: RobotModel, schedule: SupportSchedule, sway: Sway | None,
                  braking_time: float) -> tuple[Array, Array]:
    """The stop point's offsets from the body origin without the sway's ``s + lead s'``."""
    com = com_trajectory(model, schedule)
    point, lead = stop_point_of(com, com_velocity(model, schedule.gait, schedule.times),
                                braking_time)
    offsets = point - schedule.body[:, :2]
    if sway is not None:
        period = schedule.gait.period
        offsets = offsets - lead[:, None] * np.asarray(
            sway.curve.derivative(1)(np.mod(schedule.times, period)))
    return offsets, lead


def plan_sway(design: Design, gait: CrawlGait | None = None, *,
              required_margin: float | None = None, rate: float = DEFAULT_RATE,
              zmp: bool = False, iterations: int = 2, max_iterations: int = 5,
              stoppable: bool | None = None, **options: Any) -> SwayResult:
    """Optimise a body sway and verify it with the Pinocchio centre of mass.

    Args:
        design: The robot.
        gait: The gait (default: the design's); a body offset it has is replaced.
        required_margin: Static margin [m]; ``None``: ``design.stability.required_margin``.
        rate: Sampling rate of the constraints [Hz], within the per-cycle bounds of
            :func:`sway_rate`; the check samples :data:`CHECK_DENSITY` times as densely
            (and the support events).
        zmp: Keep the margin for the cart-table ZMP (centre of mass moved by its
            acceleration) instead of the projected centre of mass.
        stoppable: Also keep the margin for the zero-moment point of a braking stop
            begun at any sample, over ``design.stability.braking_time`` (see
            :func:`~quadcrawl.stability.sway.optimise_sway`'s ``stop``); ``None``:
            ``design.stability.stoppable``. The check then asks it too.
        iterations: Optimisations with updated leg offsets before the first check.
        max_iterations: Optimisations allowed in all; after ``iterations`` each one
            raises the optimiser's tightening by the shortfall of the check.
        **options: Passed to :func:`~quadcrawl.stability.sway.optimise_sway`.

    Raises:
        TrajectoryError: No sway exists (the reason is given) or the check kept failing.
    """
    gait = replace(CrawlGait.from_design(design) if gait is None else gait, body_offset=None)
    required = design.stability.required_margin if required_margin is None else required_margin
    model = robot_model(design)
    rate = sway_rate(rate, gait.period)
    schedule = cycle_schedule(gait, rate)
    stoppable = design.stability.stoppable if stoppable is None else stoppable
    braking = design.stability.braking_time
    offsets, lever = _offsets(model, schedule, None, zmp)
    stop = _stop_offsets(model, schedule, None, braking) if stoppable else None
    tightening = options.pop("tightening", 1e-4)
    for count in range(1, max_iterations + 1):
        sway = optimise_sway(design, schedule, offsets, required, tightening=tightening,
                             zmp_levers=lever, stop=stop, **options)
        swayed = cycle_schedule(sway.gait, rate)
        offsets, lever = _offsets(model, swayed, sway, zmp)
        stop = _stop_offsets(model, swayed, sway, braking) if stoppable else None
        if count < iterations:
            continue
        margins = schedule_margins(model, cycle_schedule(sway.gait, CHECK_DENSITY * rate),
                                   braking)
        achieved = margins.zmp_static if zmp else margins.static
        if stoppable:
            achieved = np.minimum(achieved, margins.stop_static)
        shortfall = required - float(achieved.min())
        if shortfall <= CHECK_TOLERANCE:
            return SwayResult(sway, margins, count)
        tightening += shortfall
    what = ("ZMP" if zmp else "centre of mass") + (" and stop" if stoppable else "")
    raise TrajectoryError(
        f"the body sway met the required margin {required:.4g} m in the optimiser but not "
        f"with the Pinocchio {what} after {max_iterations} iterations (worst "
        f"{float(achieved.min()):.4g} m, the gait's period {gait.period:g} s sampled "
        f"{round(rate * gait.period)} times a cycle)")


@functools.lru_cache(maxsize=8)
def design_gait(design: Design) -> CrawlGait:
    """The gait the design walks: with the body sway of :func:`plan_sway` if ``stability.sway``.

    Every consumer (simulation, export, report) takes the gait from here, so the
    controller that is exported and the one that is simulated run the same plan. The sway
    is optimised once per design and machine and then read from the disk cache
    (:mod:`quadcrawl.stability.gait_cache`; ``QUADCRAWL_SWAY_CACHE=off`` turns it off).

    Raises:
        TrajectoryError: The design asks for a sway and none keeps the required margin.
    """
    gait = CrawlGait.from_design(design)
    if not design.stability.sway:
        return gait
    curve = cached_sway(design, lambda: plan_sway(design, gait).gait.body_offset)
    return replace(gait, body_offset=curve)


def gait_margins(design: Design, gait: CrawlGait | None = None,
                 rate: float = DEFAULT_RATE) -> MarginTrace:
    """Margins over one period of ``gait`` (default: the design's own, :func:`design_gait`).

    The stop margin too, with ``design.stability.braking_time``.
    """
    gait = design_gait(design) if gait is None else gait
    return schedule_margins(robot_model(design), cycle_schedule(gait, rate),
                            design.stability.braking_time)
