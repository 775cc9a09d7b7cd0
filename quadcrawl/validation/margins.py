"""Static stability margins of a gait with the whole-robot centre of mass from Pinocchio.

At every sample of a :class:`~quadcrawl.trajectory.support.SupportSchedule` (a gait
plan's times plus the support events) the legs are put where the gait puts the feet
(inverse kinematics, strokes checked), Pinocchio gives the centre of mass of body,
payload and moving legs, and :mod:`quadcrawl.trajectory.support` the margins on the
stance feet's polygon. Three- and four-foot phases count alike; at a lift-off the lifting
foot no longer supports, at a touch-down it does not support yet.

:func:`plan_sway` finds a body sway (:mod:`quadcrawl.trajectory.sway`) and closes the
loop: the legs' share of the centre of mass depends on the sway, so it optimises with
the Pinocchio offsets of the previous sway (twice by default) and reports success only
if the Pinocchio margins of the final sway meet the requirement at every sample of a
grid four times denser than the optimiser's (and at every support event).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import TrajectoryError
from quadcrawl.trajectory.gait import CrawlGait
from quadcrawl.trajectory.plan import GaitPlan, sample_times
from quadcrawl.trajectory.support import (
    SupportEvent,
    SupportSchedule,
    energy_margin,
    longitudinal_margin,
    static_margin,
    support_schedule,
)
from quadcrawl.trajectory.sway import Sway, optimise_sway
from quadcrawl.validation.model import RobotModel, robot_model

Array = NDArray[np.float64]

#: Default sampling rate of the margin analysis [Hz].
DEFAULT_RATE = 100.0
#: Slack [m] of the final check of a sway against the required margin (float rounding).
CHECK_TOLERANCE = 1e-9
#: The sway is checked at this many times the optimiser's sampling rate.
CHECK_DENSITY = 4
#: Gravity [m/s^2] of the cart-table ZMP.
GRAVITY = 9.81
#: Time step [s] of the centre-of-mass acceleration's central differences.
DIFFERENCE_STEP = 1e-3


@dataclass(frozen=True, eq=False)
class MarginTrace:
    """Margins along a gait (arrays of shape (K,), read-only).

    Attributes:
        schedule: The support schedule evaluated.
        com: Whole-robot centre of mass in the world [m], (K, 3).
        static: Static stability margin [m].
        longitudinal: Longitudinal stability margin along +x [m].
        energy: Normalised energy stability margin [m].
        zmp: Cart-table zero-moment point on the ground (x, y) [m], (K, 2): the centre of
            mass moved by its acceleration (:func:`zmp_of`); not part of the static
            analysis, shown because a body sway accelerates the body.
        zmp_static: Signed distance of the ZMP to the support polygon's boundary [m].
    """

    schedule: SupportSchedule
    com: Array
    static: Array
    longitudinal: Array
    energy: Array
    zmp: Array
    zmp_static: Array

    def __post_init__(self) -> None:
        for name in ("com", "static", "longitudinal", "energy", "zmp", "zmp_static"):
            array = np.array(getattr(self, name), dtype=float)
            array.flags.writeable = False
            object.__setattr__(self, name, array)

    @property
    def times(self) -> Array:
        """Sample times [s]."""
        return self.schedule.times

    @property
    def critical_index(self) -> int:
        """Sample with the smallest static margin (a support event on a tie, else the first)."""
        ties = np.flatnonzero(self.static <= self.static.min() + 1e-12)
        events = [e.index for e in self.schedule.events if e.index in set(ties.tolist())]
        return int(events[0] if events else ties[0])

    @property
    def critical_time(self) -> float:
        """Time [s] of the smallest static margin."""
        return float(self.times[self.critical_index])

    @property
    def critical_event(self) -> SupportEvent | None:
        """The support event at the critical sample, if the minimum falls on one."""
        for event in self.schedule.events:
            if event.index == self.critical_index:
                return event
        return None

    def event_margins(self) -> list[dict[str, Any]]:
        """Margins at every support event (time, leg, kind, three margins [m])."""
        return [{"time_s": e.time, "leg": e.leg, "kind": e.kind,
                 "static_margin_m": float(self.static[e.index]),
                 "longitudinal_margin_m": float(self.longitudinal[e.index]),
                 "energy_margin_m": float(self.energy[e.index])}
                for e in self.schedule.events]

    def summary(self) -> dict[str, Any]:
        """Return the smallest margins and the critical instant, JSON-ready."""
        event = self.critical_event
        return {
            "min_static_margin_m": float(self.static.min()),
            "min_longitudinal_margin_m": float(self.longitudinal.min()),
            "min_energy_margin_m": float(self.energy.min()),
            "min_zmp_margin_m": float(self.zmp_static.min()),
            "critical_time_s": self.critical_time,
            "critical_event": None if event is None else f"{event.leg} {event.kind}",
            "critical_stance": _stance_names(self.schedule, self.critical_index),
        }


def _stance_names(schedule: SupportSchedule, k: int) -> list[str]:
    return [LEGS[i] for i in schedule.stance_indices(k)]


def com_trajectory(model: RobotModel, schedule: SupportSchedule,
                   check_strokes: bool = True) -> Array:
    """Whole-robot centre of mass [m] (K, 3) in the world at the schedule's samples.

    Raises:
        WorkspaceError: A foot is outside its leg's workspace (or strokes).
    """
    q = model.configuration_from_feet(schedule.body, schedule.feet_body, check_strokes)
    return model.center_of_mass(q)


def _com_at(model: RobotModel, gait: CrawlGait, times: Array) -> Array:
    body = gait.body(times)[0]
    feet = np.stack([gait.foot(leg, times, "body")[0] for leg in LEGS], axis=1)
    return model.center_of_mass(model.configuration_from_feet(body, feet, False))


def com_acceleration(model: RobotModel, gait: CrawlGait, times: Array) -> Array:
    """Acceleration [m/s^2] (K, 3) of the centre of mass at ``times`` (central differences).

    The centre of mass is a smooth function of time (the foot plans are C2), so the
    second difference with a step of :data:`DIFFERENCE_STEP` is accurate to ~1e-6 m/s^2.
    """
    h = DIFFERENCE_STEP
    t = np.asarray(times, dtype=float)
    return (_com_at(model, gait, t + h) - 2 * _com_at(model, gait, t)
            + _com_at(model, gait, t - h)) / h**2


def zmp_of(com: Array, acceleration: Array) -> tuple[Array, Array]:
    r"""Return the cart-table zero-moment point on the ground z = 0 and its lever [s^2].

    :math:`p_{zmp} = c_{xy} - \lambda\, \ddot c_{xy}` with
    :math:`\lambda = c_z / (g + \ddot c_z)` (the angular momentum of the links about
    their own centres is neglected).

    Returns:
        ``(zmp (K, 2), lever (K,))``.
    """
    lever = com[:, 2] / (GRAVITY + acceleration[:, 2])
    return com[:, :2] - lever[:, None] * acceleration[:, :2], lever


def schedule_margins(model: RobotModel, schedule: SupportSchedule) -> MarginTrace:
    """Compute the static, longitudinal and energy margins at every sample of ``schedule``."""
    com = com_trajectory(model, schedule)
    zmp, _ = zmp_of(com, com_acceleration(model, schedule.gait, schedule.times))
    direction = schedule.direction
    static, longitudinal, energy, zmp_static = [], [], [], []
    for k in range(schedule.times.size):
        stance = schedule.stance_indices(k)
        feet = schedule.feet_world[k, stance]
        polygon = schedule.polygon(k)
        static.append(static_margin(polygon, com[k]))
        longitudinal.append(longitudinal_margin(polygon, com[k], direction))
        energy.append(energy_margin(feet, com[k]))
        zmp_static.append(static_margin(polygon, zmp[k]))
    return MarginTrace(schedule, com, np.array(static), np.array(longitudinal),
                       np.array(energy), zmp, np.array(zmp_static))


def plan_margins(model: RobotModel, plan: GaitPlan, events: bool = True) -> MarginTrace:
    """Margins along a gait plan: its samples, plus the support events if ``events``."""
    return schedule_margins(model, support_schedule(plan.gait, plan.times, events))


def cycle_schedule(gait: CrawlGait, rate: float = DEFAULT_RATE) -> SupportSchedule:
    """Support schedule of one period of ``gait`` sampled at ``rate`` [Hz], events included."""
    return support_schedule(gait, sample_times(rate, gait.period))


def gait_margins(design: Design, gait: CrawlGait | None = None,
                 rate: float = DEFAULT_RATE) -> MarginTrace:
    """Margins over one period of ``gait`` (default: the design's own gait)."""
    gait = CrawlGait.from_design(design) if gait is None else gait
    return schedule_margins(robot_model(design), cycle_schedule(gait, rate))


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


def plan_sway(design: Design, gait: CrawlGait | None = None, *,
              required_margin: float | None = None, rate: float = DEFAULT_RATE,
              zmp: bool = False, iterations: int = 2, max_iterations: int = 5,
              **options: Any) -> SwayResult:
    """Optimise a body sway and verify it with the Pinocchio centre of mass.

    Args:
        design: The robot.
        gait: The gait (default: the design's); a body offset it has is replaced.
        required_margin: Static margin [m]; ``None``: ``design.stability.required_margin``.
        rate: Sampling rate of the constraints [Hz]; the check samples
            :data:`CHECK_DENSITY` times as densely (and the support events).
        zmp: Keep the margin for the cart-table ZMP (centre of mass moved by its
            acceleration) instead of the projected centre of mass.
        iterations: Optimisations with updated leg offsets before the first check.
        max_iterations: Optimisations allowed in all; after ``iterations`` each one
            raises the optimiser's tightening by the shortfall of the check.
        **options: Passed to :func:`~quadcrawl.trajectory.sway.optimise_sway`.

    Raises:
        TrajectoryError: No sway exists (the reason is given) or the check kept failing.
    """
    gait = replace(CrawlGait.from_design(design) if gait is None else gait, body_offset=None)
    required = design.stability.required_margin if required_margin is None else required_margin
    model = robot_model(design)
    schedule = cycle_schedule(gait, rate)
    offsets, lever = _offsets(model, schedule, None, zmp)
    tightening = options.pop("tightening", 1e-4)
    for count in range(1, max_iterations + 1):
        sway = optimise_sway(design, schedule, offsets, required, tightening=tightening,
                             zmp_levers=lever, **options)
        offsets, lever = _offsets(model, cycle_schedule(sway.gait, rate), sway, zmp)
        if count < iterations:
            continue
        margins = schedule_margins(model, cycle_schedule(sway.gait, CHECK_DENSITY * rate))
        achieved = margins.zmp_static if zmp else margins.static
        shortfall = required - float(achieved.min())
        if shortfall <= CHECK_TOLERANCE:
            return SwayResult(sway, margins, count)
        tightening += shortfall
    what = "ZMP" if zmp else "centre of mass"
    raise TrajectoryError(
        f"the body sway met the required margin {required:.4g} m in the optimiser but not "
        f"with the Pinocchio {what} after {max_iterations} iterations (worst "
        f"{float(achieved.min()):.4g} m)")


@functools.lru_cache(maxsize=8)
def design_gait(design: Design) -> CrawlGait:
    """The gait the design walks: with the body sway of :func:`plan_sway` if ``stability.sway``.

    Every consumer (simulation, export, report) takes the gait from here, so the
    controller that is exported and the one that is simulated run the same plan.

    Raises:
        TrajectoryError: The design asks for a sway and none keeps the required margin.
    """
    gait = CrawlGait.from_design(design)
    return plan_sway(design, gait).gait if design.stability.sway else gait
