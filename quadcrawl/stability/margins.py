"""Static stability margins of a gait with the whole-robot centre of mass from Pinocchio.

At every sample of a :class:`~quadcrawl.stability.support.SupportSchedule` (a gait
plan's times plus the support events) the legs are put where the gait puts the feet
(inverse kinematics, strokes checked), Pinocchio gives the centre of mass of body,
payload and moving legs, and :mod:`quadcrawl.stability.support` the margins on the
stance feet's polygon. Three- and four-foot phases count alike; at a lift-off the lifting
foot no longer supports, at a touch-down it does not support yet. With a braking time
the stop margin too: the margin of the zero-moment point of a stop begun at the sample
(:func:`stop_point_of`), on the same polygon (a held gait lifts no foot).

:func:`plan_margins` evaluates them along a plan; :mod:`quadcrawl.stability.design_gait`
uses them to plan and check a body sway, and :mod:`quadcrawl.stability.sequence_study` to
compare crawl orders.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcrawl.constants import GRAVITY
from quadcrawl.design.design import LEGS
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.gait.plan import GaitPlan, sample_times
from quadcrawl.model.mass_model import RobotModel
from quadcrawl.stability.support import (
    SupportEvent,
    SupportSchedule,
    energy_margin,
    longitudinal_margin,
    static_margin,
    support_schedule,
)

Array = NDArray[np.float64]

#: Default sampling rate of the margin analysis [Hz].
DEFAULT_RATE = 100.0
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
        stop: With a braking time, the zero-moment point of a braking stop begun at each
            sample (x, y) [m], (K, 2) (:func:`stop_point_of`); else ``None``.
        stop_static: Signed distance of that point to the support polygon's boundary
            [m] (the stop margin); else ``None``.
    """

    schedule: SupportSchedule
    com: Array
    static: Array
    longitudinal: Array
    energy: Array
    zmp: Array
    zmp_static: Array
    stop: Array | None = None
    stop_static: Array | None = None

    def __post_init__(self) -> None:
        for name in ("com", "static", "longitudinal", "energy", "zmp", "zmp_static", "stop",
                     "stop_static"):
            if getattr(self, name) is None:
                continue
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
        """Margins at every support event (time, leg, kind, three margins [m]; the stop's)."""
        return [{"time_s": e.time, "leg": e.leg, "kind": e.kind,
                 "static_margin_m": float(self.static[e.index]),
                 "longitudinal_margin_m": float(self.longitudinal[e.index]),
                 "energy_margin_m": float(self.energy[e.index]),
                 **({} if self.stop_static is None
                    else {"stop_margin_m": float(self.stop_static[e.index])})}
                for e in self.schedule.events]

    def summary(self) -> dict[str, Any]:
        """Return the smallest margins and the critical instant, JSON-ready."""
        event = self.critical_event
        return {
            "min_static_margin_m": float(self.static.min()),
            "min_longitudinal_margin_m": float(self.longitudinal.min()),
            "min_energy_margin_m": float(self.energy.min()),
            "min_zmp_margin_m": float(self.zmp_static.min()),
            "min_stop_margin_m": (None if self.stop_static is None
                                  else float(self.stop_static.min())),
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


def com_velocity(model: RobotModel, gait: CrawlGait, times: Array) -> Array:
    """Velocity [m/s] (K, 3) of the centre of mass at ``times`` (central differences)."""
    h = DIFFERENCE_STEP
    t = np.asarray(times, dtype=float)
    return (_com_at(model, gait, t + h) - _com_at(model, gait, t - h)) / (2 * h)


def stop_point_of(com: Array, velocity: Array, braking_time: float) -> tuple[Array, Array]:
    r"""Return the zero-moment point of a braking stop begun at each sample, and its lead [s].

    A stop from the velocity :math:`\dot c` to rest in the braking time :math:`T_b`
    decelerates by :math:`\dot c / T_b`; the cart-table ZMP (:func:`zmp_of`) then leads
    the centre of mass by :math:`\kappa \dot c_{xy}` with :math:`\kappa = (c_z / g) / T_b`.

    Returns:
        ``(point (K, 2), lead (K,))``.
    """
    lead = com[:, 2] / GRAVITY / braking_time
    return com[:, :2] + lead[:, None] * velocity[:, :2], lead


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


def schedule_margins(model: RobotModel, schedule: SupportSchedule,
                     braking_time: float | None = None) -> MarginTrace:
    """Compute the static, longitudinal and energy margins at every sample of ``schedule``.

    With a ``braking_time`` [s] also the stop margin (:func:`stop_point_of`) on the
    sample's support polygon (the feet that stay).
    """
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
    stop = stop_static = None
    if braking_time is not None:
        stop, _ = stop_point_of(com, com_velocity(model, schedule.gait, schedule.times),
                                braking_time)
        stop_static = np.array([static_margin(schedule.polygon(k), stop[k])
                                for k in range(schedule.times.size)])
    return MarginTrace(schedule, com, np.array(static), np.array(longitudinal),
                       np.array(energy), zmp, np.array(zmp_static), stop, stop_static)


def cycle_schedule(gait: CrawlGait, rate: float = DEFAULT_RATE) -> SupportSchedule:
    """Support schedule of one period of ``gait`` sampled at ``rate`` [Hz], events included."""
    return support_schedule(gait, sample_times(rate, gait.period))


def plan_margins(model: RobotModel, plan: GaitPlan, events: bool = True) -> MarginTrace:
    """Margins along a gait plan: its samples, plus the support events if ``events``."""
    return schedule_margins(model, support_schedule(plan.gait, plan.times, events))
