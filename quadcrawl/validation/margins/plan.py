"""Static stability margins along a gait plan or over one period of a gait.

The margin core (Pinocchio centre of mass, support polygons, ZMP) is
:mod:`quadcrawl.trajectory.stability`; this module applies it to the plans that the
``margins`` command, the report and the studies check.
"""

from __future__ import annotations

from quadcrawl.design.design import Design
from quadcrawl.model.mass_model import RobotModel, robot_model
from quadcrawl.trajectory.gait import CrawlGait
from quadcrawl.trajectory.plan import GaitPlan
from quadcrawl.trajectory.stability import (
    DEFAULT_RATE,
    MarginTrace,
    cycle_schedule,
    schedule_margins,
)
from quadcrawl.trajectory.support import support_schedule


def plan_margins(model: RobotModel, plan: GaitPlan, events: bool = True) -> MarginTrace:
    """Margins along a gait plan: its samples, plus the support events if ``events``."""
    return schedule_margins(model, support_schedule(plan.gait, plan.times, events))


def gait_margins(design: Design, gait: CrawlGait | None = None,
                 rate: float = DEFAULT_RATE) -> MarginTrace:
    """Margins over one period of ``gait`` (default: the design's own gait)."""
    gait = CrawlGait.from_design(design) if gait is None else gait
    return schedule_margins(robot_model(design), cycle_schedule(gait, rate))


