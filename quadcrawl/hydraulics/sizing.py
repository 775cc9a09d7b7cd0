"""Hydraulic sizing along the design's gait: rod forces, speeds, oil flow, pump power.

:func:`size_hydraulics` samples one period of the gait the design walks (with its body
sway: :func:`quadcrawl.stability.design_gait.design_gait`, the plan ``export`` and
``simulate`` use), puts the weight on the stance feet (:mod:`quadcrawl.stability.loads`)
and sums the oil flow (:mod:`quadcrawl.hydraulics.flow`). The result,
:class:`HydraulicSizing`, holds the arrays (read-only) and a JSON summary.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcrawl.constants import GRAVITY
from quadcrawl.design.design import LEGS, Design
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.gait.plan import GaitPlan, plan_gait
from quadcrawl.hydraulics.flow import (
    L_MIN_PER_M3_S,
    cost_of_transport,
    cylinder_flow,
    energy_per_metre,
    envelope_ratio,
    total_flow,
)
from quadcrawl.hydraulics.variables import NAMES
from quadcrawl.stability.loads import foot_loads, rod_forces

Array = NDArray[np.float64]

#: Default sampling rate of the sizing [Hz].
DEFAULT_RATE = 200.0
#: How the load is shared when four feet stand (see :mod:`quadcrawl.stability.loads`).
DISTRIBUTION = ("vertical reactions only; 3 feet: statically determinate; 4 feet: minimum "
                "norm (least sum of squares) of the reactions that balance force and moments")

#: What a quasi-static sizing leaves out: said beside every verdict on it.
DYNAMIC_NOTE = ("dynamic rod forces (the servo's transients, impacts, FPFC's corrections) "
                "are not checked and can reach several times the quasi-static ones; "
                "`quadcrawl hydraulics --dynamic` runs a short FPFC simulation and judges its "
                "p99 and peak forces (or see `quadcrawl simulate`)")


def _read_only(array: Any) -> Array:
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class HydraulicSizing:
    """Quasi-static loads and the oil flow of one gait period (arrays read-only, SI).

    Attributes:
        design: The robot.
        plan: The gait plan sampled (one period, with its cylinder plan).
        reactions: Vertical ground reactions [N], (T, 4).
        forces: Rod forces [N], (T, 4, 3) (up, dn, sw), positive pushing.
        flow: Pump flow [m^3/s], (T,).
        power: Hydraulic power, supply pressure times flow [W], (T,).
        mechanical: Mechanical power of each cylinder, rod force times speed [W], (T, 4, 3).
    """

    design: Design
    plan: GaitPlan
    reactions: Array
    forces: Array
    flow: Array
    power: Array
    mechanical: Array

    def __post_init__(self) -> None:
        for name in ("reactions", "forces", "flow", "power", "mechanical"):
            object.__setattr__(self, name, _read_only(getattr(self, name)))

    @property
    def times(self) -> Array:
        """Sample times [s]."""
        return self.plan.times

    @property
    def speeds(self) -> Array:
        """Rod speeds [m/s], (T, 4, 3)."""
        return self.plan.cylinder_speeds

    @property
    def lengths(self) -> Array:
        """Cylinder lengths [m], (T, 4, 3)."""
        return self.plan.cylinder_lengths

    @property
    def distance(self) -> float:
        """Body travel over the period [m]."""
        return self.plan.gait.body_speed * self.plan.gait.period

    def cylinder_summary(self, j: int) -> dict[str, Any]:
        """Peaks and limits of cylinder ``j`` (0 up, 1 dn, 2 sw) over the four legs.

        Limits and ratios are each leg's own (``design.cylinders_of``); the limits printed
        are ``[cylinders]``'s, the ratios the worst leg's against its own cylinder, and
        ``worst_leg`` names that leg (``None`` when the legs share ``[cylinders]``; each
        leg's own figures are in :meth:`leg_summary`).
        """
        c = self.design.cylinders.as_tuple()[j]
        force, speed = self.forces[..., j], self.speeds[..., j]
        own = [self.design.cylinders_of(leg).as_tuple()[j] for leg in LEGS]
        worst = None
        if all(o == c for o in own):
            flow = cylinder_flow(speed, c)
            ratios = (np.abs(force).max() / c.max_force, np.abs(speed).max() / c.max_speed,
                      envelope_ratio(force, speed, c).max())
        else:
            flow = np.stack([cylinder_flow(speed[:, i], o) for i, o in enumerate(own)], axis=1)
            per_leg = [(np.abs(force[:, i]).max() / o.max_force,
                        np.abs(speed[:, i]).max() / o.max_speed,
                        envelope_ratio(force[:, i], speed[:, i], o).max())
                       for i, o in enumerate(own)]
            ratios = tuple(max(values) for values in zip(*per_leg, strict=True))
            worst = LEGS[int(np.argmax([max(r) for r in per_leg]))]
        return {
            "peak_force_n": float(np.abs(force).max()),
            "mean_stance_force_n": float(np.abs(force[self.plan.contact]).mean()),
            "peak_speed_m_s": float(np.abs(speed).max()),
            "peak_flow_l_min": float(flow.max() * L_MIN_PER_M3_S),
            "peak_mechanical_power_w": float(np.abs(self.mechanical[..., j]).max()),
            "stroke_used_m": [float(self.lengths[..., j].min()),
                              float(self.lengths[..., j].max())],
            "stroke_m": [c.min, c.max],
            "bore_m": c.bore, "rod_m": c.rod,
            "max_force_n": c.max_force, "max_speed_m_s": c.max_speed,
            "force_ratio": float(ratios[0]),
            "speed_ratio": float(ratios[1]),
            "envelope_ratio": float(ratios[2]),
            "worst_leg": worst,
        }

    def leg_summary(self, leg: str) -> dict[str, Any]:
        """Peaks of one leg's cylinders against that leg's own limits.

        Per cylinder: peak rod force [N] (push and pull), peak speed [m/s], stroke used and
        stroke [m], bore and rod [m], the limits and the force, speed and envelope ratios.
        """
        i = LEGS.index(leg)
        out = {}
        for j, (name, c) in enumerate(zip(NAMES, self.design.cylinders_of(leg).as_tuple(),
                                          strict=True)):
            force, length = self.forces[:, i, j], self.lengths[:, i, j]
            speed = self.speeds[:, i, j]
            out[name] = {"peak_force_n": float(np.abs(force).max()),
                         "peak_push_n": max(0.0, float(force.max())),
                         "peak_pull_n": max(0.0, float(-force.min())),
                         "peak_speed_m_s": float(np.abs(speed).max()),
                         "stroke_used_m": [float(length.min()), float(length.max())],
                         "stroke_m": [c.min, c.max], "bore_m": c.bore, "rod_m": c.rod,
                         "max_force_n": c.max_force, "max_speed_m_s": c.max_speed,
                         "force_ratio": float(np.abs(force).max() / c.max_force),
                         "speed_ratio": float(np.abs(speed).max() / c.max_speed),
                         "envelope_ratio": float(envelope_ratio(force, speed, c).max())}
        return out

    @property
    def uniform_cylinders(self) -> bool:
        """Whether the four legs share ``[cylinders]`` (no per-leg cylinder table)."""
        return all(self.design.cylinders_of(leg) == self.design.cylinders for leg in LEGS)

    def over_limits(self) -> list[str]:
        """The cylinders beyond a force, speed or valve-envelope limit.

        ``up``, ``dn``, ``sw`` when the legs share their cylinders, else ``<leg> <cylinder>``
        (``LB sw``), each leg against its own limits.
        """
        keys = ("force_ratio", "speed_ratio", "envelope_ratio")
        if self.uniform_cylinders:
            return [name for j, name in enumerate(NAMES)
                    if max(self.cylinder_summary(j)[k] for k in keys) > 1.0]
        legs = {leg: self.leg_summary(leg) for leg in LEGS}
        return [f"{leg} {name}" for name in NAMES for leg in LEGS
                if max(legs[leg][name][k] for k in keys) > 1.0]

    @property
    def peak_force(self) -> float:
        """Largest |rod force| of the twelve cylinders [N]."""
        return float(np.abs(self.forces).max())

    def summary(self) -> dict[str, Any]:
        """The figures of merit, JSON-ready (the keys of ``quadcrawl hydraulics --json``)."""
        energy = energy_per_metre(self.power, self.plan.gait.period, self.distance)
        gait = self.plan.gait
        return {
            "design": self.design.name,
            "source": self.design.source,
            "peak_flow_l_min": float(self.flow.max() * L_MIN_PER_M3_S),
            "mean_flow_l_min": float(self.flow.mean() * L_MIN_PER_M3_S),
            "peak_power_w": float(self.power.max()),
            "mean_power_w": float(self.power.mean()),
            "mean_mechanical_power_w": float(self.mechanical.sum(axis=(1, 2)).mean()),
            "energy_per_metre_j": energy,
            "cost_of_transport": cost_of_transport(energy, self.design.total_mass, GRAVITY),
            "peak_cylinder_force_n": self.peak_force,
            "supply_pressure_pa": self.design.hydraulics.supply_pressure,
            "mass_kg": self.design.total_mass,
            "body_speed_m_s": gait.body_speed,
            "period_s": gait.period,
            "rate_hz": self.plan.rate,
            "distribution": DISTRIBUTION,
            "cylinders": {name: self.cylinder_summary(j) for j, name in enumerate(NAMES)},
            "legs": {leg: self.leg_summary(leg) for leg in LEGS},
        }


def _flow(design: Design, speeds: Array) -> Array:
    """Pump flow [m^3/s] (T,) of rod speeds (T, 4, 3), each leg with its own cylinders."""
    if all(design.cylinders_of(leg) == design.cylinders for leg in LEGS):
        return total_flow(speeds, design.cylinders.as_tuple())
    return sum(total_flow(speeds[:, i:i + 1], design.cylinders_of(leg).as_tuple())
               for i, leg in enumerate(LEGS))


def size_hydraulics(design: Design, gait: CrawlGait | None = None, *,
                    rate: float = DEFAULT_RATE) -> HydraulicSizing:
    """Quasi-static rod forces, speeds, flow and power over one period of the gait.

    Args:
        design: The robot.
        gait: The gait; ``None``: the one the design walks
            (:func:`~quadcrawl.stability.design_gait.design_gait`, with its sway).
        rate: Sampling rate [Hz].

    Raises:
        WorkspaceError: A foot leaves the leg's workspace.
        TrajectoryError: The design asks for a sway and none exists, fewer than three
            feet stand at some sample, or ``rate`` steps over the swings
            (:func:`~quadcrawl.stability.feasibility.check_sampling`: the flow would
            miss them).
    """
    from quadcrawl.stability.feasibility import check_sampling

    if gait is None:
        from quadcrawl.stability.design_gait import design_gait

        gait = design_gait(design)
    check_sampling(gait, rate)
    plan = plan_gait(design, gait, rate=rate)
    reactions = foot_loads(design, plan)
    forces = rod_forces(design, plan, reactions)
    speeds = plan.cylinder_speeds
    flow = _flow(design, speeds)
    power = design.hydraulics.supply_pressure * flow
    return HydraulicSizing(design, plan, reactions, forces, flow, power, forces * speeds)


__all__ = ["DEFAULT_RATE", "DISTRIBUTION", "LEGS", "NAMES", "HydraulicSizing",
           "size_hydraulics"]
