"""The robot description: frozen dataclasses, SI units, angles in radians.

The TOML file speaks degrees (keys ending in ``_deg``); these classes hold radians, and
the conversion happens in one place, the fields' checks (:mod:`quadcrawl.schema`) that
:mod:`quadcrawl.design.loader` applies. Field metadata tells the loader the TOML key and
the check a value must pass (the check carries the unit as written in TOML).

Frames (REP-103): the body frame has x forward, y left, z up, its origin at the body's
geometric centre. Each leg's *paper frame* (the frame of the paper's eqs 1-25) has its
origin at the hip, x forward, z toward the ground and y completing a right-handed
frame (so y points to the robot's right); see :mod:`quadcrawl.kinematics.frames`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

from quadcrawl.schema import (
    Bool,
    Check,
    InRange,
    Internal,
    NonNegative,
    Number,
    OneOf,
    Permutation,
    Positive,
    Subset,
    Text,
    Vector,
)

#: Leg names in the canonical array order used everywhere (arrays of shape (4, ...)).
LEGS: tuple[str, ...] = ("LF", "RF", "LB", "RB")
#: The leg the paper draws (Figs 2-3): the right front leg; every other leg is described
#: relative to it (``[legs]``).
DRAWN_LEG = "RF"
#: The left legs (mirror images in y when ``legs.mirror_left``).
LEFT_LEGS: tuple[str, ...] = ("LF", "LB")
#: The hind legs (mounts mirrored front-to-back when ``legs.hind = "mirrored"``).
HIND_LEGS: tuple[str, ...] = ("LB", "RB")
#: How the hind legs are mounted relative to the front legs (``legs.hind``).
HIND_MOUNTS: tuple[str, ...] = ("same", "mirrored")

#: The paper's crawl order (section 3.1): left front, left back, right front, right back.
PAPER_SEQUENCE: tuple[str, ...] = ("LF", "LB", "RF", "RB")

#: The paper's gait (section 3), as ``CrawlGait.from_design`` overrides: its order,
#: duty factor 0.85, T = 0.65 s [s], step 0.33 m [m], step height 0.2 m [m].
PAPER_GAIT: dict[str, Any] = {"sequence": PAPER_SEQUENCE, "duty_factor": 0.85, "period": 0.65,
                              "step_length": 0.33, "step_height": 0.2}

#: McGhee and Frank's optimal crawl (wave) order for a quadruped, a cyclic rotation of
#: LB, LF, RB, RF (hind before fore on each side).
MCGHEE_FRANK_SEQUENCE: tuple[str, ...] = ("LF", "RB", "RF", "LB")

#: Overrides (dotted keys, for ``load_design``) that give the paper's attitude law alone:
#: its 5 deg thresholds and no levelling integral (the reference uses 2 deg and 1 1/s).
PAPER_ATTITUDE_LAW: tuple[tuple[str, float], ...] = (
    ("fpfc.theta1_deg", 5.0), ("fpfc.theta2_deg", 5.0), ("fpfc.level_rate", 0.0))


#: FPFC modes: the gains derived from the design, or the paper's.
FPFC_MODES: tuple[str, ...] = ("derived", "paper")
#: The FPFC step's extensions beyond the paper (``fpfc.extensions``), in the order the
#: step applies them (:mod:`quadcrawl.control.fpfc`); none of them: the paper's law alone.
FPFC_EXTENSIONS: tuple[str, ...] = (
    "levelling", "events", "deadlines", "body_height", "expected_ground", "diagonal_balance",
    "load_sharing", "lost_ground", "snag_climb", "edge_reflex", "slip_reflex", "soft_swing")
#: The two twist corrections of a four-foot support, of which a step runs at most one
#: (two forms of the same correction).
TWIST_LAWS: tuple[str, ...] = ("diagonal_balance", "load_sharing")
#: The extensions that are selectable but not in the default set: ``load_sharing``
#: (its ablation is in errata S8), whose twist correction ``diagonal_balance`` makes on a
#: rectangle of feet, and ``slip_reflex``, which made the random class worse on top of
#: ``edge_reflex`` (errata S11).
FPFC_OPTIONAL_EXTENSIONS: tuple[str, ...] = ("load_sharing", "slip_reflex")
#: The default set before ``edge_reflex`` joined it: a design with these extensions has
#: the hash it had before ``fpfc.extensions`` existed (:mod:`quadcrawl.design.digest`).
FPFC_UNHASHED_EXTENSIONS: tuple[str, ...] = tuple(
    name for name in FPFC_EXTENSIONS
    if name not in (*FPFC_OPTIONAL_EXTENSIONS, "edge_reflex"))
#: The extensions a design runs when ``fpfc.extensions`` is not given: all but
#: :data:`FPFC_OPTIONAL_EXTENSIONS`.
FPFC_DEFAULT_EXTENSIONS: tuple[str, ...] = tuple(
    name for name in FPFC_EXTENSIONS if name not in FPFC_OPTIONAL_EXTENSIONS)
#: The ``[fpfc]`` keys of the reflexes (``edge_reflex``, ``slip_reflex``), by field name:
#: a design hash counts one only when it is not its default (the hash of before the keys).
FPFC_REFLEX_KEYS: tuple[str, ...] = ("edge_lag", "slip_limit", "slip_delay", "setdown_speed")
#: Default ``stability.braking_time`` [s]: the event crawl's rate ramp from 1 to 0, which
#: the touch-down deadlines and a stoppable body sway plan their stops with.
BRAKING_TIME = 0.3
#: What bounds ``stability.braking_time_s``, said after its range in a refusal.
BRAKING_TIME_BOUNDS = ("(at least the cylinders' servo time constant 1 / "
                       "hydraulics.bandwidth_per_s, at most twice the swing, "
                       "2 (1 - gait.duty_factor) gait.period_s)")


def braking_time_range(gait: Gait, hydraulics: Hydraulics) -> tuple[float, float]:
    """The braking times [s] the event crawl can honour: ``(shortest, longest)``.

    Shortest: the servo's time constant ``1 / hydraulics.bandwidth`` (25 ms for the
    reference): the cylinders cannot follow a faster ramp, and a stop that short shifts
    the zero-moment point by about 0.3 m at the reference's speed. Longest: twice the
    swing, ``2 (1 - duty) period`` (1.2 s for the reference's 0.6 s swing): a linear ramp
    of ``T`` covers ``T / 2`` of gait time, and a swing's touch-down deadline, which is
    held until the foot lands, lies at least a swing after its lift-off; a longer ramp
    would begin before that lift-off, so the gait would brake from the lift-off of every
    swing on, not only on a late touch-down.
    """
    return 1.0 / hydraulics.bandwidth, 2.0 * (1.0 - gait.duty_factor) * gait.period


#: Gait timings (``gait.timing``): lift-offs wait for support events, or follow the clock.
GAIT_TIMINGS: tuple[str, ...] = ("events", "clock")
#: Servo models of the simulation (``hydraulics.servo``): the ideal velocity servo, or the
#: valve-controlled cylinders on one supply (:mod:`quadcrawl.hydraulics.circuit`).
SERVOS: tuple[str, ...] = ("ideal", "valve")
#: A crawl keeps at most one foot in the air: duty factor in [0.75, 1).
DUTY_FACTOR = InRange(0.75, 1.0, "[)", what="a duty factor",
                      note="for a crawl (at most one foot in the air)")
#: An oil's effective bulk modulus [Pa]: 10 MPa (much air) to 10 GPa (stiffer than steel pipe).
BULK_MODULUS = InRange(1e7, 1e10, "[]", what="a bulk modulus in Pa", unit="Pa")
#: A fraction in (0, 1].
FRACTION = InRange(0.0, 1.0, "(]", what="a fraction")
#: An angle of the mechanism, in degrees in the file, radians here.
ANGLE = InRange(-360.0, 360.0, "()", what="an angle in degrees",
                scale=math.pi / 180.0, unit="deg")
#: An attitude threshold of the FPFC, in (0, 90) degrees in the file, radians here.
THRESHOLD_ANGLE = InRange(0.0, 90.0, "()", what="an angle in degrees",
                          scale=math.pi / 180.0, unit="deg")


def _meta(toml: str | None, check: Check) -> dict[str, Any]:
    """Field metadata: TOML key (if it differs from the field's name) and the value's check."""
    return {"toml": toml, "check": check}


def _length(toml: str | None = None) -> Any:
    return field(metadata=_meta(toml, Positive("m")))


def _angle(toml: str) -> Any:
    return field(metadata=_meta(toml, ANGLE))


@dataclass(frozen=True)
class LegGeometry:
    """Leg mechanism of the paper (Figs 2-3), in the paper's symbols.

    Attributes:
        L: Sagittal link parameter [m]; the hip-to-ankle distance is 4 L cos(alpha) (eq 7).
        L_ft: Foot length, from ankle to foot tip [m] (eq 5).
        D_h: Hip-to-body-mount distance of the up and down cylinders [m] (eqs 12-13).
        D_up: Hip-to-link mount distance of the up cylinder [m] (eq 12).
        D_dn: Hip-to-link mount distance of the down cylinder [m] (eq 13).
        D_up_s: Abduction-axis-to-mount distance, upper mount of the swing cylinder [m].
        D_dn_s: Abduction-axis-to-mount distance, lower mount of the swing cylinder [m].
        lambda_l, lambda_s, lambda_up, lambda_dn, lambda_up_s, lambda_dn_s: Fixed mounting
            angles of eqs 9-11 [rad].
    """

    L: float = _length()
    L_ft: float = _length()
    D_h: float = _length()
    D_up: float = _length()
    D_dn: float = _length()
    D_up_s: float = _length()
    D_dn_s: float = _length()
    lambda_l: float = _angle("lambda_l_deg")
    lambda_s: float = _angle("lambda_s_deg")
    lambda_up: float = _angle("lambda_up_deg")
    lambda_dn: float = _angle("lambda_dn_deg")
    lambda_up_s: float = _angle("lambda_up_s_deg")
    lambda_dn_s: float = _angle("lambda_dn_s_deg")

    def as_dict(self) -> dict[str, float]:
        """The parameters by the paper's symbol (SI units, radians)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Cylinder:
    """One hydraulic cylinder: pin-to-pin stroke limits and actuator limits.

    Attributes:
        min: Fully retracted pin-to-pin length [m].
        max: Fully extended pin-to-pin length [m].
        max_speed: Largest rod speed [m/s].
        max_force: Largest rod force, either direction [N]; in TOML it may be left out,
            then it is the piston area times ``hydraulics.supply_pressure``.
        bore: Piston (bore) diameter [m].
        rod: Rod diameter [m], smaller than the bore.
    """

    min: float = _length()
    max: float = _length()
    max_speed: float = field(metadata=_meta(None, Positive("m/s")))
    max_force: float = field(metadata=_meta(None, Positive("N")))
    bore: float = _length()
    rod: float = _length()

    @property
    def stroke(self) -> float:
        """Stroke, extended minus retracted pin-to-pin length [m]."""
        return self.max - self.min

    @property
    def piston_area(self) -> float:
        """Area the oil pushes on when the rod extends [m^2]: pi bore^2 / 4."""
        return math.pi * self.bore**2 / 4

    @property
    def annulus_area(self) -> float:
        """Area the oil pushes on when the rod retracts [m^2]: pi (bore^2 - rod^2) / 4."""
        return math.pi * (self.bore**2 - self.rod**2) / 4


@dataclass(frozen=True)
class Cylinders:
    """The leg's three cylinders: up and down (sagittal plane), sw (abduction)."""

    up: Cylinder
    dn: Cylinder
    sw: Cylinder

    def as_tuple(self) -> tuple[Cylinder, Cylinder, Cylinder]:
        """The cylinders in the order (up, dn, sw) used by every array."""
        return (self.up, self.dn, self.sw)


#: One leg's overrides: ``((key, value), ...)`` of :class:`LegGeometry` fields (SI, radians)
#: and ``((cylinder, ((key, value), ...)), ...)`` of :class:`Cylinder` fields.
LegValues = tuple[tuple[str, float], ...]
CylinderValues = tuple[tuple[str, LegValues], ...]


@dataclass(frozen=True)
class LegOverride:
    """What one leg's table ``[legs.<LEG>]`` changes against ``[leg]`` and ``[cylinders]``.

    Attributes:
        leg: Overridden :class:`LegGeometry` fields, ``(name, value)`` in SI units, radians.
        cylinders: Overridden :class:`Cylinder` fields per cylinder, ``(name, ((field,
            value), ...))``.
    """

    leg: LegValues = ()
    cylinders: CylinderValues = ()


@dataclass(frozen=True)
class Legs:
    """How the four legs relate to the one the paper draws (the right front leg, RF).

    Attributes:
        mirror_left: The left legs are mirror images of the right legs in y: their
            theta_sw and abduction cylinder mirror (docs/errata.md K4).
        hind: ``"same"``: the hind legs are built like the front legs; ``"mirrored"``: their
            mechanism is mirrored front-to-back in the leg's sagittal plane (x -> -x).
        overrides: Per-leg tables ``[legs.LF]``, ... as ``(leg, LegOverride)`` pairs.
    """

    mirror_left: bool = field(default=True, metadata=_meta(None, Bool()))
    hind: str = field(default="same", metadata=_meta(None, OneOf(HIND_MOUNTS)))
    overrides: tuple[tuple[str, LegOverride], ...] = field(
        default=(), metadata=_meta(None, Internal()))

    def override_of(self, leg: str) -> LegOverride:
        """The overrides of one leg (empty if it has none)."""
        return dict(self.overrides).get(leg, LegOverride())

    def mirror_of(self, leg: str) -> tuple[bool, bool]:
        """Whether ``leg`` is mirrored front-to-back (x) and left-to-right (y)."""
        return (self.hind == "mirrored" and leg in HIND_LEGS,
                self.mirror_left and leg in LEFT_LEGS)


@dataclass(frozen=True)
class Hips:
    """Hip (abduction axis) positions in the body frame [m], REP-103 axes."""

    LF: tuple[float, float, float] = field(metadata=_meta(None, Vector("m")))
    RF: tuple[float, float, float] = field(metadata=_meta(None, Vector("m")))
    LB: tuple[float, float, float] = field(metadata=_meta(None, Vector("m")))
    RB: tuple[float, float, float] = field(metadata=_meta(None, Vector("m")))

    def of(self, leg: str) -> tuple[float, float, float]:
        """Hip position of one leg [m]."""
        return getattr(self, leg)


@dataclass(frozen=True)
class Body:
    """The body (trunk) as a rigid box.

    Attributes:
        size: Box length, width, height along body x, y, z [m].
        mass: Body mass without legs and payload [kg].
        inertia: Principal moments about the body's centre of mass, Ixx, Iyy, Izz [kg m^2].
        com: Centre of mass in the body frame [m].
    """

    size: tuple[float, float, float] = field(metadata=_meta(None, Vector("m", positive=True)))
    mass: float = field(metadata=_meta(None, Positive("kg")))
    inertia: tuple[float, float, float] = field(
        metadata=_meta(None, Vector("kg m^2", positive=True)))
    com: tuple[float, float, float] = field(metadata=_meta(None, Vector("m")))


@dataclass(frozen=True)
class LegMasses:
    """Masses of one leg's links [kg] and the foot sphere radius [m].

    Attributes:
        hip: Abduction link (rotates about the body x axis).
        thigh: Link l of the sagittal mechanism (hip pitch).
        shank: Link s of the sagittal mechanism.
        foot: Foot segment of length L_ft.
        foot_radius: Radius of the spherical foot whose centre is the foot tip [m].
    """

    hip: float = field(metadata=_meta(None, Positive("kg")))
    thigh: float = field(metadata=_meta(None, Positive("kg")))
    shank: float = field(metadata=_meta(None, Positive("kg")))
    foot: float = field(metadata=_meta(None, Positive("kg")))
    foot_radius: float = _length()


@dataclass(frozen=True)
class Payload:
    """A payload rigidly fixed to the body.

    Attributes:
        mass: Payload mass [kg]; zero means no payload.
        com: Its centre of mass in the body frame [m].
        size: Box size for inertia and drawing [m].
    """

    mass: float = field(metadata=_meta(None, NonNegative("kg")))
    com: tuple[float, float, float] = field(metadata=_meta(None, Vector("m")))
    size: tuple[float, float, float] = field(metadata=_meta(None, Vector("m", positive=True)))


@dataclass(frozen=True)
class Gait:
    """Crawl gait settings.

    Attributes:
        sequence: Swing order of the legs, a permutation of :data:`LEGS`.
        duty_factor: Fraction of the cycle a foot is on the ground, in (0.75, 1).
        period: Cycle period [s].
        step_length: Stride, the foot displacement per swing [m].
        step_height: Swing apex above the stance foot [m].
        stance_height: Hip-to-foot-tip distance along the paper's z in stance [m].
        foot_x: Foot x offset from the hip at mid-stance, body x [m].
        foot_y: Outward foot offset from the hip, body y (positive = away from the body) [m].
        timing: What advances the gait phase: ``"events"`` (a leg lifts off only after the
            previous swing leg has touched down and the COM is inside the remaining
            support triangle; the FPFC holds the phase until then) or ``"clock"`` (time).
    """

    sequence: tuple[str, ...] = field(metadata=_meta(None, Permutation(LEGS)))
    duty_factor: float = field(metadata=_meta(None, DUTY_FACTOR))
    # 60 s at most, a design choice: a crawl cycle of a minute is already glacial, and the
    # sway optimiser's cost grows with the period (3600 s runs for minutes).
    period: float = field(metadata=_meta("period_s", InRange(
        0.01, 60.0, "[]", what="a gait period in s", note="(a crawl cycle)", unit="s")))
    step_length: float = _length()
    step_height: float = _length()
    stance_height: float = _length()
    foot_x: float = field(metadata=_meta(None, Number("m")))
    foot_y: float = field(metadata=_meta(None, Number("m")))
    timing: str = field(default="events", metadata=_meta(None, OneOf(GAIT_TIMINGS)))

    @property
    def swing_duration(self) -> float:
        """Swing time of one foot [s]."""
        return (1.0 - self.duty_factor) * self.period

    @property
    def body_speed(self) -> float:
        """Steady body speed [m/s]: one stride per cycle."""
        return self.step_length / self.period


@dataclass(frozen=True)
class Fpfc:
    """Force-Posture Feedback Compensation settings (paper section 4).

    Attributes:
        theta1: Pitch threshold [rad] (paper: 5 deg).
        theta2: Roll threshold [rad] (paper: 5 deg).
        delta1: Roll gain, leg length per roll angle [m/rad].
        delta2: Pitch gain, leg length per pitch angle [m/rad].
        mode: ``"derived"`` (REP-103 levelling law) or ``"paper"`` (eqs 37-44 literally).
        contact_force: Normal force above which a foot counts as touching [N].
        level_rate: Rate of the levelling integral [1/s], which removes the tilt the
            thresholded law leaves (0: the paper's law alone).
        liftoff_margin: Static margin [m] the measured COM must have over the triangle of
            the three remaining feet before a leg may lift off (event timing).
        stall_timeout: Hold of the gait phase [s] past which the stall is reported (the
            lift-off still waits for its support).
        extensions: The step's extensions beyond the paper that run, names from
            :data:`FPFC_EXTENSIONS` (default :data:`FPFC_DEFAULT_EXTENSIONS`; empty: the
            paper's law alone).
        edge_lag: How far [m] a swinging foot with a force on it may trail its forward
            command before the force counts as a face's (``edge_reflex``).
        slip_limit: How far [m] a stance foot may move horizontally off its track (where
            it latched, carried along by the plan) before it counts as sliding
            (``slip_reflex``).
        slip_delay: How long [s] a stance foot may carry no load before it counts as
            lost (``slip_reflex``).
        setdown_speed: Speed [m/s] at which a swinging leg sets down while a stance foot
            slides or is lost (``slip_reflex``).
    """

    theta1: float = field(metadata=_meta("theta1_deg", THRESHOLD_ANGLE))
    theta2: float = field(metadata=_meta("theta2_deg", THRESHOLD_ANGLE))
    delta1: float = field(metadata=_meta(None, NonNegative("m/rad")))
    delta2: float = field(metadata=_meta(None, NonNegative("m/rad")))
    mode: str = field(metadata=_meta(None, OneOf(FPFC_MODES)))
    contact_force: float = field(metadata=_meta(None, Positive("N")))
    level_rate: float = field(metadata=_meta(None, NonNegative("1/s")))
    liftoff_margin: float = field(default=0.02, metadata=_meta(None, NonNegative("m")))
    stall_timeout: float = field(default=2.0, metadata=_meta("stall_timeout_s", Positive("s")))
    extensions: tuple[str, ...] = field(default=FPFC_DEFAULT_EXTENSIONS, metadata=_meta(
        None, Subset(FPFC_EXTENSIONS, exclusive=(TWIST_LAWS,))))
    edge_lag: float = field(default=0.01, metadata=_meta(None, InRange(
        0.0, 0.2, "(]", what="a length in m", note="(a foot's lag behind its command)",
        unit="m")))
    slip_limit: float = field(default=0.02, metadata=_meta(None, InRange(
        0.0, 0.2, "(]", what="a length in m", note="(a stance foot's slide)", unit="m")))
    slip_delay: float = field(default=0.1, metadata=_meta("slip_delay_s", InRange(
        0.0, 1.0, "[]", what="a time in s", note="(an unloaded stance foot's grace)",
        unit="s")))
    setdown_speed: float = field(default=0.5, metadata=_meta(None, InRange(
        0.0, 5.0, "(]", what="a speed in m/s", note="(a foot's set-down)", unit="m/s")))


@dataclass(frozen=True)
class Stability:
    """Static stability requirements.

    Attributes:
        required_margin: Smallest static stability margin the body sway must keep [m].
        sway: Whether plans use a body-sway trajectory (see the margins tools).
        braking_time: Time a stop of the controller takes to brake the body from the
            plan's speed to rest [s]: the event crawl's rate ramp and the touch-down
            deadlines of the FPFC step, and the stop a stoppable sway plans; in
            :func:`braking_time_range` (the loader checks it).
        stoppable: Whether the body sway also keeps the zero-moment point of such a stop,
            begun at any instant, ``required_margin`` inside the support of the feet that
            stay (``False``: the plain sway, the static margin alone). Only with
            ``sway`` and ``gait.timing = "events"`` (the loader checks it).
    """

    required_margin: float = field(metadata=_meta(None, NonNegative("m")))
    sway: bool = field(metadata=_meta(None, Bool()))
    # any finite number here: its range depends on the gait and the servo, so the loader
    # checks it (braking_time_range), with one message for every refusal
    braking_time: float = field(default=BRAKING_TIME, metadata=_meta("braking_time_s", InRange(
        -math.inf, math.inf, what="a braking time in s", unit="s")))
    stoppable: bool = field(default=False, metadata=_meta(None, Bool()))


@dataclass(frozen=True)
class Hydraulics:
    """The hydraulic supply and the servo model of the cylinders for simulation.

    Attributes:
        bandwidth: First-order tracking bandwidth of a cylinder position servo [1/s].
        swing_force_fraction: Share of the cylinders' force limits a swinging leg may use
            (a pressure-reducing valve the controller switches in swing; 1: off).
        supply_pressure: Pump (supply) pressure [Pa]; with the bores it gives the default
            force limits and the hydraulic power.
        dead_length: Length of a cylinder that is not stroke (gland, piston, pin eyes) [m]:
            a retracted length must hold the stroke plus this.
        servo: The simulation's servo model: ``"ideal"`` (velocity servos that never run
            short of oil) or ``"valve"`` (servo valves, chamber pressures, one supply).
        pump_flow_l_min: Largest flow of the pressure-compensated pump [l/min] (0: none).
        accumulator_volume_l: Gas volume of the accumulator at precharge [l] (0: none).
        accumulator_precharge_pa: Gas precharge of the accumulator [Pa], below the supply
            pressure.
        relief_pressure: Cracking pressure of the relief valve [Pa], above the supply
            pressure; it also bounds the chamber pressures.
        bulk_modulus: Effective bulk modulus of the oil [Pa].
        valve_rated_flow_l_min: Rated flow of one fully open metering edge of a servo
            valve [l/min], at ``valve_rated_drop_pa``.
        valve_rated_drop_pa: Pressure drop across one metering edge at the rated flow [Pa].
        valve_bandwidth_hz: Bandwidth of the servo valve's spool (first order) [Hz].
    """

    bandwidth: float = field(metadata=_meta("bandwidth_per_s", Positive("1/s")))
    swing_force_fraction: float = field(metadata=_meta(None, FRACTION))
    supply_pressure: float = field(metadata=_meta(None, Positive("Pa")))
    dead_length: float = _length()
    servo: str = field(default="ideal", metadata=_meta(None, OneOf(SERVOS)))
    pump_flow_l_min: float = field(default=20.0, metadata=_meta(None, NonNegative("l/min")))
    accumulator_volume_l: float = field(default=1.0, metadata=_meta(None, NonNegative("l")))
    accumulator_precharge_pa: float = field(default=14.0e6,
                                            metadata=_meta(None, Positive("Pa")))
    relief_pressure: float = field(default=23.0e6, metadata=_meta(None, Positive("Pa")))
    bulk_modulus: float = field(default=1.5e9, metadata=_meta(None, BULK_MODULUS))
    valve_rated_flow_l_min: float = field(default=40.0,
                                          metadata=_meta(None, Positive("l/min")))
    valve_rated_drop_pa: float = field(default=3.5e6, metadata=_meta(None, Positive("Pa")))
    valve_bandwidth_hz: float = field(default=150.0, metadata=_meta(None, Positive("Hz")))


@dataclass(frozen=True)
class Feet:
    """The feet's rubber pads, as compliant contacts of the simulation.

    Attributes:
        stiffness: Normal contact stiffness of one foot pad [N/m].
        damping: Normal contact damping of one foot pad [N s/m].
    """

    stiffness: float = field(metadata=_meta(None, Positive("N/m")))
    damping: float = field(metadata=_meta(None, NonNegative("N s/m")))


@dataclass(frozen=True)
class Design:
    """A complete robot design.

    Attributes:
        name: Human-readable name.
        source: Where it was loaded from (file path or ``"<reference>"``).
    """

    name: str = field(metadata=_meta(None, Text()))
    leg: LegGeometry
    cylinders: Cylinders
    hips: Hips
    body: Body
    leg_masses: LegMasses
    payload: Payload
    gait: Gait
    fpfc: Fpfc
    stability: Stability
    hydraulics: Hydraulics
    feet: Feet
    legs: Legs = field(default=Legs())
    source: str = field(default="<reference>", metadata=_meta(None, Internal()))

    def _leg_name(self, leg: str) -> str:
        if leg not in LEGS:
            from quadcrawl.errors import DesignError

            raise DesignError(f"unknown leg {leg!r} (expected one of {', '.join(LEGS)})",
                              self.source)
        return leg

    def leg_of(self, leg: str) -> LegGeometry:
        """The geometry of one leg: ``[leg]`` with that leg's overrides (drawn-leg frame)."""
        values = dict(self.legs.override_of(self._leg_name(leg)).leg)
        return dataclasses.replace(self.leg, **values) if values else self.leg

    def cylinders_of(self, leg: str) -> Cylinders:
        """The cylinders of one leg: ``[cylinders]`` with that leg's overrides."""
        entries = dict(self.legs.override_of(self._leg_name(leg)).cylinders)
        if not entries:
            return self.cylinders
        return dataclasses.replace(self.cylinders, **{
            name: dataclasses.replace(getattr(self.cylinders, name), **dict(values))
            for name, values in entries.items()})

    def mirror_of(self, leg: str) -> tuple[bool, bool]:
        """The frame change of one leg against the drawn one: mirrored in (x, y)."""
        return self.legs.mirror_of(self._leg_name(leg))

    @property
    def uniform_legs(self) -> bool:
        """Whether all four legs are the drawn leg (no mirror, no per-leg table)."""
        return len(self.leg_groups()) == 1 and self.mirror_of(DRAWN_LEG) == (False, False)

    def require_uniform_legs(self, what: str) -> None:
        """Refuse a design whose legs differ, for a part that builds every leg alike.

        Raises:
            DesignError: located at ``legs``, naming ``what``.
        """
        if not self.uniform_legs:
            from quadcrawl.errors import DesignError

            raise DesignError(
                f"{what} builds every leg as the drawn one (RF) and does not yet take "
                "mirrored legs or per-leg tables: expected mirror_left = false, hind = "
                "\"same\" and no [legs.<LEG>] table (ik, fk, derive, trajectory, margins, "
                "hydraulics, urdf, export and simulate take them)", self.source, "legs")

    def leg_groups(self) -> list[tuple[tuple[str, ...], LegGeometry, Cylinders,
                                       tuple[bool, bool]]]:
        """Legs that share geometry, cylinders and frame change: ``(legs, leg, cyl, mirror)``.

        In the order of the first leg of each group in :data:`LEGS`.
        """
        groups: dict[tuple[Any, ...], list[str]] = {}
        for name in LEGS:
            key = (self.leg_of(name), self.cylinders_of(name), self.mirror_of(name))
            groups.setdefault(key, []).append(name)
        return [(tuple(names), *key) for key, names in groups.items()]

    @property
    def total_mass(self) -> float:
        """Body, payload and four legs [kg]."""
        m = self.leg_masses
        return self.body.mass + self.payload.mass + 4 * (m.hip + m.thigh + m.shank + m.foot)
