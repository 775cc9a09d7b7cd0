"""Can the robot walk a plan? Strokes, cylinder speeds and forces, workspace, sampling.

:func:`check_plan` (or :func:`check_gait`, which plans first) compares a
:class:`~quadcrawl.gait.plan.GaitPlan` with the design's limits and returns a
:class:`FeasibilityReport`: one :class:`Finding` per leg and limit exceeded, naming the
leg, the time of the worst sample, the limit and by how much, plus the peaks that matter
(foot acceleration, foot speed, cylinder speeds, stroke use). A plan that exceeds a
limit is a result, not an error; :meth:`FeasibilityReport.raise_if_infeasible` turns it
into a :class:`~quadcrawl.errors.FeasibilityError` when a caller needs one.

Limits: the strokes ``[min, max]``, ``max_speed`` and ``max_force`` of
``design.cylinders`` (forces: the quasi-static rod forces of the robot's weight over its
stance feet, :mod:`quadcrawl.stability.loads`); the foot acceleration limit
:data:`FOOT_ACCELERATION_LIMIT` (quadcrawl's, the design has none); the workspace of the
leg equations (a :class:`~quadcrawl.errors.WorkspaceError` of the inverse kinematics
becomes a finding); and the sampling: a swing must last at least as many samples as its
curves need (:func:`swing_samples_needed`), else the plan's samples step over it and
every other check sees nothing of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcrawl.constants import GRAVITY
from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import (
    FeasibilityError,
    TrajectoryError,
    WorkspaceError,
    violation_text,
)
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.gait.plan import DEFAULT_RATE, GaitPlan, leg_cylinders, plan_motion
from quadcrawl.kinematics.equations import CYLINDERS
from quadcrawl.stability.loads import foot_loads, leg_rod_forces

#: Default limit of the ground-relative foot acceleration [m/s^2]: 2 g. quadcrawl's choice
#: (the paper and the design give none): the reaction of a swinging leg on the body,
#: leg mass times foot acceleration, then stays within a few tenths of the robot's
#: weight share of that leg for a leg of about a tenth of the robot's mass.
FOOT_ACCELERATION_LIMIT = 2.0 * GRAVITY

_NAMES = {"cy_up": "up", "cy_dn": "dn", "cy_sw": "sw"}


def _in_g(value: float, unit: str) -> str:
    """`` (52 g)`` for an acceleration in m/s^2, else empty."""
    return f" ({value / GRAVITY:.3g} g)" if unit == "m/s^2" else ""


@dataclass(frozen=True)
class Finding:
    """One limit a leg exceeds.

    Attributes:
        kind: ``"stroke"``, ``"speed"``, ``"force"``, ``"foot acceleration"``,
            ``"workspace"`` or ``"sampling"``.
        leg: The leg, one of ``LEGS``.
        quantity: What exceeds the limit, e.g. ``"cy_up length"`` or the workspace
            condition.
        limit_name: Where the limit comes from, e.g. ``"cylinders.up.max"``.
        time: Time of the worst sample [s].
        value: The worst value (in ``unit``); for a workspace finding the violation.
        limit: The limit (in ``unit``); 0 for a workspace finding (a slack).
        excess: By how much the limit is exceeded at the worst sample (> 0).
        unit: Unit of ``value``, ``limit`` and ``excess``.
        first: First violating sample time [s].
        duration: Total time the limit is exceeded [s] (violating samples over the rate;
            0 for a workspace finding, where only the worst sample is known).
    """

    kind: str
    leg: str
    quantity: str
    limit_name: str
    time: float
    value: float
    limit: float
    excess: float
    unit: str
    first: float
    duration: float

    def __str__(self) -> str:
        if self.kind == "sampling":
            return (f"{self.leg}: the swing from t = {self.time:.4f} s lasts {self.value:.4g} "
                    f"samples; its curves need at least {self.limit:g} ({self.limit_name}): "
                    "raise the rate or the swing duration")
        if self.kind == "workspace":
            return (f"{self.leg}: outside the workspace at t = {self.time:.4f} s: "
                    f"{self.quantity} violated{violation_text(self.excess, self.unit, '.4g')}")
        value = f"{self.value:.4g} {self.unit}" + _in_g(self.value, self.unit)
        verb = "is below" if self.limit_name.endswith(".min") else "exceeds"
        return (f"{self.leg}: {self.quantity} {value} {verb} {self.limit_name} = "
                f"{self.limit:.4g} {self.unit} by {self.excess:.4g} {self.unit} at "
                f"t = {self.time:.4f} s (first at t = {self.first:.4f} s, "
                f"{self.duration:.4g} s in all)")


@dataclass(frozen=True)
class Peak:
    """The largest value of a quantity over a plan.

    Attributes:
        quantity: What it is, e.g. ``"foot acceleration"``.
        leg: The leg where it occurs.
        time: When [s].
        value: The value, in ``unit``.
        unit: Its unit.
        limit: The limit it is compared with (``None`` if there is none).
    """

    quantity: str
    leg: str
    time: float
    value: float
    unit: str
    limit: float | None = None

    def __str__(self) -> str:
        text = (f"{self.quantity} {self.value:.4g} {self.unit}{_in_g(self.value, self.unit)} "
                f"({self.leg}, t = {self.time:.4f} s)")
        if self.limit is not None:
            text += f", {100 * self.value / self.limit:.0f} % of the limit {self.limit:.4g}"
        return text


@dataclass(frozen=True)
class FeasibilityReport:
    """The outcome of a feasibility check.

    Attributes:
        title: What was checked (design and gait).
        findings: Every limit exceeded, one per leg, quantity and limit.
        peaks: The largest foot acceleration, foot speed, cylinder speeds and quasi-static
            cylinder forces.
        strokes: Per cylinder (up, dn, sw): the lengths used ``(lowest, highest)`` [m] and
            the stroke ``(min, max)`` [m] over the legs the kinematics could solve.
    """

    title: str
    findings: tuple[Finding, ...]
    peaks: tuple[Peak, ...]
    strokes: tuple[tuple[str, tuple[float, float], tuple[float, float]], ...]

    @property
    def feasible(self) -> bool:
        """Whether the plan stays inside every limit."""
        return not self.findings

    def peak(self, quantity: str) -> Peak:
        """Return the peak of ``quantity`` (``"foot acceleration"``, ``"cy_up speed"``, ...)."""
        for p in self.peaks:
            if p.quantity == quantity:
                return p
        raise KeyError(f"no peak of {quantity!r}; have {[p.quantity for p in self.peaks]}")

    def text(self) -> str:
        """Return the verdict as plain text: feasible or not, every finding, peaks, strokes."""
        if self.feasible:
            lines = [f"FEASIBLE: {self.title}"]
        else:
            lines = [f"NOT FEASIBLE ({len(self.findings)} limit(s) exceeded): {self.title}"]
            lines += [f"  {f}" for f in self.findings]
        lines.append("peaks:")
        lines += [f"  {p}" for p in self.peaks]
        if self.strokes:
            lines.append("strokes used:")
            lines += [f"  {name}: {lo:.4f}..{hi:.4f} m of [{a:.4f}, {b:.4f}] m"
                      for name, (lo, hi), (a, b) in self.strokes]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.text()

    def raise_if_infeasible(self) -> None:
        """Raise :class:`~quadcrawl.errors.FeasibilityError` listing the findings, if any."""
        if self.findings:
            raise FeasibilityError(
                f"{self.title}: {len(self.findings)} limit(s) exceeded: "
                + "; ".join(str(f) for f in self.findings))


def _excess_finding(kind: str, leg: str, quantity: str, limit_name: str, times: NDArray,
                    values: NDArray, excess: NDArray, limit: float, unit: str) -> Finding | None:
    """Return a finding at the worst sample of ``excess`` (> 0 where exceeded), or None."""
    bad = np.flatnonzero(excess > 0.0)
    if bad.size == 0:
        return None
    worst = int(np.argmax(excess))
    step = float(times[1] - times[0]) if times.size > 1 else 0.0
    return Finding(kind, leg, quantity, limit_name, float(times[worst]), float(values[worst]),
                   float(limit), float(excess[worst]), unit, float(times[bad[0]]),
                   bad.size * step)


def _cylinder_key(design: Design, leg: str, name: str) -> str:
    """The design key of one leg's cylinder: its own table if it overrides it."""
    own = getattr(design.cylinders_of(leg), name) != getattr(design.cylinders, name)
    return f"legs.{leg}.cylinders.{name}" if own else f"cylinders.{name}"


def _cylinder_findings(design: Design, leg: str, times: NDArray, lengths: NDArray,
                       speeds: NDArray) -> list[Finding]:
    out = []
    for j, (name, cylinder) in enumerate(zip(CYLINDERS, design.cylinders_of(leg).as_tuple(),
                                             strict=True)):
        key = _cylinder_key(design, leg, _NAMES[name])
        length, speed = lengths[:, j], np.abs(speeds[:, j])
        candidates = (
            _excess_finding("stroke", leg, f"{name} length", f"{key}.min", times, length,
                            cylinder.min - length, cylinder.min, "m"),
            _excess_finding("stroke", leg, f"{name} length", f"{key}.max", times, length,
                            length - cylinder.max, cylinder.max, "m"),
            _excess_finding("speed", leg, f"{name} speed", f"{key}.max_speed", times, speed,
                            speed - cylinder.max_speed, cylinder.max_speed, "m/s"),
        )
        out += [f for f in candidates if f is not None]
    return out


def _quasi_static_loads(design: Design, plan: GaitPlan) -> NDArray | None:
    """Vertical foot reactions [N] (T, 4), or None where they are undefined.

    Undefined: fewer than three stance feet at a sample (the margins judge that plan).
    """
    try:
        return foot_loads(design, plan)
    except (TrajectoryError, WorkspaceError):
        return None


def _force_findings(design: Design, leg: str, times: NDArray, forces: NDArray) -> list[Finding]:
    """Findings of rod forces (T, 3) [N] beyond ``max_force`` (either direction)."""
    out = []
    for j, (name, cylinder) in enumerate(zip(CYLINDERS, design.cylinders_of(leg).as_tuple(),
                                             strict=True)):
        force = np.abs(forces[:, j])
        finding = _excess_finding("force", leg, f"{name} force",
                                  f"{_cylinder_key(design, leg, _NAMES[name])}.max_force",
                                  times, force,
                                  force - cylinder.max_force, cylinder.max_force, "N")
        out += [finding] if finding else []
    return out


def _stroke_rows(name: str, legs: tuple[str, ...], lengths: NDArray,
                 cylinders: list[Any]) -> list[tuple[str, tuple[float, float],
                                                     tuple[float, float]]]:
    """(name, used range, stroke) of one cylinder: one row, or one per leg if strokes differ."""
    if len({(c.min, c.max) for c in cylinders}) == 1:
        return [(name, (float(lengths.min()), float(lengths.max())),
                 (cylinders[0].min, cylinders[0].max))]
    return [(f"{leg} {name}", (float(lengths[:, i].min()), float(lengths[:, i].max())),
             (c.min, c.max)) for i, (leg, c) in enumerate(zip(legs, cylinders, strict=True))]


def swing_samples_needed(gait: CrawlGait) -> int:
    """Fewest samples a swing must span: for each swing curve, its degrees summed plus one.

    A polynomial piece of degree ``n`` is determined by ``n + 1`` samples; pieces joined end
    to end share one. Of the horizontal (eq 31, one quintic: 6) and the vertical swing
    (eq 36, two quintics: 11), the larger.
    """
    return max(sum(len(rows) - 1 for _, rows in curve) + 1
               for curve in (gait._swing_x, gait._swing_z))


def sampling_findings(gait: CrawlGait, rate: float) -> list[Finding]:
    """A finding per leg if a swing sampled at ``rate`` [Hz] spans too few samples.

    Too few: fewer than its curves need (:func:`swing_samples_needed`).
    """
    needed = swing_samples_needed(gait)
    samples = gait.swing_duration * rate
    if samples >= needed:
        return []
    return [Finding("sampling", leg, "samples per swing", "one per control point",
                    gait.lift_off(leg), samples, float(needed), needed - samples, "samples",
                    gait.lift_off(leg), gait.swing_duration) for leg in LEGS]


def check_sampling(gait: CrawlGait, rate: float) -> None:
    """Refuse a rate [Hz] at which the swings of ``gait`` are stepped over.

    For a computation that sums over the samples (flow, energy), where an undersampled
    swing gives a wrong number rather than a finding.

    Raises:
        TrajectoryError: Naming the rate, the samples per swing and those needed.
    """
    findings = sampling_findings(gait, rate)
    if findings:
        raise TrajectoryError(f"sampling rate {rate:g} Hz too low: {findings[0]}")


def _workspace_finding(leg: str, times: NDArray, error: WorkspaceError) -> Finding:
    index = error.index if error.index is not None else 0
    t = float(times[index])
    excess = error.excess if np.isfinite(error.excess) else float(np.finfo(float).max)
    return Finding("workspace", leg, error.condition, "leg workspace (eqs 1-14)", t, excess,
                   0.0, excess, error.unit, t, 0.0)


def _peak(quantity: str, times: NDArray, values: NDArray, unit: str, legs: tuple[str, ...],
          limit: float | None = None) -> Peak:
    """Peak of ``values`` of shape (T, len(legs))."""
    t, i = np.unravel_index(int(np.argmax(values)), values.shape)
    return Peak(quantity, legs[i], float(times[t]), float(values[t, i]), unit, limit)


def check_plan(design: Design, plan: GaitPlan, *,
               max_foot_acceleration: float = FOOT_ACCELERATION_LIMIT) -> FeasibilityReport:
    """Check a plan against the design's limits.

    Args:
        design: The robot: strokes and speed limits of ``design.cylinders``, leg geometry.
        plan: The plan; its cylinder plan is computed here if it has none.
        max_foot_acceleration: Limit of the ground-relative foot acceleration [m/s^2].
    """
    times, findings = plan.times, sampling_findings(plan.gait, plan.rate)
    accel = np.linalg.norm(plan.foot_world.acceleration, axis=-1)
    for i, leg in enumerate(LEGS):
        finding = _excess_finding("foot acceleration", leg, "foot acceleration",
                                  "the foot acceleration limit", times, accel[:, i],
                                  accel[:, i] - max_foot_acceleration, max_foot_acceleration,
                                  "m/s^2")
        findings += [finding] if finding else []
    peaks = [_peak("foot acceleration", times, accel, "m/s^2", LEGS, max_foot_acceleration),
             _peak("foot speed", times, np.linalg.norm(plan.foot_world.velocity, axis=-1),
                   "m/s", LEGS)]
    solved: dict[str, tuple[NDArray, NDArray]] = {}
    for i, leg in enumerate(LEGS):
        if plan.cylinders is not None:
            solved[leg] = (plan.cylinder_lengths[:, i], plan.cylinder_speeds[:, i])
            continue
        try:
            lengths, speeds, _ = leg_cylinders(design, plan, leg)
        except WorkspaceError as error:
            findings.append(_workspace_finding(leg, times, error))
            continue
        solved[leg] = (lengths, speeds)
    strokes = []
    loads = _quasi_static_loads(design, plan) if len(solved) == len(LEGS) else None
    forces: dict[str, NDArray] = {}
    for leg, (lengths, speeds) in solved.items():
        findings += _cylinder_findings(design, leg, times, lengths, speeds)
        if loads is not None:
            forces[leg] = leg_rod_forces(design, plan, leg, loads[:, LEGS.index(leg)])
            findings += _force_findings(design, leg, times, forces[leg])
    if solved:
        legs = tuple(solved)
        lengths = np.stack([solved[leg][0] for leg in legs], axis=1)
        speeds = np.abs(np.stack([solved[leg][1] for leg in legs], axis=1))
        for j, name in enumerate(CYLINDERS):
            # per-leg cylinders (``[legs.LB]``, ...): the peak against the tightest limit
            cylinders = [design.cylinders_of(leg).as_tuple()[j] for leg in legs]
            peaks.append(_peak(f"{name} speed", times, speeds[:, :, j], "m/s", legs,
                               min(c.max_speed for c in cylinders)))
            if forces:  # undefined where a leg left its workspace or support was lost
                peaks.append(_peak(f"{name} force", times,
                                   np.abs(np.stack([forces[leg][:, j] for leg in legs], axis=1)),
                                   "N", legs, min(c.max_force for c in cylinders)))
            strokes += _stroke_rows(name, legs, lengths[:, :, j], cylinders)
    findings.sort(key=lambda f: (LEGS.index(f.leg), f.kind, f.quantity, f.limit_name))
    return FeasibilityReport(_title(design, plan), tuple(findings), tuple(peaks),
                             tuple(strokes))


def _title(design: Design, plan: GaitPlan) -> str:
    g = plan.gait
    return (f"{design.name}; crawl {'-'.join(g.sequence)}, duty factor {g.duty_factor:g}, "
            f"period {g.period:g} s (swing {g.swing_duration:.4g} s), step {g.step_length:g} m, "
            f"height {g.step_height:g} m; {plan.times.size} samples at {plan.rate:g} Hz")


def check_gait(design: Design, gait: CrawlGait | None = None, *, rate: float = DEFAULT_RATE,
               duration: float | None = None,
               max_foot_acceleration: float = FOOT_ACCELERATION_LIMIT) -> FeasibilityReport:
    """Plan ``gait`` and check it; see :func:`check_plan`.

    ``gait`` defaults to the gait the design walks,
    :func:`~quadcrawl.stability.design_gait.design_gait` (with its body sway).
    """
    if gait is None:
        from quadcrawl.stability.design_gait import design_gait  # the sway loads CasADi

        gait = design_gait(design)
    plan = plan_motion(gait, rate=rate, duration=duration)
    return check_plan(design, plan, max_foot_acceleration=max_foot_acceleration)
