"""The FPFC controller's constants: :class:`FpfcSettings` and :class:`FpfcModel`.

What the step (:mod:`quadcrawl.control.fpfc`) and its guards
(:mod:`quadcrawl.control.guard`) read besides their state and inputs; both import it, so
neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from math import isfinite
from typing import Any

import numpy as np

from quadcrawl.control.attitude import AttitudeLaw
from quadcrawl.design.design import (
    BRAKING_TIME,
    DRAWN_LEG,
    FPFC_DEFAULT_EXTENSIONS,
    FPFC_EXTENSIONS,
    LEGS,
    TWIST_LAWS,
    Cylinders,
    Design,
    LegGeometry,
)
from quadcrawl.errors import DesignError
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.kinematics.equations import FORWARD, evaluate
from quadcrawl.kinematics.frames import IDENTITY, Mirror
from quadcrawl.mathbackend.backend import NUMPY
from quadcrawl.mathbackend.operations import FLAG_ON
from quadcrawl.schema import described, setting

#: Smallest half-angle between the leg links a target may ask for (reach guard) [rad].
ALPHA_MIN = 0.05

__all__ = ["ALPHA_MIN", "FLAG_ON", "TWIST_LAWS", "FpfcModel", "FpfcSettings", "Reflexes",
           "checked_extensions"]


def _setting(default: float, unit: str, progress: bool = False) -> Any:
    """A field of :class:`FpfcSettings` with its unit (``progress``: a value in [0, 1])."""
    return setting(default, unit, progress=progress)


@dataclass(frozen=True)
class FpfcSettings:
    """Constants of the step that the design file does not hold.

    Attributes:
        touchdown_depth: How far below the expected ground the swing aims [m].
        hole_speed: Extension speed while searching for the ground [m/s].
        hole_depth: Largest extra extension in a hole [m], below the ground expected from
            the other feet (0.15: a 5 cm hole next to an 8 cm hump of the random class,
            with margin; at 0.08 such a foot stopped short and the crawl held for good).
        latch_progress: Swing progress (0 to 1) from which a force means touchdown.
        max_dt: Largest time step the hole search integrates over at once [s].
        seek_speed: Extension speed of a stance foot that has lost its ground [m/s].
        seek_delay: How long a stance foot carries no load before it seeks the ground [s].
        snag_progress: Swing progress from which a force in the rising half of the swing
            means the foot has met an obstacle's face (earlier it is the leaving load).
        climb_speed: Extra lift speed of a swing foot held by an obstacle's face [m/s]
            (it also stops advancing while held).
        level_limit: Largest levelling integral [rad].
        height_time: Time constant of the body height following the ground [s].
        balance_gain: Ground rate per newton of diagonal load difference in four-foot
            support [m/(N s)].
        balance_speed: Largest ground rate of the diagonal balance [m/s].
        load_gain: Ground rate per newton of a foot's twist excess in four-foot support
            [m/(N s)] (``load_sharing``). A twist of the grounds by :math:`a` changes
            the loads by :math:`K a` on feet of stiffness :math:`K`, so the law's time
            constant is :math:`1/(k_l K)`: 0.44 s on soil of 37.5 kN/m (the ``soft-left``
            patch, where a four-foot stance lasts 0.4 s), 17 ms on the 1e6 N/m pads, where
            ``load_speed`` bounds it. The diagonal balance's gain (``2 balance_gain``
            here) gives 4.4 s on soil, too slow to share a load before the next lift-off.
            Meant for compliant feet: on the simulation's rigid contacts (unbounded
            stiffness) it chatters through the servo's lag (errata S8).
        load_speed: Largest ground rate of the load sharing [m/s] (its largest foot's):
            2.5 cm of a soil foot's sink within a 0.5 s four-foot stance.
    """

    touchdown_depth: float = _setting(0.01, "m")
    hole_speed: float = _setting(0.15, "m/s")
    hole_depth: float = _setting(0.15, "m")
    latch_progress: float = _setting(0.5, "", progress=True)
    max_dt: float = _setting(0.05, "s")
    seek_speed: float = _setting(0.1, "m/s")
    seek_delay: float = _setting(0.15, "s")
    snag_progress: float = _setting(0.1, "", progress=True)
    climb_speed: float = _setting(0.6, "m/s")
    level_limit: float = _setting(0.1, "rad")
    height_time: float = _setting(1.0, "s")
    balance_gain: float = _setting(3.0e-6, "m/(N s)")
    balance_speed: float = _setting(0.01, "m/s")
    load_gain: float = _setting(6.0e-5, "m/(N s)")
    load_speed: float = _setting(0.05, "m/s")

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if item.metadata["progress"] and not 0.0 <= value <= 1.0:
                raise DesignError(f"expected a value in [0, 1], got {value!r}",
                                  "<fpfc settings>", item.name)
            if not (isfinite(value) and value >= 0.0):
                raise DesignError(f"expected a finite value >= 0, got {value!r}",
                                  "<fpfc settings>", item.name)

    def described(self) -> list[str]:
        """Every setting as ``"name value unit"`` (for the generated files' headers)."""
        return described(self)


@dataclass(frozen=True)
class Reflexes:
    """The reflexes' settings (``design.fpfc``'s keys of the same names; units SI).

    Attributes:
        edge_lag: Lag [m] of a swinging foot behind its forward command, with a force on
            it, from which the force is a face's (``edge_reflex``).
        slip_limit: Horizontal travel [m] of a stance foot off its track from which it
            slides (``slip_reflex``).
        slip_delay: Time [s] a stance foot carries no load before it is lost
            (``slip_reflex``).
        setdown_speed: Speed [m/s] of a swinging leg's set-down (``slip_reflex``).
    """

    edge_lag: float = 0.01
    slip_limit: float = 0.02
    slip_delay: float = 0.1
    setdown_speed: float = 0.5

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            positive = item.name != "slip_delay"
            if not (isinstance(value, int | float) and isfinite(value)
                    and (value > 0.0 if positive else value >= 0.0)):
                raise DesignError(f"expected a finite value {'> 0' if positive else '>= 0'}, "
                                  f"got {value!r}", "<fpfc model>", f"fpfc.{item.name}")

    @classmethod
    def from_design(cls, design: Design) -> Reflexes:
        """The reflexes' settings of ``design.fpfc``."""
        f = design.fpfc
        return cls(f.edge_lag, f.slip_limit, f.slip_delay, f.setdown_speed)


def checked_extensions(names: Any, source: str = "<fpfc model>") -> tuple[str, ...]:
    """``names`` as a tuple in the order of :data:`FPFC_EXTENSIONS`.

    Raises:
        DesignError: A name is not an extension (the message names ``fpfc.extensions``
            and the known names), one is given twice, or both :data:`TWIST_LAWS` are.
    """
    values = list(names) if isinstance(names, tuple | list | frozenset | set) else [names]
    for name in values:
        if name not in FPFC_EXTENSIONS:
            raise DesignError(f"expected names from {list(FPFC_EXTENSIONS)}, got the unknown "
                              f"name {name!r}", source, "fpfc.extensions")
    if len(set(values)) != len(values):
        raise DesignError(f"expected each name once, got {values!r}", source, "fpfc.extensions")
    if set(TWIST_LAWS) <= set(values):
        raise DesignError(f"expected at most one of {list(TWIST_LAWS)} (two forms of the same "
                          f"twist correction), got both", source, "fpfc.extensions")
    return tuple(name for name in FPFC_EXTENSIONS if name in values)


@dataclass(frozen=True)
class FpfcModel:
    """Everything the step reads besides its state and inputs (baked into generated code).

    Attributes:
        gait: The nominal crawl gait.
        leg: Leg geometry of the drawn leg (RF; every leg's when ``legs`` is empty).
        cylinders: Strokes of the drawn leg's cylinders.
        attitude: The attitude law.
        contact_force: Force above which a foot touches [N].
        settings: The other constants.
        swing_force: Force scale of a swinging leg (``design.hydraulics``).
        timing: ``design.gait.timing``: ``"events"`` or ``"clock"``.
        liftoff_margin: ``design.fpfc.liftoff_margin`` [m].
        stall_timeout: ``design.fpfc.stall_timeout`` [s].
        com: Centre of mass in the body frame [m] (the design standing on its plan).
        braking_time: ``design.stability.braking_time`` [s]: the event crawl's rate ramp
            and the stop its touch-down deadlines plan with (a stoppable body sway plans
            the same stop).
        extensions: The extensions beyond the paper the step runs (``design.fpfc``'s,
            names of :data:`~quadcrawl.design.design.FPFC_EXTENSIONS`; default
            :data:`~quadcrawl.design.design.FPFC_DEFAULT_EXTENSIONS`).
        legs: Per leg of :data:`~quadcrawl.design.design.LEGS`, its ``(geometry,
            cylinders, mirror)`` (``design.leg_of``, ``cylinders_of``, ``mirror_of``);
            empty when every leg is the drawn one, so such a model (and the code
            generated from it) is the one without per-leg tables.
        reflexes: The settings of ``edge_reflex`` and ``slip_reflex``.
    """

    gait: CrawlGait
    leg: LegGeometry
    cylinders: Cylinders
    attitude: AttitudeLaw
    contact_force: float
    settings: FpfcSettings = field(default_factory=FpfcSettings)
    swing_force: float = 1.0
    timing: str = "events"
    liftoff_margin: float = 0.02
    stall_timeout: float = 2.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    braking_time: float = BRAKING_TIME
    extensions: tuple[str, ...] = FPFC_DEFAULT_EXTENSIONS
    legs: tuple[tuple[LegGeometry, Cylinders, Mirror], ...] = ()
    reflexes: Reflexes = field(default_factory=Reflexes)

    def __post_init__(self) -> None:
        object.__setattr__(self, "extensions", checked_extensions(self.extensions))
        if self.legs and len(self.legs) != len(LEGS):
            raise DesignError(f"expected one (geometry, cylinders, mirror) per leg of {LEGS}, "
                              f"got {len(self.legs)}", "<FPFC model>", "legs")

    def _of(self, leg: str) -> tuple[LegGeometry, Cylinders, Mirror]:
        if not self.legs:
            return (self.leg, self.cylinders, IDENTITY)
        return self.legs[LEGS.index(leg)]

    def leg_of(self, leg: str) -> LegGeometry:
        """The geometry of one leg (drawn-leg frame)."""
        return self._of(leg)[0]

    def cylinders_of(self, leg: str) -> Cylinders:
        """The cylinders of one leg."""
        return self._of(leg)[1]

    def mirror_of(self, leg: str) -> Mirror:
        """The frame change of one leg against the drawn one."""
        return self._of(leg)[2]

    @classmethod
    def from_design(cls, design: Design, settings: FpfcSettings | None = None,
                    gait: CrawlGait | None = None) -> FpfcModel:
        """Build the controller of ``design``.

        ``gait`` defaults to the gait the design walks,
        :func:`~quadcrawl.stability.design_gait.design_gait` (with its body sway).
        """
        if gait is None:
            from quadcrawl.stability.design_gait import design_gait

            gait = design_gait(design)
        return cls(gait=gait, leg=design.leg, cylinders=design.cylinders,
                   attitude=AttitudeLaw.from_design(design),
                   contact_force=design.fpfc.contact_force,
                   settings=FpfcSettings() if settings is None else settings,
                   swing_force=design.hydraulics.swing_force_fraction,
                   timing=design.gait.timing, liftoff_margin=design.fpfc.liftoff_margin,
                   stall_timeout=design.fpfc.stall_timeout, com=_body_com(design, gait),
                   braking_time=design.stability.braking_time,
                   extensions=checked_extensions(design.fpfc.extensions, design.source),
                   legs=() if design.uniform_legs else tuple(
                       (design.leg_of(leg), design.cylinders_of(leg),
                        Mirror(*design.mirror_of(leg))) for leg in LEGS),
                   reflexes=Reflexes.from_design(design))

    def runs(self, extension: str) -> bool:
        """Whether the step runs ``extension`` (a name of ``FPFC_EXTENSIONS``)."""
        if extension not in FPFC_EXTENSIONS:
            raise KeyError(extension)
        return extension in self.extensions

    @property
    def reach(self) -> float:
        """Largest hip-to-foot-tip distance a target of the drawn leg may have [m]."""
        return self.reach_of(DRAWN_LEG)

    def reach_of(self, leg: str) -> float:
        """Largest hip-to-foot-tip distance a target of ``leg`` may have [m] (reach guard)."""
        known = {"alpha": ALPHA_MIN, **self.leg_of(leg).as_dict()}
        return float(evaluate(_REACH_CHAIN, NUMPY, known)["L_p"])


#: Eq 23, the hip-to-foot-tip distance of a half-angle between the links (reach guard).
_REACH_CHAIN = tuple(s for s in FORWARD if s.output == "L_p")


def _body_com(design: Design, gait: CrawlGait) -> tuple[float, float, float]:
    """Centre of mass [m] in the body frame, standing on the plan's feet at t = 0."""
    from quadcrawl.model.mass_model import robot_model

    model = robot_model(design)
    body = np.asarray(gait.body(0.0)[0])
    feet = np.stack([gait.foot(leg, 0.0, "body")[0] for leg in LEGS])
    com = model.center_of_mass(model.configuration_from_feet(body, feet, False)) - body
    return (float(com[0]), float(com[1]), float(com[2]))
