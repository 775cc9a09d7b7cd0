"""The margins of one crawl order, with a fixed body and with the body sway, as data.

:func:`margins_case` is what ``quadcrawl margins`` and the margins stage of
``quadcrawl report`` both compute: the Pinocchio margins over one cycle of a crawl order
with the body fixed and, when asked for, with the optimised body sway. It returns a
:class:`MarginsCase` (traces and a JSON-ready summary); the reports draw their own
figures and pages from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from quadcrawl.design.design import Design
from quadcrawl.errors import TrajectoryError
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.stability.design_gait import SwayResult, gait_margins, plan_sway
from quadcrawl.stability.margins import DEFAULT_RATE, MarginTrace
from quadcrawl.stability.sequence_study import sway_bound

#: Shortfall below the required margin [m] still judged STABLE (rounding of the check).
STABLE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class MarginsCase:
    """The margins of one crawl order over one cycle.

    Attributes:
        design: The robot.
        gait: The crawl (the design's gait in this order, without a body sway).
        base: Margins with the body fixed.
        sway: The body sway and its margins; ``None``: none was asked for.
        zmp: The sway keeps the margin for the cart-table ZMP, not the centre of mass.
        other: With a sway and ``compare``, the sway of the other
            ``stability.stoppable`` (the plain one beside a stoppable one, and the other
            way round), what the stop constraint costs or would cost; ``None``: not
            computed, or none exists (``other_error`` says why).
        other_error: Why the other sway does not exist (``None``: it does, or was not
            asked for).
    """

    design: Design
    gait: CrawlGait
    base: MarginTrace
    sway: SwayResult | None = None
    zmp: bool = False
    other: SwayResult | None = None
    other_error: str | None = None

    @property
    def trace(self) -> MarginTrace:
        """The margins of the gait walked: with the sway if there is one, else fixed."""
        return self.sway.margins if self.sway is not None else self.base

    @property
    def reference(self) -> MarginTrace | None:
        """The fixed-body margins to compare a sway with (``None`` without a sway)."""
        return self.base if self.sway is not None else None

    @property
    def required(self) -> float:
        """The design's required static margin [m] (``stability.required_margin``)."""
        return self.design.stability.required_margin

    @property
    def judged(self) -> str:
        """The margin the verdict judges: ``"zmp"`` or ``"static"``.

        The ZMP's for a sway asked to keep it (what was asked), else the static one.
        """
        return "zmp" if self.zmp and self.sway is not None else "static"

    def summary(self) -> dict[str, Any]:
        """The case, JSON-ready: gait, smallest margins, verdict and events [m, s].

        The verdict: ``stable``, the ``headroom_m`` over the required margin of the
        ``judged_margin`` (:attr:`judged`: the static one, or the ZMP's for a sway asked to
        keep it), and the ``sway_bound_m`` that the support triangles alone allow.
        """
        summary = {
            "design": self.design.name,
            "source": self.design.source,
            "sequence": list(self.gait.sequence),
            "duty_factor": self.gait.duty_factor,
            "sway": self.sway is not None,
            "sway_keeps": None if self.sway is None else (
                "zmp" if self.zmp else "centre of mass"),
            "required_margin_m": self.required,
            **self.trace.summary(),
        }
        judged = self.judged
        worst = summary["min_zmp_margin_m" if judged == "zmp" else "min_static_margin_m"]
        summary["judged_margin"] = judged
        summary["stable"] = bool(worst >= self.required - STABLE_TOLERANCE)
        summary["headroom_m"] = worst - self.required
        summary["sway_bound_m"] = sway_bound(self.base.schedule)
        if self.sway is not None:
            summary["no_sway"] = self.base.summary()
            summary["sway_amplitude_m"] = list(self.sway.sway.amplitude)
        summary["braking_time_s"] = self.design.stability.braking_time
        summary["stoppable"] = self.design.stability.stoppable
        summary["stop_constraint"] = self.stop_constraint()
        summary["events"] = self.trace.event_margins()
        return summary

    def stop_constraint(self) -> dict[str, Any] | None:
        """What the stop constraint costs: the plain and the stoppable sway side by side.

        ``plain`` and ``stoppable``: each sway's smallest static, ZMP and stop margins
        [m], amplitude (x, y) [m] and peak speed [m/s] (:func:`sway_costs`), or ``None``
        if that sway does not exist (``error`` says why). ``None`` without a comparison.
        """
        if self.sway is None or (self.other is None and self.other_error is None):
            return None
        own = "stoppable" if self.design.stability.stoppable else "plain"
        other = "plain" if own == "stoppable" else "stoppable"
        return {own: sway_costs(self.sway),
                other: None if self.other is None else sway_costs(self.other),
                "error": self.other_error}


def sway_costs(result: SwayResult) -> dict[str, Any]:
    """A sway's smallest margins [m] (static, ZMP, stop), amplitude [m], peak speed [m/s]."""
    margins = result.margins
    curve = result.sway.curve
    phase = np.linspace(curve.t0, curve.t1, 801)
    speed = np.linalg.norm(np.asarray(curve.derivative(1)(phase)), axis=1)
    return {"min_static_margin_m": float(margins.static.min()),
            "min_zmp_margin_m": float(margins.zmp_static.min()),
            "min_stop_margin_m": (None if margins.stop_static is None
                                  else float(margins.stop_static.min())),
            "sway_amplitude_m": list(result.sway.amplitude),
            "peak_sway_speed_m_s": float(speed.max())}


def margins_case(design: Design, sequence: tuple[str, ...] | None = None,
                 sway: bool | None = None, rate: float = DEFAULT_RATE,
                 zmp: bool = False, compare: bool | None = None) -> MarginsCase:
    """Compute the margins of one crawl order of ``design``.

    Args:
        design: The robot.
        sequence: Crawl order; ``None``: the design's ``gait.sequence``.
        sway: Optimise a body sway; ``None``: the design's ``stability.sway``.
        rate: Sampling rate of the margins [Hz].
        zmp: Let the sway keep the margin for the cart-table ZMP instead of the COM.
        compare: With a sway, also optimise the one of the other ``stability.stoppable``
            (:attr:`MarginsCase.other`: what the stop constraint costs). ``None``: when the
            design asks for the stoppable sway, the one whose cost is paid (a second
            optimisation, seconds to a minute; the plain sway's stop margin is known
            without it).

    Raises:
        TrajectoryError: A sway was asked for and none exists (the reason is given).
    """
    gait = CrawlGait.from_design(design, **({"sequence": sequence} if sequence else {}))
    use_sway = design.stability.sway if sway is None else sway
    base = gait_margins(design, gait, rate)
    result = plan_sway(design, gait, rate=rate, zmp=zmp) if use_sway else None
    other = error = None
    if compare is None:
        compare = design.stability.stoppable
    if result is not None and compare:
        try:
            other = plan_sway(design, gait, rate=rate, zmp=zmp,
                              stoppable=not design.stability.stoppable)
        except TrajectoryError as failure:
            error = str(failure)
    return MarginsCase(design, gait, base, result, zmp, other, error)
